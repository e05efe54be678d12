"""The numbers of a solution as one JSON-ready object: ``patchviz solve --json``, the exports'
``result.json`` and anything else that reports a result in plain numbers.

It sits just above the API (it reads a :class:`~patchviz.scenario.Scenario` and the results of
:mod:`patchviz.api`), so the command line and the exports share it without the exports
importing the command line.
"""

from __future__ import annotations

import math
from typing import Any

from .scenario import Scenario

_DROP_KEYS = ("edges", "fields")  # big arrays left out of the --json summary


def summary(scn: Scenario, result: Any) -> dict[str, Any]:
    """The ``--json`` object: ``result.to_dict()`` without big arrays, plus "scenario" (title) and
    "grid". Raises ValueError when a number is not finite; σcr and ϕcr of a tyre with μ = inf
    (vanishing sliding) are infinite by definition and given as the string "inf"."""
    d = {k: v for k, v in result.to_dict().items() if k not in _DROP_KEYS}
    d = {
        k: v
        for k, v in d.items()
        if not (isinstance(v, list) and any(isinstance(x, (list, dict)) for x in v))
    }
    d["scenario"] = scn.title
    d["grid"] = list(scn.solve.grid)
    vanishing = math.isinf(scn.tyre.mu)

    def check(key: str, v: Any) -> Any:
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return v
        if isinstance(v, (int, float)):
            x = float(v)
            if math.isfinite(x):
                return v
            if vanishing and key in ("sigma_cr", "phi_cr") and x > 0:
                return "inf"
            raise ValueError(f"the result {key} = {x!r} is not finite; check the scenario inputs")
        if isinstance(v, list):
            return [check(key, x) for x in v]
        if isinstance(v, dict):
            return {k: check(f"{key}.{k}", x) for k, x in v.items()}
        return v

    return {k: check(k, v) for k, v in d.items()}


def transient_summary(scn: Scenario, run: Any) -> dict[str, Any]:
    """The ``--json`` object of a transient scenario: "s" (m) and "models": {name: {"Fx", "Fy",
    "Mz"}} on the same s, plus "sigma_prime" and "delta" (m) of the full contact patch when it
    ran. Raises ValueError when a number is not finite."""
    d = run.to_dict()
    for name, out in d["models"].items():
        for k, v in out.items():
            if not all(math.isfinite(x) for x in v):
                raise ValueError(f"the {name} model gave a non-finite {k}; check the scenario inputs")
    d["scenario"] = scn.title
    d["grid"] = list(scn.solve.grid)
    return d
