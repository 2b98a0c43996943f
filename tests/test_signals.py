"""SIGINT, SIGTERM and SIGHUP on a real `rigidint run`: the events so far are written, the stop
reason is "interrupted", the exit status is 128 + the signal, and no staging folder is left."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

#: about 1,800 Fuller discs run to separation (some 3,000 events): long enough to interrupt
LONG = [
    "tension_unnotched",
    "--set", 'particles.gradation="fuller"',
    "--set", "specimen.width=20",
    "--set", "specimen.height=20",
    "--set", "particles.d_max=0.8",
    "--set", "particles.d_min=0.3",
    "--set", "run.w_max_over_peak=0",
]  # fmt: skip


#: `rigidint run` as a real process, with one line on stdout per event (so that the test knows
#: the run loop is going) through the event bar's update, which the run calls after each event
DRIVER = """
import sys
from rigidint.cli import progress
from rigidint.cli.main import main

def update(self, ev=None):
    print("event", flush=True)

progress.EventBar.update = update
sys.exit(main(sys.argv[1:]))
"""


def run_until_events(out, sig: int, at_least: int = 5) -> tuple[int, str]:
    """Start `rigidint run`, send ``sig`` once ``at_least`` events are done; (status, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", DRIVER, "run", *LONG, "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seen = 0
        for line in proc.stdout:
            seen += line == "event\n"
            if seen == at_least:
                proc.send_signal(sig)
                break
        _, err = proc.communicate(timeout=60)  # reads the rest, so no pipe fills up
        assert seen == at_least, err
        return proc.returncode, err
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize(
    "sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]
)
def test_a_signal_writes_the_events_so_far(tmp_path, sig, status):
    out = tmp_path / "o"
    rc, err = run_until_events(out, sig)
    assert rc == status, err
    s = json.loads((out / "summary.json").read_text())
    assert s["stop_reason"] == "interrupted"
    rows = list(csv.DictReader(open(out / "events.csv")))
    assert len(rows) == s["counts"]["events"] >= 5
    assert [int(r["event"]) for r in rows] == list(range(1, len(rows) + 1))
    assert s["counts"]["events"] < 3000  # it did stop early
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no staging folder left
    assert "Traceback" not in err


def test_a_signal_before_the_first_event_writes_nothing(tmp_path, monkeypatch, capsys):
    """SIGTERM while the specimen is built (in this process): nothing to write, no folder."""
    from rigidint.cli import run as cli_run
    from rigidint.cli.main import main

    def building(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler interrupts this
        raise AssertionError("not interrupted")

    monkeypatch.setattr(cli_run, "Simulation", building)
    out = tmp_path / "o"
    assert main(["run", "lattice", "--out", str(out), "--quiet"]) == 143
    assert capsys.readouterr().err == "rigidint: interrupted\n"
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # handlers restored


def test_sigterm_stops_a_sweep_and_keeps_what_finished(tmp_path):
    """A real `rigidint sweep` on a local cluster: SIGTERM after two finished tasks keeps their
    rows, closes the cluster and exits 143; the same command resumes."""
    out = tmp_path / "sw"
    argv = ["sweep", "paper1987", "--seeds", "0:40", "--set", "run.max_events=30"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rigidint", *argv, "--workers", "1", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        done = 0
        for line in proc.stderr:  # one line per finished task: "[ 1/40] seed=0: peak ..."
            done += line.startswith("[")
            if done == 2:
                proc.send_signal(signal.SIGTERM)
                break
        stdout, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "interrupted: run the same command to resume" in stdout
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert 2 <= len(rows) < 40 and {r["status"] for r in rows} == {"ok"}
    assert "Traceback" not in err


def test_a_signal_inside_compiled_code_is_an_interruption_too():
    """A signal that arrives inside a numba function surfaces as a SystemError whose cause is
    the handler's Interrupted: it stops the run like any signal; other errors still raise."""
    import signal as _signal

    from rigidint.cli import signals
    from rigidint.cli.run import run_to_end

    def interrupted_in_compiled_code(*a, **k):
        try:
            raise signals.Interrupted(_signal.SIGINT)
        except KeyboardInterrupt as e:
            raise SystemError("CPUDispatcher returned a result with an exception set") from e

    def broken(*a, **k):
        raise SystemError("a real error")

    class Sim:
        run = staticmethod(interrupted_in_compiled_code)

    assert signals.is_interruption(SystemError("x")) is False
    assert run_to_end(Sim()) is True  # type: ignore[arg-type]
    Sim.run = staticmethod(broken)
    with pytest.raises(SystemError, match="a real error"):
        run_to_end(Sim())  # type: ignore[arg-type]


#: `rigidint run` whose packing announces itself (the compiled placement of a huge specimen runs
#: for minutes)
PACK_DRIVER = """
import sys
from rigidint.cli.main import main
from rigidint.model import packing

inner = packing.interruptible

def announced(fn, *args):
    print("packing", flush=True)
    return inner(fn, *args)

packing.interruptible = announced
sys.exit(main(sys.argv[1:]))
"""


def test_a_signal_stops_a_long_compiled_packing_at_once(tmp_path):
    """SIGTERM in the middle of a packing of about 1.2 million discs (minutes of compiled code):
    the run stops within seconds with 143 and leaves nothing behind (it used to go on until the
    packing was done)."""
    huge = ["--set", "specimen.width=400", "--set", "specimen.height=400", "--force"]
    proc = subprocess.Popen(
        [sys.executable, "-c", PACK_DRIVER, "run", "fuller_large", *huge, "--out", "o", "--quiet"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "packing\n"
        time.sleep(1.0)  # inside the compiled placement
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert took < 10, f"{took:.1f} s after the signal"
    assert list(tmp_path.iterdir()) == []  # no output, no staging folder


# -- the Python API: a step is all or nothing ----------------------------------------------------

#: a long enough run to interrupt: the paper's specimen to separation (some 100 events)
API_SCENE = "paper1987"


def _solo(scene=API_SCENE):
    import rigidint

    sim = rigidint.Simulation(scene)
    sim.run()
    return sim.events


def _consistent(sim) -> None:
    """The engine holds exactly the events: its cracked count is theirs (the paper's law: an
    event cracks its interfaces for good), and the summary counts the same."""
    cracked = sum(len(ev.cracked) for ev in sim.events)
    s = sim.summary()
    assert s["counts"]["events"] == len(sim.events)
    assert s["counts"]["cracked"] == cracked
    assert int(sim.engine.cracked.sum()) == cracked


@pytest.mark.parametrize("after", [1, 7, 20, 40, 60])
def test_sigint_inside_run_stops_at_a_complete_event_and_going_on_gives_the_same_run(after):
    """SIGINT (KeyboardInterrupt) in the middle of ``Simulation.run``: held while the event is
    computed, raised after it; the simulation is at its last complete event, and going on gives
    the events of a run that was never interrupted. (A timer's SIGALRM, a fraction of a step
    after event ``after``, sends the SIGINT, so that it comes in the middle of a step.)"""
    import rigidint

    solo = _solo()
    sim = rigidint.Simulation(API_SCENE)
    seen = []

    def on_event(ev):
        seen.append(ev)
        if len(seen) == after:
            signal.setitimer(signal.ITIMER_REAL, 0.0003)

    old = signal.signal(signal.SIGALRM, lambda *a: os.kill(os.getpid(), signal.SIGINT))
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(on_event)
            time.sleep(5)  # not reached: the interrupt comes first
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert after <= len(sim.events) < len(solo)
    _consistent(sim)
    sim.run()
    assert sim.events == solo


def test_an_exception_raised_into_a_step_by_other_means_leaves_no_half_event():
    """A KeyboardInterrupt raised in the stepping thread at an arbitrary moment (here injected
    with PyThreadState_SetAsyncExc, as a debugger or a framework may do): the simulation rolls
    back to its last complete event and going on gives the uninterrupted run."""
    import ctypes

    import rigidint

    solo = _solo()
    for delay in (0.0, 0.003, 0.01, 0.03, 0.06):
        sim = rigidint.Simulation(API_SCENE)
        sim.step()  # compiled and warm
        caught: list[BaseException] = []
        started = threading.Event()

        def work(sim=sim, caught=caught, started=started):
            started.set()
            try:
                while sim.step() is not None:
                    pass
            except KeyboardInterrupt as e:
                caught.append(e)

        t = threading.Thread(target=work)
        t.start()
        started.wait()
        time.sleep(delay)
        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(t.ident), ctypes.py_object(KeyboardInterrupt)
        )
        t.join()
        if caught:  # (a run that ended first has nothing to check)
            _consistent(sim)
        sim.run()
        assert sim.events == solo, delay


def test_two_threads_stepping_one_simulation_give_one_run():
    """Two threads step one Simulation: the steps take turns, and the events are those of one
    run (no error, no other event)."""
    import rigidint

    solo = _solo()
    sim = rigidint.Simulation(API_SCENE)
    got: list[list] = [[], []]
    errors: list[BaseException] = []

    def work(k):
        try:
            while (ev := sim.step()) is not None:
                got[k].append(ev.index)
        except BaseException as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert sim.events == solo
    assert sorted(got[0] + got[1]) == list(range(1, len(solo) + 1))


# -- a signal at any moment of a real command ---------------------------------------------------


def _agree(out) -> None:
    """summary.json (where written) counts the events and cracked interfaces of events.csv."""
    if not (out / "summary.json").exists():
        assert not (out / "events.csv").exists()
        return
    s = json.loads((out / "summary.json").read_text())
    rows = list(csv.DictReader(open(out / "events.csv")))
    assert s["counts"]["events"] == len(rows)
    assert s["counts"]["cracked"] == sum(len(r["cracked"].split()) for r in rows)


@pytest.mark.parametrize(
    "command,when,sig",
    [
        ("run", "rigidint.errors", signal.SIGTERM),  # rigidint's first lines
        ("run", "numpy", signal.SIGINT),  # importing numpy
        ("run", "scipy.sparse", signal.SIGHUP),  # importing scipy
        ("run", 3.0, signal.SIGTERM),  # building, or the first events
        ("report", "rigidint.errors", signal.SIGHUP),
        ("report", "matplotlib", signal.SIGINT),
    ],
)
def test_a_signal_at_any_moment_exits_128_plus_it_and_leaves_agreeing_files(
    tmp_path, command, when, sig
):
    """A signal from rigidint's first line on: 128 + the signal, no traceback, and what is
    written agrees with itself. ``when``: seconds after the start, or the module whose import
    (``-X importtime``) it follows. (Before rigidint's first line the interpreter itself is
    starting: nothing in rigidint can run then. ``python tools/signal_grid.py`` sends 20
    moments from 0 to 40 s to run, report and sweep.)"""
    out = tmp_path / "o"
    argv = {"run": ["run", *LONG, "--quiet"], "report": ["report", "paper1987", "--seeds", "0:20"]}
    proc = subprocess.Popen(
        [sys.executable, "-X", "importtime", "-m", "rigidint", *argv[command], "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        done = False
        if isinstance(when, float):
            time.sleep(when)
            done = proc.poll() is not None
        else:
            seen = False
            assert proc.stderr is not None
            for line in proc.stderr:
                module = line.rsplit("|", 1)[-1].strip()
                seen = seen or module == "rigidint.errors"
                if seen and module.startswith(when):
                    break
            else:
                raise AssertionError(f"{when} was never imported")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in ((0,) if done else (128 + sig, 0)), err[-2000:]
    assert "Traceback" not in err
    _agree(out)


def _grid():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "signal_grid.py"
    spec = importlib.util.spec_from_file_location("signal_grid", path)
    assert spec is not None and spec.loader is not None
    grid = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(grid)
    return grid


def test_the_grid_tells_a_signal_before_rigidint_started_from_one_after(tmp_path):
    """tools/signal_grid.py counts a case apart only when ``-X importtime`` shows that rigidint's
    signal notes were not in place: a command that ran has the line, an interpreter that never
    imported rigidint has not; and a SIGTERM before the interpreter runs anything is the
    default action (killed: -15), while one after the notes is rigidint's (143)."""
    grid = _grid()
    ran = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "rigidint", "--version"],
        capture_output=True,
        text=True,
    )
    bare = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import signal"], capture_output=True, text=True
    )
    assert grid.started(ran.stderr) and not grid.started(bare.stderr)
    proc = subprocess.Popen(
        [sys.executable, "-X", "importtime", "-m", "rigidint", "run", "paper1987", "--out", "x"],
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    proc.send_signal(signal.SIGTERM)  # (at once: long before the interpreter has started)
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, grid.started(err)) in ((-signal.SIGTERM, False), (143, True))
    assert list(tmp_path.iterdir()) == []
