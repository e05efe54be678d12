"""Render the book's equations as PNG images for the explorer (developer script, run once).

viser's markdown panels render no LaTeX, so the explorer shows the equations of L. Romano,
*Advanced Brush Tyre Modelling* (Springer 2022) as images committed to the package in
``patchviz/static/equations/``: one PNG per equation set, a stable file name, transparent
background, dark text at about 22 px, tightly cropped, each line with its equation number at the
right as in the book. The script also writes ``index.json`` there, which maps every solver model
("vanishing_sliding", "translational", "pure_spin", "lateral_spin", "numerical", and the exact
theory's "exact_closed_form", "exact_trajectories" of Ch. 5) and patch shape
("rectangular", "elliptical", "thin") to the images that apply; :mod:`patchviz.equations` reads it.

The forms follow PHYSICS.md where the extracted book text is garbled or misses a result: the
supercritical pure-spin edge and force (3.40), (3.43a) are the re-derived ones, (3.31b) and (3.51b)
are written as the cube they expand from, and the elliptical C_Mϕ = b²Cσ/5 is marked as not
printed in the book.

matplotlib (mathtext, no LaTeX installation needed) and Pillow are needed only here, not by the
package::

    pip install matplotlib
    python docs/render_equations.py                 # all images and index.json
    python docs/render_equations.py pure_spin trail # only some images (index.json is rewritten)
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402  (a dependency of matplotlib)

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "patchviz" / "static" / "equations"

DPI = 100
FONT_PX = 22.0  # font size in pixels
FONT_PT = FONT_PX * 72.0 / DPI
COLOR = "#1c1c1c"  # dark text on a transparent background
PAD_PX = 4  # margin kept around the inked area when cropping
LINE_GAP_PX = 14  # vertical gap between lines
NUMBER_GAP_PX = 48  # minimum gap between an equation and its number

plt.rcParams.update(
    {
        "mathtext.fontset": "stix",  # Times-like, as the Springer typesetting
        "font.family": "STIXGeneral",
        "text.color": COLOR,
        "text.antialiased": True,
    }
)


@dataclass(frozen=True)
class Line:
    """One displayed line: ``text`` (mathtext: math in $...$, plain text outside) and the book's
    equation numbers shown at the right (none for a comment line)."""

    text: str
    numbers: tuple[str, ...] = ()


@dataclass(frozen=True)
class EquationSet:
    name: str  # file stem
    title: str
    lines: tuple[Line, ...]

    @property
    def equations(self) -> list[str]:
        return [n for line in self.lines for n in line.numbers]


# ---------------------------------------------------------------------------------------- notation
# Shorthands expanded before mathtext parses a line (mathtext has no \newcommand).
MACROS = {
    "vsigma": r"\boldsymbol{\sigma}",  # the slip vector σ
    "ut": r"\mathbf{u}_t",  # bristle deflection
    "Aphi": r"\mathbf{A}_\varphi",  # spin tensor (2.13a)
    "cr": r"^{\mathrm{cr}}",  # critical: \sigma\cr, \varphi\cr
    "sgn": r"\mathrm{sgn}\,",
    "thetas": r"\dfrac{\sigma}{\sigma^{\mathrm{cr}}}",  # σ/σcr
    "thetay": r"\dfrac{|\sigma_y|}{\tilde{\sigma}^{\mathrm{cr}}}",  # |σy|/σ̃cr
    "col": r"\genfrac{(}{)}{0}{0}",  # column vector \col{top}{bottom}
    "mat": r"\genfrac{[}{]}{0}{0}",  # 2x2 matrix as two rows
}
_MACRO = re.compile(r"\\(" + "|".join(sorted(MACROS, key=len, reverse=True)) + r")(?![A-Za-z])")


def expand(text: str) -> str:
    """Replace the shorthands of :data:`MACROS` (``\\vsigma``, ``\\cr``, ...) by mathtext."""
    return _MACRO.sub(lambda m: MACROS[m.group(1)], text)


SETS: tuple[EquationSet, ...] = (
    EquationSet(
        "vanishing_sliding",
        "Vanishing sliding (Sect. 3.2): adhesion everywhere, linear characteristics",
        (
            Line(
                r"$\dfrac{\partial \ut}{\partial \xi} = \vsigma + \Aphi \col{x_L(\eta) - \xi}{\eta},"
                r"\qquad \ut(0, \eta) = \mathbf{0}$",
                ("3.11", "3.12"),
            ),
            Line(r"$\Aphi = \mat{0 \quad\, -\varphi}{\varphi \qquad 0}$", ("2.13a",)),
            Line(
                r"$\ut(\boldsymbol{\xi}) = \vsigma\xi + \Aphi \col{x_L(\eta) - \xi/2}{\eta}\,\xi$", ("3.13",)
            ),
            Line(r"$\mathbf{F}_t = C_\sigma \vsigma + C_\varphi \varphi\, \hat{\mathbf{e}}_y$", ("3.14a",)),
            Line(r"$M_z = -C_{M\sigma_y}\sigma_y + C_{M\varphi}\varphi$", ("3.14b",)),
        ),
    ),
    EquationSet(
        "stiffness_rect",
        "Slip and spin stiffnesses, rectangular patch (isotropic tread)",
        (
            Line(
                r"rectangle:  $C_\sigma = 4ka^2b,\qquad C_\varphi \equiv C_{M\sigma_y} = "
                r"\dfrac{aC_\sigma}{3},\qquad C_{M\varphi} = \dfrac{b^2 C_\sigma}{3}$",
                ("3.15",),
            ),
            Line(
                r"thin tyre (line model of width $2b$): $C_\sigma$, $C_\varphi$ as above, $C_{M\varphi} = 0$"
            ),
        ),
    ),
    EquationSet(
        "stiffness_ellipse",
        "Slip and spin stiffnesses, elliptical patch (isotropic tread)",
        (
            Line(
                r"ellipse:  $C_\sigma = \dfrac{8}{3}ka^2b,\qquad C_\varphi \equiv C_{M\sigma_y} "
                r"= \dfrac{3\pi a C_\sigma}{32}$",
                ("3.16",),
            ),
            Line(r"$C_{M\varphi} = \dfrac{b^2 C_\sigma}{5}$   (not printed in the book)"),
        ),
    ),
    EquationSet(
        "critical",
        "Critical slip and critical spin",
        (
            Line(
                r"$\sigma^*(\eta) = \dfrac{\mu}{k}\,|\partial q_z/\partial \xi|_{\xi = 0},"
                r"\qquad \sigma\cr = \sup_\eta\, \sigma^*(\eta)$",
                ("3.20", "3.21"),
            ),
            Line(r"rectangle:  $\sigma\cr = 2\mu\dfrac{q_z^*}{ka} = \dfrac{3\mu F_z}{C_\sigma}$", ("3.23",)),
            Line(
                r"ellipse (centre line):  $\sigma\cr = 2\mu\dfrac{q_z^*}{ka}"
                r" = \dfrac{32\mu F_z}{3\pi C_\sigma}$",
                ("3.24b",),
            ),
            Line(
                r"thin tyre:  $\varphi\cr = \dfrac{\sigma\cr}{a} = 2\mu\dfrac{q_z^*}{ka^2} "
                r"= \dfrac{\mu F_z}{C_\varphi}$",
                ("3.34",),
            ),
        ),
    ),
    EquationSet(
        "pressure",
        "Parabolic vertical pressure",
        (
            Line(
                r"$q_z(\boldsymbol{\xi}) = \dfrac{q_z^*}{a^2}\,\xi\,\left(\xi_T(\eta) - \xi\right)$", ("3.9",)
            ),
            Line(
                r"rectangle:  $\xi_T = 2a$,    ellipse:  $\xi_T(\eta) = 2a\sqrt{1 - \dfrac{\eta^2}{b^2}}$",
                ("3.7", "3.8"),
            ),
            Line(
                r"$\iint_P q_z\, dA = F_z$:    $q_z^* = \dfrac{3F_z}{8ab}$ (rectangle),    "
                r"$q_z^* = \dfrac{2F_z}{\pi ab}$ (ellipse)"
            ),
        ),
    ),
    EquationSet(
        "translational",
        "Pure translational slip, rectangular patch (Sect. 3.3)",
        (
            Line(
                r"$\ut^{(a)} = \vsigma\xi,\quad \xi \leq \xi_S; \qquad "
                r"\ut^{(s)} = \dfrac{\mu}{k}q_z(\xi)\dfrac{\vsigma}{\sigma},\quad \xi > \xi_S$",
                ("3.26", "3.27"),
            ),
            Line(
                r"$\xi_S = 2a\left(1 - \thetas\right) \triangleq \lambda_{ad},"
                r"\qquad \sigma = \Vert\vsigma\Vert \leq \sigma\cr$",
                ("3.28",),
            ),
            Line(
                r"$\mathbf{F}_t = \mu F_z\left[1 - \left(1 - \thetas\right)^3\right]\dfrac{\vsigma}{\sigma}"
                r" = C_\sigma \vsigma\left[1 - \thetas + \dfrac{1}{3}\left(\thetas\right)^2\right],"
                r"\quad \sigma < \sigma\cr$",
                ("3.31a",),
            ),
            Line(
                r"$M_z = -C_{M\sigma_y}\sigma_y\left(1 - \thetas\right)^3,\quad \sigma < \sigma\cr$",
                ("3.31b",),
            ),
            Line(
                r"$\mathbf{F}_t = \mu F_z\dfrac{\vsigma}{\sigma},\qquad M_z = 0,"
                r"\qquad \sigma \geq \sigma\cr$",
                ("3.32",),
            ),
        ),
    ),
    EquationSet(
        "translational_ellipse",
        "Pure translational slip, elliptical patch (Sect. 3.3)",
        (
            Line(
                r"$\sigma^*(\eta) = 2\mu\dfrac{q_z^*}{ka}\sqrt{1 - \dfrac{\eta^2}{b^2}}"
                r" = \sigma\cr\sqrt{1 - \dfrac{\eta^2}{b^2}}$",
                ("3.24a",),
            ),
            Line(
                r"$\xi_S(\eta) = 2a\left(\sqrt{1 - \dfrac{\eta^2}{b^2}} - \thetas\right),"
                r"\qquad |\eta| \leq \eta^*$",
                ("3.29",),
            ),
            Line(
                r"$\eta^* = b\sqrt{1 - \left(\thetas\right)^2}$;   the rows $|\eta| > \eta^*$ slide entirely",
                ("3.30",),
            ),
        ),
    ),
    EquationSet(
        "pure_spin",
        "Pure spin, thin tyre (Sect. 3.4)",
        (
            Line(
                r"$|\varphi| \leq \varphi\cr$:   $u_y = \dfrac{1}{2}\varphi\,\xi(2a - \xi),\qquad "
                r"F_y = C_\varphi\varphi = \mu F_z\dfrac{\varphi}{\varphi\cr},\qquad M_z = 0$",
                ("3.35", "3.36"),
            ),
            Line(
                r"$u_y^{(a)} = -\dfrac{1}{2}\varphi(a - \xi)^2 + \dfrac{1}{2}\varphi\cr a^2\, \sgn\varphi,"
                r"\qquad a \leq \xi \leq \xi_{S2}$",
                ("3.39",),
            ),
            Line(
                r"$\xi_{S2} = a\left(1 + \sqrt{\dfrac{2}{1 + |\varphi|/\varphi\cr}}\right),"
                r"\qquad |\varphi| > \varphi\cr$",
                ("3.40",),
            ),
            Line(
                r"$u_y^{(s)} = \dfrac{\mu}{k}q_z(\xi)\, \sgn\varphi$  for  $\xi < a$,    "
                r"$u_y^{(s)} = -\dfrac{\mu}{k}q_z(\xi)\, \sgn\varphi$  for  $\xi > \xi_{S2}$",
                ("3.42",),
            ),
            Line(
                r"$F_y = \mu F_z\sqrt{\dfrac{2}{1 + r}}\; \sgn\varphi,"
                r"\qquad r = \dfrac{|\varphi|}{\varphi\cr} > 1$",
                ("3.43a",),
            ),
            Line(r"$M_z = \dfrac{3}{8}\mu F_z a\,\dfrac{r - 1}{r + 1}\; \sgn\varphi$", ("3.43b",)),
            Line(r"(3.40) and (3.43a) in their re-derived form (the extracted book text is garbled)"),
        ),
    ),
    EquationSet(
        "lateral_spin",
        "Lateral slip with subcritical spin, thin tyre (Sect. 3.5)",
        (
            Line(
                r"$\tilde{\mu} = \mu\left(1 - \dfrac{|\varphi|}{\varphi\cr}\, \sgn(\sigma_y\varphi)\right),"
                r"\qquad |\varphi| < \varphi\cr$",
                ("3.44",),
            ),
            Line(
                r"$\tilde{\sigma}\cr = \sigma\cr - a|\varphi|\, \sgn(\sigma_y\varphi)"
                r" = \dfrac{3\tilde{\mu}F_z}{C_\sigma}$",
                ("3.45", "3.46"),
            ),
            Line(
                r"$u_y^{(a)} = \sigma_y\xi + \dfrac{1}{2}\varphi\,\xi(2a - \xi),\quad \xi \leq \xi_S;\qquad "
                r"u_y^{(s)} = \dfrac{\mu}{k}q_z(\xi)\, \sgn\sigma_y,\quad \xi > \xi_S$",
                ("3.47", "3.49"),
            ),
            Line(r"$\xi_S = 2a\left(1 - \thetay\right)$", ("3.48",)),
            Line(
                r"$F_y = C_\sigma\sigma_y\left[1 - \thetay + \dfrac{1}{3}\left(\dfrac{\sigma_y}"
                r"{\tilde{\sigma}\cr}\right)^2\right] + C_\varphi\varphi,"
                r"\qquad |\sigma_y| < \tilde{\sigma}\cr$",
                ("3.51a",),
            ),
            Line(
                r"$M_z = -C_{M\sigma_y}\sigma_y\left(1 - \thetay\right)^3,"
                r"\qquad |\sigma_y| < \tilde{\sigma}\cr$",
                ("3.51b",),
            ),
            Line(
                r"$F_y = \mu F_z\, \sgn\sigma_y,\qquad M_z = 0,\qquad |\sigma_y| \geq \tilde{\sigma}\cr$",
                ("3.52",),
            ),
        ),
    ),
    EquationSet(
        "friction",
        "Coulomb friction law and sliding direction",
        (
            Line(
                r"$\bar{\mathbf{v}}_s = \mathbf{0} \;\Rightarrow\; \Vert\mathbf{q}_t\Vert \leq \mu q_z$"
                r"   (adhesion)",
                ("2.2a",),
            ),
            Line(
                r"$\bar{\mathbf{v}}_s \neq \mathbf{0} \;\Leftrightarrow\; "
                r"\mathbf{q}_t = \mu q_z\,\hat{\mathbf{s}}_t$   (sliding)",
                ("2.2b",),
            ),
            Line(
                r"$\hat{\mathbf{s}}_t = -\dfrac{\bar{\mathbf{v}}_s}{\Vert\bar{\mathbf{v}}_s\Vert}$", ("2.3",)
            ),
            Line(
                r"$\mathbf{q}_t = \mathbf{K}_t \ut,\qquad \mathbf{K}_t = \mathrm{diag}(k_x, k_y)$",
                ("2.5", "2.6"),
            ),
            Line(
                r"$\bar{\mathbf{v}}_s = -\vsigma - \Aphi\col{x_L(\eta) - \xi}{\eta}"
                r" + \dfrac{\partial \ut}{\partial \xi}$",
                ("3.10",),
            ),
            Line(
                r"$\ut^{(s)}(\boldsymbol{\xi}) = \dfrac{\mu}{k}q_z(\boldsymbol{\xi})\,"
                r"\hat{\mathbf{s}}_t(\boldsymbol{\xi})$   (isotropic tread)",
                ("3.19",),
            ),
        ),
    ),
    EquationSet(
        "numerical",
        "The numerical march along each row (patchviz.core.steady)",
        (
            Line(
                r"row $\eta$, nodes $\xi_i = ih$ from the leading edge:  $\mathbf{u}_0 = \mathbf{0}$",
                ("3.12",),
            ),
            Line(
                r"$\mathbf{u}^{\mathrm{trial}} = \mathbf{u}_i + h\left[\vsigma + \Aphi"
                r"\col{x_L(\eta) - (\xi_i + \xi_{i+1})/2}{\eta}\right]$   (exact over the cell)",
                ("3.11",),
            ),
            Line(
                r"$\Vert\mathbf{K}_t\mathbf{u}^{\mathrm{trial}}\Vert \leq \mu q_z(\xi_{i+1})$:   "
                r"$\mathbf{u}_{i+1} = \mathbf{u}^{\mathrm{trial}}$   (adhesion)",
                ("2.2a",),
            ),
            Line(
                r"otherwise:   $\mathbf{u}_{i+1} = (\mathbf{I} + \lambda\mathbf{K}_t)^{-1}"
                r"\mathbf{u}^{\mathrm{trial}},"
                r"\quad \lambda \geq 0:\ \Vert\mathbf{K}_t\mathbf{u}_{i+1}\Vert = \mu q_z(\xi_{i+1})$",
                ("2.2b", "2.3"),
            ),
            Line(
                r"isotropic tread (radial return):   $\mathbf{u}_{i+1} = \dfrac{\mu q_z(\xi_{i+1})}"
                r"{k\Vert\mathbf{u}^{\mathrm{trial}}\Vert}\,\mathbf{u}^{\mathrm{trial}}$",
                ("3.19",),
            ),
            Line(
                r"$\mathbf{F}_t = \iint_P \mathbf{q}_t\, dA,\qquad M_z = \iint_P (x q_y - y q_x)\, dA$",
                ("2.24",),
            ),
        ),
    ),
    EquationSet(
        "trail",
        "Pneumatic trail",
        (
            Line(r"$M_z = -t_p F_y,\qquad t_p = -\dfrac{M_z}{F_y}$", ("3.17",)),
            Line(
                r"$t_p = \dfrac{a\sigma_y - b^2\varphi}{3\sigma_y + a\varphi}$"
                r"   (vanishing sliding, rectangle)",
                ("3.18",),
            ),
            Line(
                r"$t_p = a\,\dfrac{(1 - \sigma/\sigma\cr)^3}{3 - 3\sigma/\sigma\cr + (\sigma/\sigma\cr)^2},"
                r"\quad \sigma < \sigma\cr$   (translational slip, rectangle)",
                ("3.33",),
            ),
        ),
    ),
    # ------------------------------------------------------------------ exact theory (Ch. 5)
    EquationSet(
        "exact_closed_form",
        "Exact theory (Ch. 5), vanishing sliding: steady state along the trajectories",
        (
            Line(
                r"$\mathbf{u}_t^-(\mathbf{x}) = \mathbf{R}_{\varphi_\psi}\!\left(\Sigma(\mathbf{x})\right)"
                r"\boldsymbol{\Psi}(\mathbf{x}) + \tilde{\mathbf{u}}_t(\mathbf{x})$",
                ("5.16",),
            ),
            Line(
                r"$\tilde{\mathbf{u}}_t(\mathbf{x}) = -\mathbf{A}_{\varphi_\psi}^{-1}\vsigma - \mathbf{x}"
                r" + \mathbf{x}_{C_\psi},\qquad \mathbf{x}_{C_\psi} = \col{0}{-1/\varphi_\psi}$",
                ("5.14",),
            ),
            Line(
                r"$\Sigma(\mathbf{x}) = \dfrac{1}{\varphi_\gamma}\left[\arctan\dfrac{x}{y - 1/\varphi_\gamma}"
                r" - \arctan\dfrac{x_0}{y_0 - 1/\varphi_\gamma}\right],\qquad "
                r"\boldsymbol{\Psi}(\mathbf{x}) = -\tilde{\mathbf{u}}_t(\mathbf{x}_0)$",
                ("5.17a", "5.17b"),
            ),
            Line(
                r"$\mathbf{R}_{\varphi_\psi}(\Sigma) = e^{\mathbf{A}_{\varphi_\psi}\Sigma}$: rotation by "
                r"$\varphi_\psi\Sigma$;  $\mathbf{x}_0$: where the trajectory through $\mathbf{x}$ "
                r"entered the patch;  $\Sigma$: distance travelled since"
            ),
        ),
    ),
    EquationSet(
        "exact_trajectories",
        "Exact theory (Ch. 5): the deflection integrated along the trajectories",
        (
            Line(
                r"$\dfrac{d\boldsymbol{\zeta}}{d\varsigma} = \mathbf{A}_{\varphi_\psi}\boldsymbol{\zeta}"
                r" + \vsigma + \Aphi\,\mathbf{x}(\varsigma),\qquad "
                r"\mathbf{A}_{\varphi_\psi} = \chi_\psi \Aphi = \mat{0 \quad\, -\varphi_\psi}"
                r"{\varphi_\psi \qquad 0}$",
                ("5.4c",),
            ),
            Line(r"$\boldsymbol{\zeta} = \mathbf{0}$ where the bristle enters the patch", ("5.2",)),
            Line(
                r"limited friction: $|\mathbf{q}_t| \leq \mu q_z$, sliding opposite to "
                r"$\bar{\mathbf{v}}_s$ (return mapping at each step along the trajectory, Sect. 5.2)",
                ("2.2a", "2.2b"),
            ),
        ),
    ),
    EquationSet(
        "exact_kinematics",
        "Exact theory: kinematics of the bristles with camber (Sect. 2.3.1)",
        (
            Line(
                r"$\bar{\mathbf{v}}_t(\mathbf{x}) = \dfrac{d\mathbf{x}}{ds} = -\col{1}{0} + "
                r"\mathbf{A}_{\varphi_\gamma}\mathbf{x},\qquad \mathbf{A}_{\varphi_\gamma} = "
                r"\mat{0 \qquad \varphi_\gamma}{-\varphi_\gamma \quad\, 0}$",
                ("2.12", "2.13b"),
            ),
            Line(
                r"$\varphi = \varphi_\gamma + \varphi_\psi,\qquad \varphi_\gamma = "
                r"\dfrac{(1 - \varepsilon_\gamma)\sin\gamma}{R_r}$",
                ("1.7",),
            ),
            Line(
                r"$x^2 + (y - 1/\varphi_\gamma)^2 = x_0^2 + (y_0 - 1/\varphi_\gamma)^2$: circles about "
                r"$\mathbf{x}_{C_\gamma} = \col{0}{1/\varphi_\gamma}$",
                ("5.15a", "5.10"),
            ),
            Line(r"admissible: $C_\gamma$ outside the patch, $|\varphi_\gamma|\, b < 1$", ("5.27",)),
        ),
    ),
    EquationSet(
        "exact_rect",
        "Exact theory, rectangular patch: three leading edges and domains P1, P2, P3",
        (
            Line(
                r"leading edges:  $x = a;\quad y = b\,\sgn\varphi_\gamma,\ x \in (0, a);\quad "
                r"y = -b\,\sgn\varphi_\gamma,\ x \in (-a, 0)$",
                ("5.30a", "5.30b", "5.30c"),
            ),
            Line(
                r"$P_2: R_1^2 < \Gamma(\mathbf{x}) < R_2^2;\qquad P_3: R_3^2 < \Gamma(\mathbf{x}) < R_4^2,"
                r"\ x < 0;\qquad P_1 = P \setminus (P_2 \cup P_3)$",
                ("5.31a", "5.31b", "5.31c"),
            ),
            Line(
                r"$\Gamma(\mathbf{x}) = x^2 + (y - 1/\varphi_\gamma)^2,\quad R_0 = a,\quad "
                r"R_{1,3} = b\,\sgn\varphi_\gamma \mp 1/\varphi_\gamma,\quad R_{2,4}^2 = R_{1,3}^2 + R_0^2$",
                ("5.32", "5.33"),
            ),
            Line(
                r"$\Sigma_1(\mathbf{x}) = \dfrac{1}{\varphi_\gamma}\left["
                r"\arctan\dfrac{x}{y - 1/\varphi_\gamma}"
                r" + \arctan\dfrac{R_0}{\sqrt{\Gamma(\mathbf{x}) - R_0^2}}\,\sgn\varphi_\gamma\right]$",
                ("5.37a",),
            ),
        ),
    ),
    EquationSet(
        "exact_ellipse",
        "Exact theory, elliptical patch: one leading edge while D-convex",
        (
            Line(
                r"$x_0 = x_L(y_0) = a\sqrt{1 - y_0^2/b^2},\qquad a^2 \leq b\,(b + 1/|\varphi_\gamma|)$",
                ("5.40a",),
            ),
            Line(
                r"$y_0(\mathbf{x}) = \dfrac{1/\varphi_\gamma - \sgn\varphi_\gamma\sqrt{1/\varphi_\gamma^2 - "
                r"(1 - a^2/b^2)\,(a^2 + 1/\varphi_\gamma^2 - \Gamma(\mathbf{x}))}}{1 - a^2/b^2}$",
                ("5.43",),
            ),
        ),
    ),
    EquationSet(
        "translational_uniform",
        "Uniform pressure, pure translational slip, rectangular patch (beyond the book, docs/LAWS.md)",
        (
            Line(
                r"$q_z = q_0 = \dfrac{F_z}{4ab},\qquad \xi_S = \dfrac{\mu q_0}{k\sigma},"
                r"\qquad \sigma_u = \dfrac{\mu F_z}{2C_\sigma}$"
            ),
            Line(
                r"$\mathbf{F}_t = C_\sigma\vsigma,\quad M_z = -\dfrac{aC_\sigma}{3}\sigma_y,"
                r"\qquad \sigma \leq \sigma_u$"
            ),
            Line(
                r"$\mathbf{F}_t = \mu F_z\left(1 - \dfrac{\sigma_u}{2\sigma}\right)"
                r"\dfrac{\vsigma}{\sigma},\quad "
                r"M_z = -\dfrac{\mu F_z}{2a}\,\xi_S\left(\dfrac{a}{2} - \dfrac{\xi_S}{6}\right)"
                r"\dfrac{\sigma_y}{\sigma},"
                r"\qquad \sigma > \sigma_u$"
            ),
        ),
    ),
    EquationSet(
        "translational_static_kinetic",
        "Static/kinetic friction, pure translational slip, rectangular patch (beyond the book, docs/LAWS.md)",
        (
            Line(
                r"$\Vert\mathbf{q}_t\Vert \leq \mu_s q_z$ (adhesion),    "
                r"$\Vert\mathbf{q}_t\Vert = \mu_k q_z$ (sliding),    $\mu_k \leq \mu_s$"
            ),
            Line(
                r"$\xi_S = 2a(1 - \theta),\qquad \theta = \dfrac{\sigma}{\sigma_s},"
                r"\qquad \sigma_s = \dfrac{3\mu_s F_z}{C_\sigma}$"
            ),
            Line(
                r"$\mathbf{F}_t = \left[C_\sigma\sigma(1 - \theta)^2 + \mu_k F_z\theta^2(3 - 2\theta)\right]"
                r"\dfrac{\vsigma}{\sigma},\qquad \theta < 1$"
            ),
            Line(
                r"$M_z = \left[C_\sigma a\sigma t^2\left(1 - \dfrac{4t}{3}\right)"
                r" - 3a\mu_k F_z t^2(1 - t)^2\right]"
                r"\dfrac{\sigma_y}{\sigma},\quad t = 1 - \theta$"
            ),
            Line(r"$\mathbf{F}_t = \mu_k F_z\dfrac{\vsigma}{\sigma},\qquad M_z = 0,\qquad \theta \geq 1$"),
        ),
    ),
)

# Which images apply to each model of the solver (SteadyResult.model; "numerical" for the
# march) on each patch: "rectangular", "elliptical" or "thin" (the rectangular line model).
_COMMON = {"rectangular": "stiffness_rect", "elliptical": "stiffness_ellipse", "thin": "stiffness_rect"}
MODELS: dict[str, dict[str, list[str]]] = {
    "vanishing_sliding": {shape: ["vanishing_sliding", stiff, "trail"] for shape, stiff in _COMMON.items()},
    "translational": {
        "rectangular": ["translational", "critical", "pressure", "stiffness_rect", "friction", "trail"],
        "elliptical": [
            "translational",
            "translational_ellipse",
            "critical",
            "pressure",
            "stiffness_ellipse",
            "friction",
            "trail",
        ],
        "thin": ["translational", "critical", "pressure", "stiffness_rect", "friction", "trail"],
    },
    "pure_spin": {"thin": ["pure_spin", "critical", "pressure", "stiffness_rect", "friction", "trail"]},
    "lateral_spin": {"thin": ["lateral_spin", "critical", "pressure", "stiffness_rect", "friction", "trail"]},
    "numerical": {
        shape: ["numerical", "friction", "pressure", "critical", stiff, "trail"]
        for shape, stiff in _COMMON.items()
    },
    # beyond the book (docs/LAWS.md): the rectangle and the thin tyre
    "translational_uniform": {
        shape: ["translational_uniform", "friction", "stiffness_rect", "trail"]
        for shape in ("rectangular", "thin")
    },
    "translational_static_kinetic": {
        shape: ["translational_static_kinetic", "pressure", "stiffness_rect", "trail"]
        for shape in ("rectangular", "thin")
    },
}
# the exact theory (Ch. 5): no thin tyre (the trajectories need a width)
_EXACT = {"rectangular": "exact_rect", "elliptical": "exact_ellipse"}
MODELS["exact_closed_form"] = {
    shape: ["exact_closed_form", "exact_kinematics", geo, stiff]
    for (shape, geo), stiff in zip(_EXACT.items(), ("stiffness_rect", "stiffness_ellipse"))
}
MODELS["exact_trajectories"] = {
    shape: ["exact_trajectories", "exact_kinematics", "exact_closed_form", geo, "friction", "pressure"]
    for shape, geo in _EXACT.items()
}
ALIASES = {
    "march": "numerical",
    "march-richardson": "numerical",
    "exact-closed-form": "exact_closed_form",  # SteadyResult.model of the exact theory
    "exact-trajectories": "exact_trajectories",
    "exact-march": "exact_trajectories",  # the same (5.4c), marched once per circle
}


# ---------------------------------------------------------------------------------------- rendering
def _text(fig: plt.Figure, s: str, ha: str) -> matplotlib.text.Text:
    return fig.text(0.0, 0.0, s, fontsize=FONT_PT, color=COLOR, ha=ha, va="center")


def _extent(t: matplotlib.text.Text, renderer) -> tuple[float, float]:
    bb = t.get_window_extent(renderer)
    return bb.width, bb.height


def render(eq: EquationSet, path: Path) -> tuple[int, int]:
    """Render one equation set to ``path``; returns (width, height) in pixels."""
    # 1. measure every equation and number on a scratch canvas
    scratch = plt.figure(figsize=(30, 4), dpi=DPI)
    renderer = scratch.canvas.get_renderer()
    sizes = []
    for line in eq.lines:
        w, h = _extent(_text(scratch, expand(line.text), "left"), renderer)
        nw, nh = _extent(_text(scratch, _number(line), "right"), renderer) if line.numbers else (0.0, 0.0)
        sizes.append((w, max(h, nh), nw))
    plt.close(scratch)
    eq_w = max(w for w, _, _ in sizes)
    num_w = max(nw for _, _, nw in sizes)
    width = PAD_PX + eq_w + (NUMBER_GAP_PX + num_w if num_w else 0.0) + PAD_PX
    height = PAD_PX + sum(h for _, h, _ in sizes) + LINE_GAP_PX * (len(sizes) - 1) + PAD_PX
    margin = 20.0  # generous canvas, cropped to the ink below
    W, H = width + 2 * margin, height + 2 * margin

    # 2. lay out: equations left-aligned, numbers right-aligned, centred on each other
    fig = plt.figure(figsize=(W / DPI, H / DPI), dpi=DPI)
    fig.patch.set_alpha(0.0)
    y = H - margin - PAD_PX
    for line, (_, h, _) in zip(eq.lines, sizes):
        yc = y - h / 2.0
        t = _text(fig, expand(line.text), "left")
        t.set_position(((margin + PAD_PX) / W, yc / H))
        if line.numbers:
            n = _text(fig, _number(line), "right")
            n.set_position(((W - margin - PAD_PX) / W, yc / H))
        y -= h + LINE_GAP_PX
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba()).copy()
    plt.close(fig)

    # 3. crop tightly to the inked pixels (plus PAD_PX) and write
    ink = np.argwhere(rgba[:, :, 3] > 0)
    (r0, c0), (r1, c1) = ink.min(axis=0), ink.max(axis=0)
    r0, c0 = max(r0 - PAD_PX, 0), max(c0 - PAD_PX, 0)
    r1, c1 = min(r1 + PAD_PX + 1, rgba.shape[0]), min(c1 + PAD_PX + 1, rgba.shape[1])
    img = Image.fromarray(np.ascontiguousarray(rgba[r0:r1, c0:c1]))  # RGBA, uint8
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path, format="PNG", optimize=True)
    return img.size


def _number(line: Line) -> str:
    return ", ".join(f"({n})" for n in line.numbers)


def build_index() -> dict:
    names = {s.name for s in SETS}
    for model, shapes in MODELS.items():
        for shape, images in shapes.items():
            unknown = [i for i in images if i not in names]
            if unknown:
                raise SystemExit(f"index: {model}/{shape} lists unknown images {unknown}")
    return {
        "version": 1,
        "description": "Equation images of the explorer (L. Romano, Advanced Brush Tyre Modelling, "
        "Springer 2022), rendered by docs/render_equations.py; models map to images per patch shape.",
        "shapes": ["rectangular", "elliptical", "thin"],
        "aliases": ALIASES,
        "images": {s.name + ".png": {"title": s.title, "equations": s.equations} for s in SETS},
        "models": {m: {sh: [i + ".png" for i in imgs] for sh, imgs in v.items()} for m, v in MODELS.items()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="image names to render (default: all)")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output directory (default: {OUT})")
    args = ap.parse_args(argv)
    known = {s.name: s for s in SETS}
    bad = [n for n in args.names if n not in known]
    if bad:
        ap.error(f"unknown image name(s) {', '.join(bad)}; valid: {', '.join(known)}")
    for name in args.names or list(known):
        w, h = render(known[name], args.out / f"{name}.png")
        print(f"{name}.png  {w} x {h} px")
    index = build_index()
    (args.out / "index.json").write_text(
        json.dumps(index, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    print(f"index.json  {len(index['images'])} images, {len(index['models'])} models")
    return 0


if __name__ == "__main__":
    sys.exit(main())
