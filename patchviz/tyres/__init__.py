"""Real tyres: measured data (CSV), Magic Formula property files (``.tir``) and the brush
parameters fitted to them.

- :mod:`patchviz.tyres.conventions`: the sign conventions (book, ISO/TYDEX, SAE) and their maps.
- :mod:`patchviz.tyres.measurements`: the CSV loader (:func:`load_measurements`).
- :mod:`patchviz.tyres.tir`: the ``.tir`` reader (:func:`read_tir`).
- :mod:`patchviz.tyres.magic_formula`: the Magic Formula evaluator (:class:`MagicFormula`).
- :mod:`patchviz.tyres.fit`: the least-squares fit of brush parameters (:func:`fit_brush`).
- :mod:`patchviz.tyres.overlay`: data, curves and residuals beside a scenario (:func:`overlay`).

Nothing here imports the explorer or the exports (layer of :mod:`patchviz.api`).
"""

from __future__ import annotations
