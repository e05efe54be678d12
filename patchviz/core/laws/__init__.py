"""Pressure and friction laws as first-class parts of the core.

A law is a small frozen dataclass in its own module (``pressure/<name>.py``,
``friction/<name>.py``) with

* a declarative parameter spec (``SPEC``: :class:`~.spec.LawSpec` of :class:`~.spec.Param`),
  read by the scenario loader, error messages, docs and the explorer's controls;
* a Python face: pressure laws give ``qz(geo, xi, eta)``, ``strip_loads``, ``qz_line``,
  ``peak`` and ``centre_of_pressure``; friction laws ``mu_static`` and ``mu_at(v_s)``;
* a compiled face: ``compiled(...) -> (kind, p)``, an integer kind and a float parameter array
  read by one numba function per family, :func:`~.pressure.compiled.qz_at` and
  :func:`~.friction.compiled.return_map` (with the tangent the compliant-carcass Newton needs).
  A pressure law without a kind of its own is sampled into the TABLE kind automatically.

Registration: decorate the class with :func:`register`; :func:`list_laws` lists every
registered law with its spec and :func:`build` makes one from a scenario table.
"""

from . import friction, pressure
from .friction import Coulomb, FrictionLaw, StaticKinetic, Velocity
from .pressure import Asymmetric, Bimodal, Parabolic, Power, PressureLaw, Table, Uniform
from .spec import FAMILIES, LawSpec, Param, build, law_class, list_laws, register, unregister

#: rolling speed used when none is given, m/s (only speed-dependent laws read it)
DEFAULT_VR = 10.0

__all__ = [
    "FAMILIES", "LawSpec", "Param", "build", "law_class", "list_laws", "register", "unregister",
    "PressureLaw", "Parabolic", "Uniform", "Power", "Asymmetric", "Bimodal", "Table",
    "FrictionLaw", "Coulomb", "StaticKinetic", "Velocity", "friction", "pressure", "DEFAULT_VR",
]  # fmt: skip
