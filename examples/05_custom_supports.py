"""Custom boundary conditions: a notched beam in three-point bending, written as a scene file.

    python examples/05_custom_supports.py [OUT_DIR]

Each [[supports]] table names a region (an edge, or a box [x0, y0, x1, y1] of particle centers)
and what each component does: "free", "fixed", "load" (= +w) or "-load" (= -w). P is the sum of
the reactions on the loaded components, times their signs.
"""

import sys
from pathlib import Path

import rigidint

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

scene_file = out / "beam.toml"
scene_file.write_text("""
title = "A small notched beam in three-point bending"

[specimen]
width = 24.0
height = 6.0

[particles]
gradation = "fuller"
d_min = 0.3
d_max = 0.9

[notch]
edge = "bottom"
depth = 1.5

[run]
w_max_over_peak = 3.0
max_events = 300

# left support: u_y = 0, and u_x = 0 at its leftmost particle (removes the rigid-body mode)
[[supports]]
region = [0.0, 0.0, 1.5, 1.0]
uy = "fixed"
anchor = true

# right support: a roller
[[supports]]
region = [22.5, 0.0, 24.0, 1.0]
uy = "fixed"

# the load: pushed down at mid-span
[[supports]]
region = [11.0, 5.0, 13.0, 6.0]
uy = "-load"
""")
sim = rigidint.Simulation(rigidint.load_scene(scene_file))
sim.run()
P, w = sim.peak
print(f"{sim.scene.title}: {sim.specimen.n_kept} particles, {len(sim.events)} events, "
      f"peak {P:.0f} lbf at a deflection of {w:.4g} in ({sim.stop_reason})")  # fmt: skip
