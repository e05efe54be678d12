"""patchviz.tyres sits at the level of patchviz.api (its imports are checked with every other
module's by tests/test_layers.py): importing it loads neither viser nor matplotlib."""

from __future__ import annotations

import subprocess
import sys


def test_importing_the_tyres_package_loads_no_viser_nor_matplotlib():
    code = (
        "import sys, patchviz.tyres.fit, patchviz.tyres.overlay, patchviz.tyres.relaxation; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'matplotlib')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
