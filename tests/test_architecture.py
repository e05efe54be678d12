"""The physics core is pure numpy/scipy/numba: it never imports viser (nor the app)."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

CORE = pathlib.Path(__file__).resolve().parents[1] / "patchviz" / "core"
FORBIDDEN = ("viser", "trimesh", "patchviz.app", "patchviz.viz", "patchviz.export")


def test_core_sources_import_no_viser():
    for path in CORE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for n in names:
                assert not any(n == f or n.startswith(f + ".") for f in FORBIDDEN), f"{path.name} imports {n}"


def test_importing_core_and_api_does_not_load_viser():
    code = (
        "import sys, patchviz.core, patchviz.core.steady, patchviz.core.closed, patchviz.core.slips, "
        "patchviz.api, patchviz.sweeps; "
        "bad = [m for m in sys.modules if m == 'viser' or m.startswith('viser.')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
