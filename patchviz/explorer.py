"""Entry point of ``patchviz serve`` (the command line imports it lazily)."""

from __future__ import annotations

from .app.server import ExplorerServer, serve

__all__ = ["ExplorerServer", "serve"]
