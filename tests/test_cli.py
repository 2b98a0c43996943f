"""The command line: outputs, determinism, and one clear line for bad input."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from independent_model import run_model

from rigidint.model.gradation import Gradation
from rigidint.model.packing import pack

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "scenes" / "paper1987.toml")


def rigidint(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "rigidint", *args], capture_output=True, text=True, cwd=cwd
    )


def test_run_writes_outputs_and_is_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        res = rigidint("run", PAPER, "--out", str(out), "--set", "run.max_events=40")
        assert res.returncode == 0, res.stderr
    assert (a / "events.csv").read_bytes() == (b / "events.csv").read_bytes()
    s = json.loads((a / "summary.json").read_text())
    assert s["counts"]["generated"] == 264 and s["counts"]["events"] == 40
    assert 0.7 < s["area_fraction"]["all"] < 0.85
    rows = list(csv.DictReader(open(a / "events.csv")))
    assert [int(r["event"]) for r in rows] == list(range(1, 41))
    ints = list(csv.DictReader(open(a / "interfaces.csv")))
    assert [int(r["id"]) for r in ints] == list(range(len(ints)))
    pairs = [(int(r["i"]), int(r["j"])) for r in ints]
    assert pairs == sorted(pairs) and all(i < j for i, j in pairs)
    parts = list(csv.DictReader(open(a / "particles.csv")))
    assert list(parts[0]) == ["id", "x", "y", "r", "kept"]


def test_paper_scene_sawtooth_to_six_times_peak(tmp_path):
    res = rigidint("run", PAPER, "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader(open(tmp_path / "events.csv")))
    w = np.array([float(r["w"]) for r in rows])
    Pp = np.array([float(r["P_peak"]) for r in rows])
    Pa = np.array([float(r["P_after"]) for r in rows])
    s = json.loads((tmp_path / "summary.json").read_text())
    k = int(np.argmax(Pp))
    assert s["peak"]["P"] == pytest.approx(Pp[k])
    assert np.all(Pa < Pp)  # every event drops the load
    assert w.max() <= 6 * s["peak"]["w"] * (1 + 1e-12)
    assert w.max() > 4 * s["peak"]["w"]  # it ran into the tail
    assert Pa[-1] < 0.6 * Pp[k]  # softened
    assert s["stop_reason"] == "w_max"


def write_csv(path, p):
    with open(path, "w") as fh:
        fh.write("x,y,r,note\n")
        for (x, y), r in zip(p.x.tolist(), p.r.tolist(), strict=True):
            fh.write(f"{x!r},{y!r},{r!r},z\n")


@pytest.mark.parametrize("seed,beta", [(11, 1.2), (12, 1.15)])
def test_equals_independent_implementation(tmp_path, seed, beta):
    p = pack(Gradation(), None, 16.0, seed)
    f = tmp_path / "p.csv"
    write_csv(f, p)
    res = rigidint(
        "run",
        PAPER,
        "--particles",
        str(f),
        "--out",
        str(tmp_path / "o"),
        "--set",
        "run.max_events=25",
        "--set",
        f"interfaces.beta={beta}",
    )
    assert res.returncode == 0, res.stderr
    ind = run_model(
        p.x[:, 0],
        p.x[:, 1],
        p.r,
        width=p.width,
        height=16.0,
        E=2.84e6,
        G=1.42e6,
        ft=355.0,
        beta=beta,
        notch_depth=4.0,
        max_events=25,
    )
    ints = list(csv.DictReader(open(tmp_path / "o" / "interfaces.csv")))
    mine = [(int(r["i"]), int(r["j"])) for r in ints]
    assert mine == [tuple(x) for x in ind["interfaces"]]
    assert np.allclose([float(r["R"]) for r in ints], ind["R"], rtol=1e-12)
    evs = list(csv.DictReader(open(tmp_path / "o" / "events.csv")))
    assert len(evs) == len(ind["events"]) == 25
    for e, ie in zip(evs, ind["events"], strict=True):
        assert sorted(mine[int(k)] for k in e["cracked"].split()) == sorted(
            tuple(x) for x in ie["cracked"]
        )
        assert float(e["P_peak"]) == pytest.approx(ie["P_peak"], rel=1e-9)
        assert float(e["P_after"]) == pytest.approx(ie["P_after"], rel=1e-9)


BAD = [
    (["--set", "interfaces.bogus=1"], "interfaces.bogus"),
    (["--set", "material.E='stiff'"], "material.E"),
    (["--set", "interfaces.beta=1.0"], "interfaces.beta"),
    (["--set", "specimen.height=-3"], "specimen.height"),
    (["--set", "particles.d_min=-0.1"], "particles.d_min"),
    (["--set", "notch.depth=100"], "notch.depth"),
    (["--set", "material.ft=nan"], "material.ft"),
    (["--particles", "/nonexistent/p.csv"], "particles.file"),
    (["--set", "run.engine='warp'"], "run.engine"),
    (["--set", "nonsense"], "--set"),
]


@pytest.mark.parametrize("extra,name", BAD)
def test_bad_input_one_clear_line(tmp_path, extra, name):
    out = tmp_path / "out"
    res = rigidint("run", PAPER, "--out", str(out), *extra)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_bad_particle_files(tmp_path):
    cases = {
        "nan.csv": "x,y,r\n1,1,0.4\nnan,2,0.4\n",
        "header.csv": "a,b,c\n1,1,0.4\n",
        "overlap.csv": "x,y,r\n1,1,0.5\n1.5,1,0.5\n3,3,0.5\n",
        "text.csv": "x,y,r\n1,1,big\n",
        "binary.csv": "\x00\x01\x02",
    }
    for name, text in cases.items():
        f = tmp_path / name
        f.write_text(text)
        res = rigidint("run", PAPER, "--particles", str(f), "--out", str(tmp_path / "o"))
        assert res.returncode == 2, (name, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1 and "particles" in res.stderr, name
        assert not (tmp_path / "o").exists()


def test_bad_scene_files(tmp_path):
    f = tmp_path / "s.toml"
    for text, name in [
        ("[specimen\n", "TOML"),
        ("[foo]\nx=1\n", "[foo]"),
        ("[interfaces]\nbeta = 'x'\n", "interfaces.beta"),
    ]:
        f.write_text(text)
        res = rigidint("run", str(f), "--out", str(tmp_path / "o"))
        assert res.returncode == 2 and name in res.stderr and "Traceback" not in res.stderr
