"""Run a packaged scene from Python and plot its sawtooth load-displacement curve (Fig. 3a).

    python examples/01_run_and_plot.py [OUT_DIR]

Needs matplotlib (pip install "rigidint[report]").
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no window: write a PNG
import matplotlib.pyplot as plt

import rigidint

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

# a packaged scene by name (`rigidint scenes` lists them); overrides work like --set
scene = rigidint.load_scene("paper1987", {"interfaces.beta": 1.2})
sim = rigidint.Simulation(scene)
events = sim.run()  # event by event, to the scene's stop rule (6x the peak displacement)

P_peak, w_peak = sim.peak
print(f"{scene.title}: {len(events)} events ({sim.stop_reason}), peak {P_peak:.0f} lbf "
      f"at w = {w_peak * 1e3:.4f} x 1e-3 in")  # fmt: skip

# the sawtooth: each event climbs its secant line to P_peak, then drops to P_after at the same w
w, P = [0.0], [0.0]
for ev in events:
    w += [ev.w, ev.w]
    P += [ev.P_peak, ev.P_after]
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.plot([x * 1e3 for x in w], P, color="black", lw=1)
ax.set_xlabel("w (1e-3 in)")
ax.set_ylabel("P (lbf)")
ax.set_title("P-w, event by event")
fig.tight_layout()
fig.savefig(out / "p_w.png", dpi=120)
print(f"-> {out / 'p_w.png'}")
