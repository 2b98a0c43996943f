"""SIGINT, SIGTERM and SIGHUP on a real `rigidint run`: the events so far are written, the stop
reason is "interrupted", the exit status is 128 + the signal, and no staging folder is left."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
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
