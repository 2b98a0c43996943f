"""Every scene in scenes/ runs, small, with checks that hold for any packing (no pinned numbers).

- the elastic stiffness P/w before the first crack is positive and at most that of an admissible
  displacement field (minimum potential energy), and not absurdly below it;
- cracking only softens: P_after <= P_peak at every event, and each event releases at least the
  fracture energy W_f of its cracks (minimum potential energy); energies positive;
- the lattice scene: its CSV is the lattice it claims, and its elastic slope matches the analytic
  E_2D of docs/model.md up to the free lateral edges, an effect that scales as 1 / width;
- the claims of the scenes' descriptions that compare scenes (peak and tail orderings).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rigidint.model.network import build_network
from rigidint.model.packing import Packing
from rigidint.model.pipeline import build, make_engine, make_packing
from rigidint.model.specimen import TENSION, Material, Notch, build_specimen
from rigidint.scene import load_scene
from rigidint.solve.assembly import kinematic_matrix, row_stiffness
from rigidint.solve.engine import Engine

SCENES = Path(__file__).resolve().parents[1] / "scenes"
ALL = sorted(p.name for p in SCENES.glob("*.toml") if "3d" not in p.stem)  # 3D: test_3d_gallery
SMALL_EVENTS = 25
#: scenes too big for the suite run on a smaller specimen of the same material and gradation
SMALL = {
    # a smaller box packs less densely near its walls: 0.76 fills 12 x 12 in (0.78 does not fit)
    "fuller_large.toml": [
        "specimen.width=12.0",
        "specimen.height=12.0",
        "notch.depth=3.0",
        "particles.aggregate_fraction=0.76",
    ],
}
SMALL["fuller_100k.toml"] = SMALL["fuller_large.toml"]  # the same gradation, 10x the discs
#: scenes that even the slow set runs on their small specimen (tens of minutes a run)
HUGE = {"fuller_100k.toml"}


def small(name: str, events: int = SMALL_EVENTS):
    return load_scene(SCENES / name, [f"run.max_events={events}", *SMALL.get(name, [])])


def admissible_stiffness(spec) -> float:
    """2U / w^2 of a kinematically admissible field: u_y linear in y between the supports,
    u_x = omega = 0. The true elastic stiffness minimizes the energy, so it is no larger.
    Other supports ([[supports]]): the loaded discs move, all others stay (a looser bound)."""
    if spec.supports != TENSION:
        v = kinematic_matrix(spec) @ spec.unit_displacement()
        k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
        return float(np.sum(k * v * v))
    x = spec.packing.x
    yb, yt = x[spec.bottom, 1].max(), x[spec.top, 1].min()
    u = np.zeros((spec.packing.n, 3))
    u[:, 1] = np.clip((x[:, 1] - yb) / (yt - yb), 0.0, 1.0)
    u[spec.bottom, 1], u[spec.top, 1] = 0.0, 1.0
    v = kinematic_matrix(spec) @ u.ravel()
    k = row_stiffness(spec, np.zeros(spec.m, bool), np.zeros(spec.m, bool))
    return float(np.sum(k * v * v))


def test_every_scene_is_in_the_gallery():
    assert "paper1987.toml" in ALL and len(ALL) >= 5
    for name in ALL:
        sc = load_scene(SCENES / name)
        assert sc.title and sc.description, f"{name}: say what it shows (title, description)"


@pytest.mark.parametrize("name", ALL)
def test_scene_runs_small(name):
    sc = small(name)
    spec = build(sc)
    eng = make_engine(sc, spec)
    events = list(eng.run())
    assert len(events) >= 1 and sum(len(ev.cracked) for ev in events) >= len(events)
    first = events[0]
    stiff = first.P_peak / first.w
    bound = admissible_stiffness(spec)
    assert 0 < stiff <= bound * (1 + 1e-9)
    if spec.supports == TENSION:
        assert stiff > 0.2 * bound  # measured 0.35 (beta 1.05) to 0.98 (lattice)
    prev = None
    for ev in events:
        assert ev.P_after <= ev.P_peak * (1 + 1e-9) + 1e-9  # removing springs only softens
        # Fig. 3b: each drop releases at least the energy of the springs that crack (R_v^2/2k_n,
        # they are at their strength): the old field with those springs removed is admissible
        # after the event, so the new elastic energy is at most the old minus theirs
        d_rel = ev.energy_released - (prev.energy_released if prev else 0.0)
        d_Wf = ev.W_f - (prev.W_f if prev else 0.0)
        # (a contact that closes, interfaces.closure, stiffens instead: no such bound)
        assert d_rel >= d_Wf * (1 - 1e-6) or sc["interfaces"]["closure"]
        prev = ev
    assert events[-1].W_f > 0 and events[-1].energy_released > 0
    assert eng.peak[0] == max(ev.P_peak for ev in events)
    if sc["notch"]["depth"] == 0 and not sc["cracks"]:  # pre-cracks cut like the notch
        assert not spec.cut.any()
    # the packing fills the specimen (it advances from the left edge until the discs run out:
    # too low an aggregate_fraction leaves the right part empty)
    p = spec.packing
    assert (p.x[:, 0] + p.r).max() > p.width - 2 * p.r.max()
    assert (p.x[:, 1] + p.r).max() > p.height - 2 * p.r.max()


def test_fuller_large_is_about_ten_thousand_particles():
    sc = load_scene(SCENES / "fuller_large.toml")
    p = make_packing(sc)
    assert 9000 <= p.n <= 11000
    assert (p.x[:, 0] + p.r).max() > p.width - 2 * p.r.max()  # filled to the right edge
    assert p.area_fractions()["all"] == pytest.approx(
        sc["particles"]["aggregate_fraction"], abs=0.01
    )


# -- the lattice -------------------------------------------------------------------------------

SPACING, RADIUS, MARGIN = 1.1, 0.5, 0.55


def lattice(nx: int, ny: int) -> Packing:
    """Rows along x of nx and nx - 1 discs alternately (the odd ones shifted by half a spacing)."""
    pts = [
        (MARGIN + c * SPACING + (k % 2) * SPACING / 2, MARGIN + k * SPACING * np.sqrt(3) / 2)
        for k in range(ny)
        for c in range(nx - (k % 2))
    ]
    x = np.array(pts)
    return Packing(
        x=x,
        r=np.full(len(x), RADIUS),
        width=float(x[:, 0].max() + MARGIN),
        height=float(x[:, 1].max() + MARGIN),
        class_edges=np.array([2 * RADIUS, 2 * RADIUS]),
    )


def slope_ratio(spec, ny: int) -> float:
    """(P/w before the first crack) / (E_2D t W_eff / H_eff).

    W_eff = (particles per row) x spacing: the width of the lattice cells of a row; H_eff = the
    distance between the top and bottom rows' centers (the rigid particles that carry w and 0).
    """
    kn, kt = spec.kn[0], spec.kt[0]  # per the specimen's thickness
    E2 = 2 * np.sqrt(3) * kn * (kn + kt) / (3 * kn + kt)
    x = spec.packing.x
    H_eff = x[spec.top, 1].mean() - x[spec.bottom, 1].mean()
    W_eff = spec.packing.n / ny * SPACING
    ev = Engine(spec).step()
    return ev.P_peak / ev.w / (E2 * W_eff / H_eff)


def test_lattice_csv_is_the_lattice():
    sc = load_scene(SCENES / "lattice.toml")
    got = make_packing(sc)
    want = lattice(16, 19)
    assert np.allclose(got.x, want.x, atol=1e-10) and np.allclose(got.r, RADIUS)
    assert got.width == pytest.approx(want.width) and got.height == pytest.approx(want.height)
    spec = build(sc)
    net = spec.network
    assert np.allclose(net.A, net.A[0]) and np.allclose(net.h, net.h[0])  # all equal
    deg = np.bincount(np.concatenate([spec.i, spec.j]), minlength=got.n)
    assert deg.max() == 6  # nearest neighbours only


def test_lattice_scene_elastic_slope_matches_E2D():
    sc = load_scene(SCENES / "lattice.toml")
    spec = build(sc)
    deficit = 1 - slope_ratio(spec, 19)
    # the free lateral edges lack bonds, so the lattice is softer than the infinite one, by a
    # missing width of a fraction of a spacing: under one spacing out of 15.5 (measured 0.55)
    per_row = spec.packing.n / 19
    assert 0 < deficit < 1 / per_row


def test_lattice_edge_effect_scales_as_one_over_width():
    """The deficit halves when the width doubles, and extrapolates to the analytic E_2D."""
    ratios = {}
    for nx in (12, 24):
        p = lattice(nx, 11)
        spec = build_specimen(p, build_network(p, 1.2), Material(), Notch(0.0))
        ratios[nx] = slope_ratio(spec, 11)
    d12, d24 = 1 - ratios[12], 1 - ratios[24]
    assert d24 == pytest.approx(d12 / 2, rel=0.15)
    # Richardson extrapolation of ratio = 1 - c / width to an infinite width
    assert 2 * ratios[24] - ratios[12] == pytest.approx(1.0, abs=0.01)


# -- claims the descriptions make --------------------------------------------------------------


def _run(name, *over):
    sc = load_scene(SCENES / name, list(over))
    eng = make_engine(sc, build(sc))
    for _ in eng.run():
        pass
    return eng


def test_the_notch_lowers_the_peak():
    notched = _run("paper1987.toml", "run.max_events=40")
    unnotched = _run("tension_unnotched.toml", "run.max_events=40")
    assert unnotched.peak[0] > notched.peak[0]


def test_beta_orders_peak_and_tail():
    """Denser networks (larger beta) carry more at the peak and keep more of it in the tail
    (cracked interfaces keep their shear springs)."""
    engs = [_run(n) for n in ("beta_sparse.toml", "paper1987.toml", "beta_dense.toml")]
    peaks = [e.peak[0] for e in engs]
    tails = [e.history[-1].P_after / e.peak[0] for e in engs]
    assert peaks[0] < peaks[1] < peaks[2]
    # the densest network keeps the most load in the tail (sparse and paper networks are close:
    # their order varies from seed to seed)
    assert tails[2] > max(tails[0], tails[1])


# -- every scene on any seed -----------------------------------------------------------------

#: the stop rules a run may end on (an error is none of them)
STOPS = {"w_max", "stop_load_ratio", "separated", "max_events", "no_tension", "w_beyond_size"}
#: the suite's seeds; the slow set runs SEEDS_SLOW (rigidint.studies.survey surveys any range)
SEEDS_CI = range(5)
SEEDS_SLOW = range(50)


def runs_to_its_stop(name: str, seed: int, *over: str) -> None:
    """The scene on this seed runs to one of its stop rules, every event softening and none
    loading above its peak (the engine's checks raise otherwise)."""
    sc = load_scene(SCENES / name, [f"particles.seed={seed}", *over])
    eng = make_engine(sc, build(sc))
    events = list(eng.run())
    assert eng.finished and eng.stop_reason in STOPS, (name, seed, eng.stop_reason)
    assert events and all(ev.P_after <= ev.P_peak * (1 + 1e-9) + 1e-9 for ev in events)
    assert eng.peak[0] == max(ev.P_peak for ev in events) > 0


@pytest.mark.parametrize("seed", SEEDS_CI)
@pytest.mark.parametrize("name", ALL)
def test_every_scene_runs_to_its_stop_on_seeds_0_to_4(name, seed):
    # fuller_large (9,635 discs, 15-40 s a run) on its small specimen here, to its stop
    runs_to_its_stop(name, seed, *SMALL.get(name, []))


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS_SLOW)
@pytest.mark.parametrize("name", ALL)
def test_every_scene_runs_to_its_stop_on_seeds_0_to_49(name, seed):
    runs_to_its_stop(name, seed, *(SMALL[name] if name in HUGE else []))
