"""The viser explorer (imports viser; the physics core never imports this package)."""

from .server import ExplorerServer, serve

__all__ = ["ExplorerServer", "serve"]
