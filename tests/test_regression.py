"""Pinned regression values: every gallery scene at seed 0, as the model gives them today.

An unintended change of the model (packing, network, specimen, engine, stop rules) fails here.
Change a pinned value only on purpose, with a note in the commit saying why. Floats to 1e-9
relative (the engines agree to about 1e-13); counts exactly. fuller_large (9,507 discs) is pinned
over its first 100 events here and to its stop in the slow set.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import rigidint

REL = 1e-9
#: looser pins, with why: with closure and friction the contact iteration of compression_platens
#: takes a different number of solves on each engine (its opening is not unique where part of the
#: specimen is a mechanism); the events and loads agree to 1e-13, but W_f, which counts every
#: stiffness drop of the iteration, differs by about 4e-6 between engines
LOOSE = {("compression_platens", "W_f"): 1e-4}

PINS = {
    "precracked": dict(
        generated=264,
        kept=261,
        interfaces=603,
        cut_by_notch=14,
        events=82,
        cracked=82,
        left=0,
        P_peak=1594.8353705323864,
        w_peak=4.302538488414251e-05,
        W_f=0.030501191307388202,
        stop="w_max",
    ),
    "beta_dense": dict(
        generated=264,
        kept=263,
        interfaces=702,
        cut_by_notch=8,
        events=195,
        cracked=195,
        left=0,
        P_peak=3028.9626864753027,
        w_peak=5.993604579693585e-05,
        W_f=0.15989954441413634,
        stop="w_max",
    ),
    "beta_sparse": dict(
        generated=264,
        kept=262,
        interfaces=517,
        cut_by_notch=6,
        events=75,
        cracked=75,
        left=0,
        P_peak=651.2635703309472,
        w_peak=2.9210199222669096e-05,
        W_f=0.005687806945926514,
        stop="w_max",
    ),
    "compression": dict(
        generated=293,
        kept=292,
        interfaces=680,
        cut_by_notch=0,
        events=336,
        cracked=22,
        left=0,
        P_peak=1533.754838536896,
        w_peak=8.039798640785161e-05,
        W_f=0.036233070684084795,
        stop="stop_load_ratio",
    ),
    "compression_platens": dict(
        generated=293,
        kept=292,
        interfaces=680,
        cut_by_notch=0,
        events=473,
        cracked=28,
        left=0,
        P_peak=1655.0226701498261,
        w_peak=9.517654150971719e-05,
        W_f=0.054051774927971134,
        stop="stop_load_ratio",
    ),
    "fuller_large": dict(
        generated=9507,
        kept=9506,
        interfaces=23284,
        cut_by_notch=44,
        events=100,
        cracked=100,
        left=0,
        P_peak=3120.2756973697637,
        w_peak=7.239407624816959e-05,
        W_f=0.0026159858206393246,
        stop="max_events",
    ),
    "lattice": dict(
        generated=295,
        kept=295,
        interfaces=816,
        cut_by_notch=0,
        events=156,
        cracked=608,
        left=0,
        P_peak=4826.668906627055,
        w_peak=0.00024843321462786165,
        W_f=0.6469576724911944,
        stop="w_max",
    ),
    "paper1987": dict(
        generated=264,
        kept=262,
        interfaces=611,
        cut_by_notch=7,
        events=102,
        cracked=102,
        left=0,
        P_peak=1832.7369346503954,
        w_peak=4.242765047113874e-05,
        W_f=0.03839389595764703,
        stop="w_max",
    ),
    # power-diagram facets, stiffness over the center distance, boundary interfaces (the
    # cells' facets on the edges: 264 kept discs and 758 interfaces, boundary ones included),
    # grips bonded 1.6 in deep
    "paper1987_power": dict(
        generated=264,
        kept=264,
        interfaces=758,
        cut_by_notch=8,
        events=302,
        cracked=302,
        left=0,
        P_peak=3345.154451344622,
        w_peak=0.001824233335657736,
        W_f=4.088769546488369,
        stop="w_max",
    ),
    # boundary = "interfaces", bonded_layer = 1.6, gaps 0.05-0.1; interfaces counts
    # the boundary interfaces too
    "paper1987_grips": dict(
        generated=264,
        kept=262,
        interfaces=617,
        cut_by_notch=5,
        events=120,
        cracked=120,
        left=0,
        P_peak=1650.7208292388098,
        w_peak=0.00010489451906196659,
        W_f=0.07703731846912028,
        stop="w_max",
    ),
    # the successor of paper1987_grips for the crack band (24 in high, cracked shear dropped)
    "crack_band": dict(
        generated=264,
        kept=263,
        interfaces=597,
        cut_by_notch=6,
        events=17,
        cracked=17,
        left=1,
        P_peak=797.4334702974876,
        w_peak=0.0001328626254521827,
        W_f=0.011640823911475766,
        stop="w_max",
    ),
    "tension_unnotched": dict(
        generated=264,
        kept=262,
        interfaces=618,
        cut_by_notch=0,
        events=155,
        cracked=155,
        left=0,
        P_peak=2198.6396996285484,
        w_peak=4.7271007600403205e-05,
        W_f=0.0636570137674037,
        stop="w_max",
    ),
    # re-pinned: the similar series now shows Bazant's size effect (narrow gaps,
    # bonded grips, calibrated material)
    "size_effect": dict(
        generated=98,
        kept=98,
        interfaces=227,
        cut_by_notch=4,
        events=81,
        cracked=9,
        left=1,
        P_peak=2371.995255695145,
        w_peak=0.0008149036338225875,
        W_f=0.45454665349389145,
        stop="stop_load_ratio",
    ),
    # re-pinned: 80 teeth (was 40: the sequentially linear jumps' share halves),
    # narrow gaps, bonded grips, G_F = 0.02, grips that hold u_x = 0 (the energy check,
    # docs/mechanics.md 5a); at separation every disc leaves (no load path is left)
    "tension_softening": dict(
        generated=253,
        kept=252,
        interfaces=602,
        cut_by_notch=5,
        events=1709,
        cracked=19,
        left=252,
        P_peak=1146.3599661217443,
        w_peak=5.475100174821859e-05,
        W_f=0.10838448216330838,
        stop="separated",
    ),
    "three_point_bending": dict(
        generated=1478,
        kept=1477,
        interfaces=3516,
        cut_by_notch=5,
        events=109,
        cracked=109,
        left=0,
        P_peak=230.024292032954,
        w_peak=8.140357312361957e-05,
        W_f=0.007084511738059071,
        stop="w_max",
    ),
    # on fuller_large's small specimen (SMALL_100K below): the whole one is 10^5 discs
    "fuller_100k": dict(
        generated=989,
        kept=988,
        interfaces=2360,
        cut_by_notch=14,
        events=100,
        cracked=100,
        left=0,
        P_peak=1079.1723954830595,
        w_peak=2.777684894987906e-05,
        W_f=0.004027849956338569,
        stop="max_events",
    ),
}
#: fuller_100k is pinned over 100 events of a 12 x 12 in specimen of its gradation
SMALL_100K = {
    "run.max_events": 100,
    "specimen.width": 12.0,
    "specimen.height": 12.0,
    "notch.depth": 3.0,
    "particles.aggregate_fraction": 0.76,
}
#: fuller_large to its own stop (w_max_over_peak = 4): about 2 minutes here
FULLER_LARGE_TO_STOP = dict(events=2284, P_peak=3385.3069, w_peak=8.483964e-05)


def _measure(name: str, overrides: dict | None = None) -> dict:
    sim = rigidint.Simulation(rigidint.load_scene(name, overrides))
    sim.run()
    s = sim.summary()
    c = s["counts"]
    return dict(
        generated=c["generated"],
        kept=c["kept"],
        interfaces=c["interfaces"],
        cut_by_notch=c["cut_by_notch"],
        events=c["events"],
        cracked=c["cracked"],
        left=c["left"],
        P_peak=s["peak"]["P"],
        w_peak=s["peak"]["w"],
        W_f=s["final"]["W_f"],
        stop=s["stop_reason"],
    )


def test_every_gallery_scene_is_pinned():
    from test_3d_gallery import PINS as PINS3D  # (the 3D scenes, pinned on small variants there)

    assert set(PINS) | {Path(k).stem for k in PINS3D} == set(rigidint.scenes())
    assert not set(PINS) & {Path(k).stem for k in PINS3D}


@pytest.mark.parametrize("name", sorted(PINS))
def test_gallery_scene_at_seed_0_matches_its_pinned_values(name):
    overrides = {"run.max_events": 100} if name == "fuller_large" else None
    overrides = SMALL_100K if name == "fuller_100k" else overrides
    got, want = _measure(name, overrides), PINS[name]
    for key, value in want.items():
        if isinstance(value, float):
            rel = LOOSE.get((name, key), REL)
            assert math.isclose(got[key], value, rel_tol=rel), (key, got[key], value)
        else:
            assert got[key] == value, (key, got[key], value)


@pytest.mark.slow
def test_fuller_large_to_its_stop():
    got = _measure("fuller_large")
    assert got["events"] == FULLER_LARGE_TO_STOP["events"]
    assert math.isclose(got["P_peak"], FULLER_LARGE_TO_STOP["P_peak"], rel_tol=1e-6)
    assert math.isclose(got["w_peak"], FULLER_LARGE_TO_STOP["w_peak"], rel_tol=1e-6)
