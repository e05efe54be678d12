"""The friction-law base class (Python face). A law gives the adhesion limit μs (the largest
coefficient: adhesion holds while |K u_t| <= μs qz, (2.2a)), the sliding coefficient μ(v_s) at
the sliding speed v_s (m/s) (2.2b), and its compiled face (kind, p) for
:func:`patchviz.core.laws.friction.compiled.return_map`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..spec import LawSpec


class FrictionLaw:
    SPEC: LawSpec
    KIND: int
    #: True when μ depends on the sliding speed (the solvers then need the rolling speed Vr)
    SPEED: bool = False

    @property
    def name(self) -> str:
        return self.SPEC.name

    @property
    def mu_static(self) -> float:  # pragma: no cover
        raise NotImplementedError

    @property
    def mu_min(self) -> float:
        """The smallest coefficient while sliding (μk; μ for Coulomb)."""
        return self.mu_static

    def mu_at(self, v_s: Any) -> np.ndarray:  # pragma: no cover
        """Sliding coefficient at the sliding speed v_s (m/s)."""
        raise NotImplementedError

    def compiled(self, Vr: float) -> tuple[int, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    @property
    def is_coulomb(self) -> bool:
        """One coefficient (μs = μk, no speed): Coulomb's law in effect."""
        return False

    def to_dict(self) -> dict[str, Any]:
        from ..spec import law_params

        return law_params(self)


class TwoCoefficients:
    """A law with a static and a kinetic coefficient (fields ``mu_s``, ``mu_k``): the check
    0 < μk <= μs after the spec's ranges, and μs as the adhesion limit (2.2)."""

    def __post_init__(self) -> None:
        from ..spec import check_params

        check_params(self)
        if self.mu_k > self.mu_s:  # type: ignore[attr-defined]
            raise ValueError(
                f"tyre.friction.mu_k = {self.mu_k!r} is out of range; valid range: "  # type: ignore[attr-defined]
                f"0 < mu_k <= mu_s = {self.mu_s!r}"  # type: ignore[attr-defined]
            )

    @property
    def mu_static(self) -> float:
        return self.mu_s  # type: ignore[attr-defined]
