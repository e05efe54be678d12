"""The floors of patchviz, each guarded: a module imports only from its own floor and below.

core (pure numpy/scipy/numba) <- scenario <- api/sweeps <- viz (pure builders, no viser) <- export
<- app (viser) <- cli. Every import of every module, also the ones inside functions, is read from
the source (ast), so a late import cannot hide an upward dependency.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PKG = pathlib.Path(__file__).resolve().parents[1] / "patchviz"

FLOORS = ("core", "scenario", "api", "viz", "export", "app", "cli")
# top-level modules and sub-packages -> floor; a new module must be placed here (a test says so)
PLACES = {
    "core": "core",
    "scenario": "scenario",
    "presets": "scenario",
    "lessons": "scenario",
    "api": "api",
    "sweeps": "api",
    "summary": "api",
    "equations": "api",
    "tyres": "api",
    "data": "api",  # the embedded default scenario (package data)
    "static": "api",
    "viz": "viz",
    "export": "export",
    "app": "app",
    "explorer": "app",
    "cli": "cli",
    "__main__": "cli",
    "__init__": "api",  # patchviz.solve / sweep / solve_transient re-export the API lazily
}
# a third-party package -> the lowest floor allowed to use it (the offline HTML export records
# its scene with a throwaway viser server)
EXTERNAL = {"viser": "export", "trimesh": "viz", "matplotlib": "export"}


def _place(parts: tuple[str, ...]) -> str:
    """The floor of ``patchviz.<parts>``."""
    if not parts:
        return PLACES["__init__"]
    head = parts[0]
    if head not in PLACES:
        raise KeyError(head)
    return PLACES[head]


def _module_parts(path: pathlib.Path) -> tuple[str, ...]:
    rel = path.relative_to(PKG).with_suffix("")
    return tuple(rel.parts)


def _imports(parts: tuple[str, ...], code: str) -> list[tuple[str, int]]:
    """(absolute module name, line) of every import in the source ``code`` of module
    ``patchviz.<parts>`` (relative imports resolved)."""
    package = ("patchviz", *parts[:-1])
    out = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                base = node.module or ""
            else:
                anchor = package[: len(package) - (node.level - 1)]
                base = ".".join(anchor + ((node.module,) if node.module else ()))
            out.append((base, node.lineno))
            if node.level and not node.module:  # "from . import x": x may be a module
                out += [(f"{base}.{a.name}", node.lineno) for a in node.names]
    return out


def violations(parts: tuple[str, ...], code: str) -> list[str]:
    """The upward imports of module ``patchviz.<parts>`` with source ``code``."""
    own = FLOORS.index(_place(parts))
    bad = []
    for name, line in _imports(parts, code):
        top = name.split(".")[0]
        if top == "patchviz":
            sub = tuple(name.split(".")[1:])
            if sub and sub[0] not in PLACES:
                continue  # a name imported from the package root, e.g. __version__
            floor = FLOORS.index(_place(sub))
        elif top in EXTERNAL:
            floor = FLOORS.index(EXTERNAL[top])
        else:
            continue
        if floor > own:
            bad.append(
                f"{'/'.join(parts)}.py:{line} imports {name} ({FLOORS[floor]}) from the {FLOORS[own]} floor"
            )
    return bad


SOURCES = sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_module_has_a_floor():
    for path in SOURCES:
        parts = _module_parts(path)
        assert parts[0] in PLACES, f"{path.relative_to(PKG)}: place it on a floor in tests/test_layers.py"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PKG)))
def test_no_upward_import(path: pathlib.Path):
    assert violations(_module_parts(path), path.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize(
    ("parts", "code"),
    [
        (("core", "steady"), "def f():\n    from ..app import session\n"),  # late, relative
        (("viz", "scene"), "import viser\n"),  # viz builders are pure
        (("export", "bundle"), "from ..cli import summary\n"),  # the old loop
        (("scenario",), "from patchviz.api import solve\n"),
        (("api",), "from . import viz\n"),
    ],
)
def test_the_guard_sees_an_upward_import(parts, code):
    assert len(violations(parts, code)) == 1
