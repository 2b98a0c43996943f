"""rigidint: the interface-element model of fracture in concrete (Zubelewicz & Bazant 1987)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rigidint")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
