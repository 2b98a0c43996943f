"""rigidint: the interface-element model of fracture in concrete (Zubelewicz & Bazant 1987).

The public API (see the README, "Python API")::

    import rigidint
    sim = rigidint.Simulation(rigidint.load_scene("paper1987"))
    sim.run()
    print(sim.peak, len(sim.events))
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rigidint")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

from .api import Simulation, load_scene, scenes  # noqa: E402
from .errors import RigidintError  # noqa: E402
from .scene import Scene  # noqa: E402
from .solve.engine import State  # noqa: E402
from .solve.events import Event  # noqa: E402

__all__ = [
    "Event",
    "RigidintError",
    "Scene",
    "Simulation",
    "State",
    "__version__",
    "load_scene",
    "scenes",
]
