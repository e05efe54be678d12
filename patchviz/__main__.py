"""``python -m patchviz``: the command line of :mod:`patchviz.cli`."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
