"""Every third-party module the package imports is declared in pyproject.toml, and the README
starts with the two set-up commands."""

from __future__ import annotations

import ast
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# import name -> distribution name
DIST = {
    "numpy": "numpy",
    "scipy": "scipy",
    "numba": "numba",
    "viser": "viser",
    "trimesh": "trimesh",
    "matplotlib": "matplotlib",
    "websockets": "websockets",
    "mpl_toolkits": "matplotlib",  # mplot3d ships with matplotlib
    "tomli": "tomli",
}


def _declared() -> set[str]:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    deps = meta["project"]["dependencies"]
    return {re.split(r"[<>=!~;\[ ]", d, maxsplit=1)[0].strip().lower() for d in deps}


def _imported_top_level() -> set[str]:
    names: set[str] = set()
    for path in (ROOT / "patchviz").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    stdlib = set(sys.stdlib_module_names) | {"tomllib"}
    return {n for n in names if n not in stdlib and n != "patchviz"}


def test_every_imported_package_is_a_declared_dependency():
    declared = _declared()
    for mod in sorted(_imported_top_level()):
        assert mod in DIST, f"patchviz imports {mod!r}: add it to pyproject.toml and to DIST in this test"
        assert DIST[mod] in declared, (
            f"patchviz imports {mod!r} but pyproject.toml does not declare {DIST[mod]!r}"
        )


def test_readme_starts_with_the_two_commands():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```sh\n(.*?)```", text, re.S)
    assert block and text.index(block.group(0)) < 200
    lines = [ln for ln in block.group(1).splitlines() if ln.strip()]
    assert len(lines) == 2
    assert "pip install ." in lines[0] and lines[0].rstrip().endswith("patchviz")
    assert '".[test]"' in lines[1] and lines[1].rstrip().endswith("pytest")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "venv" in ci and 'pip install ".[test]"' in ci and "\npytest" in ci


def test_every_package_is_installed():
    """A non-editable install takes only the packages listed in pyproject.toml: every folder of
    patchviz with an __init__.py must be there (a missing one installs a broken patchviz)."""
    root = ROOT
    meta = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(meta["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(root).parts)
        for p in (root / "patchviz").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
