"""patchviz.tyres sits at the level of patchviz.api: it never imports the plots, the exports, the
explorer or the command line (and so never loads viser or matplotlib)."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

TYRES = pathlib.Path(__file__).resolve().parents[1] / "patchviz" / "tyres"
UPWARD = ("viser", "matplotlib", "patchviz.viz", "patchviz.export", "patchviz.app", "patchviz.cli")
RELATIVE_UPWARD = ("viz", "export", "app", "cli", "explorer")


def test_tyres_sources_import_nothing_above_the_api():
    for path in TYRES.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.level == 0:
                    names = [node.module]
                elif node.level == 2:  # from ..x import
                    assert node.module.split(".")[0] not in RELATIVE_UPWARD, (
                        f"{path.name} imports ..{node.module}"
                    )
            for n in names:
                assert not any(n == f or n.startswith(f + ".") for f in UPWARD), f"{path.name} imports {n}"


def test_importing_the_tyres_package_loads_no_viser_nor_matplotlib():
    code = (
        "import sys, patchviz.tyres.fit, patchviz.tyres.overlay, patchviz.tyres.relaxation; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'matplotlib')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
