"""Step a simulation one crack event at a time and look inside a state.

python examples/02_step_and_inspect.py
"""

import numpy as np

import rigidint

sim = rigidint.Simulation(rigidint.load_scene("paper1987"))
spec = sim.specimen  # the particles, the interfaces that exist, their stiffness and strength
print(f"{spec.n_kept} particles carry load, {spec.m} interfaces")

# step until the peak load has passed (P_after well below the highest P_peak)
while (ev := sim.step()) is not None:
    if ev.P_after < 0.8 * sim.peak[0]:
        break
print(f"event {ev.index}: w = {ev.w:.4g} in, P {ev.P_peak:.0f} -> {ev.P_after:.0f} lbf, "
      f"cracked interface(s) {ev.cracked}")  # fmt: skip

# the state just before that event's cracks: the cracking interface is at 100 % of its strength
before = sim.state(ev.index, before=True)
assert np.isclose(before.ratio[ev.cracked[0]], 1.0)
# and after them: forces, displacements, which interfaces are cracked
after = sim.state(ev.index)
top = np.argsort(after.ratio)[::-1][:5]
# above 1: the next event comes at a smaller w than this one (snap-back is real in this model)
print("most loaded intact interfaces now (Q_n / R_v):", np.round(after.ratio[top], 3))
i = int(spec.i[ev.cracked[0]])  # one of the two particles of the cracked interface
ux, uy, omega = after.u[i]
print(f"particle {i}: u = ({ux:.3g}, {uy:.3g}) in, rotation {omega:.3g} rad")
print(f"cracked so far: {int(after.cracked.sum())} interfaces; W_f = {ev.W_f:.4g} lbf in")
