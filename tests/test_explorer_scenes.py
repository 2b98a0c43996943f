"""The large gallery scene builds for every seed a user may type into the explorer (0-19)."""

from __future__ import annotations

import pytest

import rigidint
from rigidint.errors import RigidintError
from rigidint.model.pipeline import Pipeline


def test_fuller_large_builds_for_seeds_0_to_19():
    scene = rigidint.load_scene("fuller_large")
    frac = scene.get("particles.aggregate_fraction")
    for seed in range(20):
        spec = Pipeline().specimen(scene.with_values(**{"particles.seed": seed}))
        p = spec.packing
        area = sum(3.141592653589793 * r * r for r in p.r) / (p.width * p.height)
        # the specimen is full: at most FULL_SHORTFALL short of the fraction asked for
        assert frac * (1 - 0.005) <= area <= frac * (1 + 1e-3), (seed, area)
        assert spec.n_kept > 9000


def test_a_fraction_well_above_the_dense_one_is_still_refused():
    scene = rigidint.load_scene("fuller_large", {"specimen.width": 12.0, "specimen.height": 12.0})
    with pytest.raises(RigidintError, match="aggregate_fraction: the discs do not fit"):
        Pipeline().specimen(scene.with_values(**{"particles.aggregate_fraction": 0.86}))
