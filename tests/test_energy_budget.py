"""The energy budget of a tension specimen (studies/energy.py, docs/mechanics.md 5a): its parts
add up exactly, and the crack path is a separating set of broken interfaces."""

from __future__ import annotations

import numpy as np
import pytest

import rigidint
from rigidint.studies import energy, fpz


@pytest.mark.parametrize("softening", ["linear", "brittle"])
def test_budget_parts_add_up_and_the_path_separates(softening):
    sim = rigidint.Simulation(
        rigidint.load_scene("tension_softening", {"interfaces.softening": softening})
    )
    ev = sim.run()
    eng, spec = sim.engine, sim.specimen
    assert sim.stop_reason == "separated"
    b = energy.budget(eng)
    assert b.released == ev[-1].energy_released
    assert b.teeth == pytest.approx(ev[-1].W_f, rel=1e-9)
    assert b.on_path + b.off_path == pytest.approx(b.teeth, rel=1e-12)
    assert 0 < b.on_path < b.teeth and b.redistribution > 0  # a jump releases more than W_f
    e = energy.tooth_energy(eng)
    path = energy.crack_path(spec, e, eng.cracked | eng.gone)
    # the path alone separates the specimen, up to a few hinges (intact, carrying nothing)
    intact_on_path = int((path & ~(eng.cracked | eng.gone)).sum())
    assert fpz.cracks_to_separate(spec, path, np.zeros(spec.m, bool)) == 0
    assert intact_on_path <= energy.MAX_INTACT
    # minimal: giving back any one broken path interface with energy reconnects top and bottom
    k = int(np.flatnonzero(path & (e > 0))[0])
    less = path.copy()
    less[k] = False
    assert fpz.cracks_to_separate(spec, less, np.zeros(spec.m, bool)) > 0
    assert b.path_area == pytest.approx(
        float((spec.network.A[spec.network_id] * spec.thickness)[path].sum())
    )
