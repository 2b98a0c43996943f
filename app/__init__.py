"""rigidint's browser explorer (viser): ``build_app(server)``, or ``rigidint serve``."""

from .explorer import App, build_app

__all__ = ["App", "build_app"]
