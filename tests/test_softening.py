"""Softening interfaces on whole specimens (docs/mechanics.md, 5a-5b): the energy follows G_F and
not the particles, the band of failed interfaces stays narrow; the brittle model fails both."""

from __future__ import annotations

import numpy as np
import pytest

import rigidint
from rigidint.studies import fpz

LIGAMENT = 6.0  # in^2: tension_softening.toml, (8 - 2) in x 1 in


def released_per_GF(seed: int, half: bool, G_F: float, softening: str = "linear") -> float:
    over = {"particles.seed": seed, "interfaces.G_F": G_F, "interfaces.softening": softening}
    if half:
        over |= {"particles.d_min": 0.125, "particles.d_max": 0.5}
    sim = rigidint.Simulation(rigidint.load_scene("tension_softening", over))
    events = sim.run()
    assert sim.stop_reason == "separated"
    return events[-1].energy_released / (G_F * LIGAMENT)


def test_released_energy_scales_with_G_F():
    """Ten times G_F, about ten times the energy to separation (the brittle model has none)."""
    lo, hi = released_per_GF(0, False, 0.005), released_per_GF(0, False, 0.05)
    assert 1.0 < lo < 2.5 and 1.0 < hi < 2.5  # measured 1.79 and 1.80 G_F per ligament area


@pytest.mark.slow
def test_energy_is_objective_on_halving_the_particles_and_the_brittle_one_is_not():
    seeds = range(3)
    soft = [np.mean([released_per_GF(s, h, 0.05) for s in seeds]) for h in (False, True)]
    brittle = [np.mean([released_per_GF(s, h, 0.05, "brittle") for s in seeds]) for h in (0, 1)]
    assert abs(soft[1] / soft[0] - 1) < 0.15  # measured +2 %
    assert abs(brittle[1] / brittle[0] - 1) > 0.3  # measured -57 %


def bands(D: float, seed: int, softening: str) -> tuple[float, float]:
    """(failed, energy): widths in d_max of the band holding 90 % of the failed interfaces
    (fpz.count_band) and of the post-peak released energy (fpz.process_zone), at the end."""
    over = {
        "specimen.width": D,
        "specimen.height": D,
        "notch.depth": D / 4,
        "particles.seed": seed,
        "interfaces.softening": softening,
        "run.stop_load_ratio": 0.0 if softening == "brittle" else 0.2,
        "run.w_max_over_peak": 6.0 if softening == "brittle" else 0.0,
    }
    sim = rigidint.Simulation(rigidint.load_scene("size_effect", over))
    sim.run()
    spec = sim.specimen
    failed = fpz.count_band(fpz.cracked_centers(spec, sim.engine.cracked), 1.6).width_dmax
    return failed, fpz.process_zone(spec, sim.events, 1.6).width_dmax


@pytest.mark.slow
def test_band_of_failed_interfaces_stays_narrow_with_softening():
    soft = np.mean([bands(32.0, s, "linear")[0] for s in (0, 1)])
    brittle = np.mean([bands(32.0, s, "brittle")[0] for s in (0, 1)])
    assert soft < 3.0  # measured 0.88 and 1.36 (1.3-2.1 over D = 8-64 in, docs/mechanics.md)
    assert brittle > 2 * soft  # measured 7.8 and 6.4
