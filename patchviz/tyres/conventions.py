"""Sign conventions of tyre data and their map to the book's axes.

The book (after Pacejka) puts x forward, y to the right and z down, with forces acting on the
tyre; a positive slip angle α = arctan κy (1.11), (1.12a) is the wheel travelling to the left of
its heading, and the lateral force then points to the right: Fy > 0 for α > 0 (Ft = Cσσ, (3.14)).

=========  ========================  ==========================  ========================
quantity   book                      ``iso`` (ISO 8855 / TYDEX    ``sae`` (SAE J670)
                                     W axes, MF property files)
=========  ========================  ==========================  ========================
axes       x fwd, y right, z down    x fwd, y left, z up         x fwd, y right, z down
α          α                         α                           −α
κ          κ                         κ                           κ
γ          γ                         γ                           γ
Fx         Fx                        Fx                          Fx
Fy         Fy                        −Fy                         Fy
Mz         Mz                        −Mz                         Mz
Fy at α>0  > 0                       < 0                         < 0
=========  ========================  ==========================  ========================

γ is a rotation about the common forward axis, the same physical rotation in the three frames
(top of the wheel towards +y of the book). κ = −Vsx/Vx is positive when driving in all three.
For the pure-slip curves of a tyre symmetric in α the ``iso`` and ``sae`` maps give the same
result (Fy and Mz are odd in α); they differ for camber and for asymmetric (conicity) data.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CONVENTIONS = ("book", "iso", "sae")

# (sign of α, sign of Fy, sign of Mz) of the convention relative to the book's
_SIGNS: dict[str, tuple[float, float, float]] = {
    "book": (1.0, 1.0, 1.0),
    "iso": (1.0, -1.0, -1.0),
    "sae": (-1.0, 1.0, 1.0),
}


def check_convention(name: Any, where: str = "convention") -> str:
    """``name`` lower-cased when it is one of :data:`CONVENTIONS`; else a ValueError."""
    if isinstance(name, str) and name.strip().lower() in CONVENTIONS:
        return name.strip().lower()
    raise ValueError(f"{where} = {name!r} is not valid; valid values: {', '.join(CONVENTIONS)}")


def to_book(
    convention: str,
    alpha: Any = None,
    Fy: Any = None,
    Mz: Any = None,
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(α, Fy, Mz) of ``convention`` in the book's axes (the table above); None stays None.
    κ, γ and Fx are the same in every convention. The map is its own inverse."""
    sa, sf, sm = _SIGNS[check_convention(convention)]
    out = []
    for v, s in ((alpha, sa), (Fy, sf), (Mz, sm)):
        out.append(None if v is None else s * np.asarray(v, dtype=float))
    return out[0], out[1], out[2]


from_book = to_book  # every map is a set of sign flips, its own inverse
