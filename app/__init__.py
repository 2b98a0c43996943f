"""rigidint's browser explorer (viser): ``build_app(server)``, or ``rigidint serve``."""

import rigidint  # noqa: F401  (first: it sets the BLAS threads before numpy loads)

from .explorer import App, build_app

__all__ = ["App", "build_app"]
