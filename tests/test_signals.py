"""SIGINT, SIGTERM and SIGHUP on a real `rigidint run`: the events so far are written, the stop
reason is "interrupted", the exit status is 128 + the signal, and no staging folder is left."""

from __future__ import annotations

import csv
import json
import os
import pty
import re
import select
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


def run_until_events(out, sig: int, at_least: int = 5) -> tuple[int, str]:
    """Start `rigidint run` with stderr on a terminal (so that it shows its progress), send
    ``sig`` once the progress line shows ``at_least`` events; (exit status, stderr)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "rigidint", "run", *LONG, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
    )
    os.close(slave)
    seen, sent, deadline = b"", False, time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # the process closed the terminal: it has ended
                    break
                if not chunk:
                    break
                seen += chunk
            counts = [int(n) for n in re.findall(rb"(\d+) events", seen)]
            if not sent and counts and max(counts) >= at_least:
                proc.send_signal(sig)
                sent = True
            if proc.poll() is not None and not ready:
                break
        assert sent, seen.decode(errors="replace")
        rc = proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return rc, seen.decode(errors="replace")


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
