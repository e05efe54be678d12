"""patchviz: brush-tyre contact-patch mechanics, after L. Romano, *Advanced Brush Tyre Modelling*
(Springer 2022). ``patchviz.solve`` and ``patchviz.sweep`` are the public entry points."""

__version__ = "0.1.0"


def solve(scenario, **kwargs):  # noqa: ANN001, ANN201 - thin lazy wrapper, documented in api
    from .api import solve as _solve

    return _solve(scenario, **kwargs)


def sweep(scenario, **kwargs):  # noqa: ANN001, ANN201
    from .api import sweep as _sweep

    return _sweep(scenario, **kwargs)


def solve_transient(scenario, **kwargs):  # noqa: ANN001, ANN201
    from .api import solve_transient as _solve_transient

    return _solve_transient(scenario, **kwargs)


__all__ = ["solve", "sweep", "solve_transient", "__version__"]
