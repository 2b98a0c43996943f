"""Use your own particles: a CSV with columns x, y, r (in), one disc per row.

    python examples/03_own_particles.py [OUT_DIR]

Here the discs are a jittered hexagonal arrangement; any packing works as long as the discs do
not overlap or touch (rigidint checks, and says which two do).
"""

import sys
from pathlib import Path

import numpy as np

import rigidint

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

rng = np.random.default_rng(1)
d, width, height = 1.0, 12.0, 12.0  # in: spacing and specimen size
rows = []
for k, y in enumerate(np.arange(0.5, height, d * np.sqrt(3) / 2)):
    for x in np.arange(0.5 + (k % 2) * d / 2, width - 0.4, d):
        rows.append((float(x + rng.uniform(-0.03, 0.03)), float(y), float(rng.uniform(0.40, 0.46))))
csv = out / "my_discs.csv"
csv.write_text("x,y,r\n" + "".join(f"{x!r},{y!r},{r!r}\n" for x, y, r in rows))

scene = rigidint.load_scene(
    "paper1987",
    {
        "particles.file": str(csv.resolve()),
        "specimen.width": width,
        "specimen.height": height,
        "notch.depth": 3.0,
        "interfaces.beta": 1.3,
    },
)
sim = rigidint.Simulation(scene)
sim.run()
P, w = sim.peak
print(f"{len(rows)} discs from {csv}: {sim.specimen.m} interfaces, {len(sim.events)} events, "
      f"peak {P:.0f} lbf at w = {w:.4g} in ({sim.stop_reason})")  # fmt: skip
