"""The numbers the notes of the "beyond the book" presets quote, and how patchviz computes each
from its preset (:mod:`patchviz.export.figures` sets them side by side in the index, as it does
the book's numbers of :mod:`patchviz.export.book`).

``NOTES["beyond_uniform_pressure"]`` is a tuple of :class:`~patchviz.export.book.BookValue`:
``printed`` is the text as the preset's note quotes it (a test checks that the note contains
it), ``expected``/``tol`` the number and its rounding, ``compute(scenario)`` evaluates it on the
preset (its grid set by the caller). The presets beyond the book are keyed by their file stem.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import api
from ..scenario import Scenario
from ..viz.viewplan import book_baseline
from .book import BookValue

GROUP = "Beyond the book"  # the [meta] reference of these presets starts with it
SPEEDS = (2.0, 10.0, 30.0)  # m/s: the speeds of the speed-dependence note
TIMED_SPEEDS = (10.0, 20.0)  # m/s: the two runs of the transient-in-time note
RISE = 0.63  # the share of the steady force of the relaxation time


def _fy(scn: Scenario) -> float:
    return float(api.solve(scn, fields=False).Fy)


def _book_fy(scn: Scenario) -> float:
    return _fy(book_baseline(scn))


def _mz(scn: Scenario) -> float:
    return float(api.solve(scn, fields=False).Mz)


def _book_mz(scn: Scenario) -> float:
    return float(api.solve(book_baseline(scn), fields=False).Mz)


def _adhesion_mm(scn: Scenario) -> float:
    return 1e3 * float(api.solve(scn).adhesion_length())


def _fy_at_sigma(sigma_y: float) -> Callable[[Scenario], float]:
    return lambda scn: _fy(scn.replace_slip(sigma_y=sigma_y))


def _fy_at_speed(vr: float) -> Callable[[Scenario], float]:
    return lambda scn: _fy(scn.with_overrides([("slip", "Vr", vr)]))


def sliding_zones(scn: Scenario) -> float:
    """The number of sliding zones on the centre row (η nearest 0) of the steady solution."""
    r = api.solve(scn)
    j = int(np.argmin(np.abs(r.grid.eta)))
    n = int(r.grid.row_nodes[j]) if hasattr(r.grid, "row_nodes") else r.fields.adhesion.shape[1]
    sl = ~np.asarray(r.fields.adhesion[j][:n], dtype=bool)
    return float(np.sum(sl[1:] & ~sl[:-1]) + sl[0])


def rise_time(run: api.TransientRun, level: float, model: str = "full_contact_patch") -> float:
    """The time t = s/Vr (s) at which the lateral force of ``model`` first reaches ``level`` (N),
    interpolated linearly between the stored points; NaN when it never does."""
    t = run.t if run.t is not None else np.asarray(run.s) / run.scenario.slip.rolling_speed
    fy = np.asarray(run.models[model]["Fy"], dtype=float)
    hit = np.nonzero(fy >= level)[0] if level > 0 else np.nonzero(fy <= level)[0]
    if hit.size == 0:
        return float("nan")
    i = int(hit[0])
    if i == 0:
        return float(t[0])
    return float(np.interp(level, [fy[i - 1], fy[i]], [t[i - 1], t[i]]))


def timed_run(scn: Scenario, vr: float) -> api.TransientRun:
    """The transient of ``scn`` at the rolling speed ``vr`` (m/s): its input in time gives
    s = Vr·t, so the distance run stays and the time scale changes."""
    return api.solve_transient(scn.with_overrides([("slip", "Vr", vr)]))


def _rise_ms(vr: float) -> Callable[[Scenario], float]:
    def f(scn: Scenario) -> float:
        steady = _fy(scn.replace(transient=None))
        return 1e3 * rise_time(timed_run(scn, vr), RISE * steady)

    return f


NOTES: dict[str, tuple[BookValue, ...]] = {
    "beyond_uniform_pressure": (
        BookValue("Fy, uniform pressure", "σu = μFz/(2Cσ) = 0.05 gives Fy = 2250 N", "N", _fy, 2250.0, 0.5),
        BookValue("Fy, the book's parabola", "against 2111 N", "N", _book_fy, 2111.0, 0.5),
        BookValue("Mz, uniform pressure", "Mz = −37.5 N·m", "N m", _mz, -37.5, 0.05),
        BookValue("Mz, the book's parabola", "against −22.2 N·m", "N m", _book_mz, -22.2, 0.05),
        BookValue("adhesion length ξS", "ξS = 75 mm", "mm", _adhesion_mm, 75.0, 0.5),
    ),
    "beyond_bimodal_pressure": (
        BookValue("sliding zones on the centre row", "2 sliding zones", "–", sliding_zones, 2.0, 0.0),
        BookValue("Fy, bimodal pressure", "Fy = 2208 N", "N", _fy, 2208.0, 0.5),
        BookValue("Fy, the book's parabola", "against 2352 N for the parabola", "N", _book_fy, 2352.0, 0.5),
    ),
    "beyond_static_kinetic": (
        BookValue("break-away point ξS", "ξS = 2a(1 − σ/σcr,s) = 100 mm", "mm", _adhesion_mm, 100.0, 0.5),
        BookValue("Fy at σy = 0.1", "= 1878 N at σy = 0.1", "N", _fy_at_sigma(0.1), 1878.0, 0.5),
        BookValue("Fy at σy = 0.2", "2222 N at 0.2", "N", _fy_at_sigma(0.2), 2222.0, 0.5),
        BookValue("Fy in full sliding (σy = 0.3)", "μkFz = 2100 N", "N", _fy_at_sigma(0.3), 2100.0, 0.5),
    ),
    "beyond_speed_dependence": tuple(
        BookValue(f"Fy at Vr = {vr:g} m/s", f"{fy:.0f} N at {'Vr = ' if vr == SPEEDS[0] else ''}{vr:g} m/s",
                  "N", _fy_at_speed(vr), fy, 0.5)
        for vr, fy in zip(SPEEDS, (2464.0, 2410.0, 2364.0))
    ),
    "beyond_transient_time": (
        BookValue("steady Fy", "steady 1648 N", "N", lambda s: _fy(s.replace(transient=None)), 1648.0, 0.5),
        *(
            BookValue(f"t to 63 % of the steady Fy, Vr = {vr:g} m/s", f"t = {t:.1f} ms at Vr = {vr:g} m/s",
                      "ms", _rise_ms(vr), t, 0.05)
            for vr, t in zip(TIMED_SPEEDS, (13.8, 7.4))
        ),
    ),
}  # fmt: skip


def note_values(key: str, scn: Scenario) -> tuple[tuple[BookValue, float], ...]:
    """(quoted value, computed value) of one preset beyond the book."""
    return tuple((bv, float(bv.compute(scn))) for bv in NOTES.get(key, ()))


__all__ = ["GROUP", "NOTES", "note_values", "rise_time", "sliding_zones", "timed_run"]
