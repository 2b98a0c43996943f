"""The staged pipeline: every scene key feeds exactly one stage, and changing it changes that
stage's parameters (so its cache key) and no earlier stage's; the cache re-runs what changed."""

from __future__ import annotations

import pytest

from rigidint.pipeline import STAGES, Pipeline, stage_of, stage_params
from rigidint.scene import SCHEMA, default_scene

ORDER = ("packing", "network", "specimen", "run", "output")
#: a valid other value for keys whose change is not a plain numeric nudge
OTHER = {
    "specimen.width": 20.0,
    "specimen.boundary": "interfaces",
    "notch.y": 5.0,
    "notch.x": 5.0,
    "notch.edge": "bottom",
    "notch.depth": 2.0,
    "particles.gradation": "fuller",
    "particles.aggregate_fraction": 0.5,
    "particles.gap": [0.03, 0.1],
    "particles.file": "/nonexistent/discs.csv",  # not read: only the parameters are compared
    "run.engine": "reference",
    "run.stop_load_ratio": 0.5,
    "run.batch_tol": 0.01,
    "interfaces.softening": "linear",
    "interfaces.shear": "mohr_coulomb",
    "interfaces.cracked_shear": "drop",
    "interfaces.closure_cycles": "open",
    "interfaces.geometry": "power",
    "interfaces.stiffness": "length",
    "output.states": [0, 5],
}
KEYS = [f"{t}.{k}" for t, keys in SCHEMA.items() for k in keys]
#: the 3D keys change a scene that has a depth (the default scene is 2D)
PRISM = {"specimen.width": 8.0, "specimen.depth": 4.0}
BASE = {"specimen.dimension": PRISM, "specimen.depth": {**PRISM, "specimen.dimension": 3}}


def _other(key: str, value):
    if key in OTHER:
        return OTHER[key]
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    return value * 1.05 + 0.01


@pytest.mark.parametrize("key", KEYS)
def test_each_scene_key_changes_its_own_stage_and_no_earlier_one(key):
    stage = stage_of(key)
    assert stage in ORDER, f"{key} feeds no stage: add it to pipeline.STAGE_OF"
    base = default_scene().with_values(**BASE.get(key, {}))
    changed = base.with_values(**{key: _other(key, base.get(key))})
    a, b = stage_params(base), stage_params(changed)
    assert a[stage] != b[stage], f"{key} is not part of the {stage} stage's parameters"
    for earlier in ORDER[: ORDER.index(stage)]:
        if earlier in ("run", "output") or stage in ("run", "output"):
            continue
        assert a[earlier] == b[earlier], f"{key} changes the {earlier} stage too"


def test_supports_feed_the_specimen_stage(tmp_path):
    from rigidint.scene import load_scene

    f = tmp_path / "s.toml"
    f.write_text(
        '[[supports]]\nregion = "bottom"\nuy = "fixed"\nanchor = true\n'
        '[[supports]]\nregion = "top"\nuy = "load"\nux = "fixed"\n'
    )
    a, b = stage_params(default_scene()), stage_params(load_scene(f))
    assert a["specimen"] != b["specimen"]
    assert a["packing"] == b["packing"] and a["network"] == b["network"]


def test_cache_reruns_only_the_stages_a_change_touches():
    pipe = Pipeline()
    scene = default_scene().with_values(**{"notch.depth": 4.0})
    pipe.specimen(scene)
    assert pipe.runs == dict.fromkeys(STAGES, 1)
    pipe.specimen(scene.with_values(**{"notch.depth": 3.0}))
    assert pipe.runs == {"packing": 1, "network": 1, "specimen": 2}
    beta = scene.with_values(**{"notch.depth": 3.0, "interfaces.beta": 1.3})
    pipe.specimen(beta)
    assert pipe.runs == {"packing": 1, "network": 2, "specimen": 3}
    pipe.specimen(beta.with_values(**{"run.max_events": 5, "output.events": False}))
    assert pipe.runs == {"packing": 1, "network": 2, "specimen": 3}  # no stage reads these
    pipe.specimen(beta.with_values(**{"particles.seed": 1}))
    assert pipe.runs == {"packing": 2, "network": 3, "specimen": 4}
    assert set(pipe.timings) == {"packing_s", "network_s", "specimen_s"}


# -- threads -----------------------------------------------------------------------------------

PAPER = "paper1987"


def _events(scene, pipeline=None):
    from rigidint import Simulation

    sim = Simulation(scene, pipeline=pipeline)
    sim.run()
    return sim.events


