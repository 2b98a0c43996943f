"""A small sweep: the peak load over beta and seeds, in plain Python.

    python examples/04_small_sweep.py

For ensembles on many cores or a cluster (resumable, with plots), use the command line:
``rigidint sweep paper1987 --seeds 0:100 --set interfaces.beta=1.1,1.2,1.3 --out sweep``.
"""

import statistics

import rigidint

base = rigidint.load_scene("paper1987", {"run.w_max_over_peak": 2.0})
for beta in (1.1, 1.2, 1.3):
    peaks = []
    for seed in range(3):
        sim = rigidint.Simulation(
            base.with_values(**{"interfaces.beta": beta, "particles.seed": seed})
        )
        sim.run()
        peaks.append(sim.peak[0])
    print(f"beta = {beta}: P_peak = {statistics.mean(peaks):.0f} +- {statistics.stdev(peaks):.0f} "
          f"lbf over seeds 0-2")  # fmt: skip