def _in_threads(fn, args):
    """``fn(a)`` for each of ``args``, each in its own thread, started together."""
    import threading

    results: dict[int, object] = {}
    gate = threading.Barrier(len(args))

    def work(k, a):
        gate.wait()
        try:
            results[k] = fn(a)
        except BaseException as e:  # noqa: BLE001 (compared below: an error is a failure)
            results[k] = e

    threads = [threading.Thread(target=work, args=(k, a)) for k, a in enumerate(args)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return [results[k] for k in range(len(args))]


def test_eight_seeds_in_eight_threads_on_one_pipeline_are_the_solo_runs():
    """One Pipeline shared by 8 threads, each running its own seed: each thread's events are
    those of the seed run alone (the stages are built under the pipeline's lock, each call
    gets the stages of its own scene)."""
    from rigidint import load_scene

    scenes = [load_scene(PAPER, {"particles.seed": s}) for s in range(8)]
    solo = [_events(sc) for sc in scenes]
    shared = Pipeline()

    def rounds(sc):  # three times each, so that the threads' builds overlap
        runs = [_events(sc, shared) for _ in range(3)]
        return runs[0] if runs[1:] == runs[:-1] else runs

    got = _in_threads(rounds, scenes)
    for s, (g, want) in enumerate(zip(got, solo, strict=True)):
        assert g == want, f"seed {s}: {g if isinstance(g, BaseException) else len(g)}"
    assert all(ev.P_after <= ev.P_peak for events in got for ev in events)  # type: ignore[union-attr]


def test_explorer_sessions_that_start_from_one_pipeline_are_independent():
    """The explorer builds its scene's stages once and gives each session ``pipeline.copy()``:
    the stages are shared by reference across the sessions' threads. Each session's changes
    (beta, seed, notch, the law) give the results of that scene run alone, and the explorer's
    stages are unchanged after all of them: they are read-only, so no session can write them."""
    from rigidint import load_scene

    base_scene = load_scene(PAPER)
    base = Pipeline()
    spec0 = base.specimen(base_scene)
    before = {f: getattr(spec0, f).copy() for f in ("kn", "kt", "strength", "kept", "cut")}
    x0 = spec0.packing.x.copy()
    changes = [
        {},
        {"interfaces.beta": 1.3},
        {"particles.seed": 5},
        {"notch.depth": 1.0},
        {"interfaces.beta": 1.25, "notch.depth": 3.0},
        {"material.ft": 300.0},
        {"particles.seed": 2, "interfaces.beta": 1.35},
        {"run.engine": "reference"},
    ]
    scenes = [base_scene.with_values(**c) for c in changes]
    solo = [_events(sc) for sc in scenes]

    def session(sc):
        pipe = base.copy()
        _events(base_scene, pipe)  # the session's first picture: the explorer's scene
        return _events(sc, pipe)

    got = _in_threads(session, scenes)
    for c, g, want in zip(changes, got, solo, strict=True):
        assert g == want, f"{c}: {g if isinstance(g, BaseException) else len(g)}"
    assert base.specimen(base_scene) is spec0 and base.runs == dict.fromkeys(STAGES, 1)
    for f, v in before.items():
        assert (getattr(spec0, f) == v).all(), f
    assert (spec0.packing.x == x0).all()


def test_a_pipelines_stages_are_read_only():
    import numpy as np

    pipe = Pipeline()
    spec = pipe.specimen(default_scene())
    arrays = {
        "packing.x": spec.packing.x,
        "packing.r": spec.packing.r,
        "network.n": spec.network.n,
        "network.h": spec.network.h,
        "kn": spec.kn,
        "strength": spec.strength,
        "fixed_dofs": spec.fixed_dofs,
        "i": spec.i,  # a cached property
    }
    for name, a in arrays.items():
        assert isinstance(a, np.ndarray)
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0
        assert not a.flags.writeable, name


def test_model_imports_nothing_above_it_and_api_and_summary_make_no_circle():
    """``rigidint.model`` (packing, network, specimen) imports only itself and rigidint.errors;
    the api imports the summary, which does not import the api (not even for type checking)."""
    import ast
    from pathlib import Path

    import rigidint

    root = Path(rigidint.__file__).parent

    def imports(path: Path) -> set[str]:
        pkg = ".".join(path.relative_to(root.parent).with_suffix("").parts[:-1])
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = pkg.rsplit(".", node.level - 1)[0] if node.level else ""
                mod = ".".join(p for p in (base, node.module or "") if p)
                out |= {mod} | {f"{mod}.{a.name}" for a in node.names}
        return {m for m in out if m.startswith("rigidint")}

    for f in sorted((root / "model").glob("*.py")):
        above = {
            m
            for m in imports(f)
            if not m.startswith(("rigidint.model", "rigidint.errors")) and m != "rigidint"
        }
        assert not above, f"{f.name} imports {sorted(above)}"
    assert "rigidint.summary" in imports(root / "api.py")
    assert not any(m.startswith("rigidint.api") for m in imports(root / "summary.py"))
    from rigidint.model.pipeline import Pipeline as Old  # the old path still imports

    assert Old is Pipeline
