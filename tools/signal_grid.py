"""A signal at many moments of `rigidint run`, `report` and `sweep`: the exit status, tracebacks,
and whether what was written agrees with itself.

    python tools/signal_grid.py [--points 20] [--until 40] [--commands run,report,sweep]

For each command and each of ``--points`` moments from 0 to ``--until`` seconds after the start
(the signals SIGTERM, SIGINT, SIGHUP in turn), one process is started, signalled once, and
checked: status 128 + the signal (or 0 where it finished first), no traceback, and
- run, report: summary.json (where written) counts the events and cracked interfaces that
  events.csv holds;
- sweep: where its folder was made, results.csv is there and reads back with one well-formed
  row per line.

A signal can come before rigidint's first line has run: while the interpreter itself starts
(tens of milliseconds on an idle machine, a second or more under load), nothing of rigidint can
handle it, and it takes the default action (SIGTERM, SIGHUP: the process is killed by the
signal, status -N here, 128 + N in a shell; SIGINT: Python's KeyboardInterrupt, in the site
import a "Fatal Python error" and status 1). The child runs with ``-X importtime``, so its
stderr tells whether rigidint's signal notes were in place (the import of
``rigidint.cli.signals`` done): a case signalled before is counted apart ("before rigidint
started"), not as a pass and not as a failure of rigidint, if it shows that default action and
wrote nothing; any other case must meet the contract. The moments are fixed, so only the count
of cases before start depends on the machine's load (printed with the counts).

One line per case on stdout, then the counts; exit 1 if any case failed.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LONG = [
    "tension_unnotched",
    "--set", 'particles.gradation="fuller"',
    "--set", "specimen.width=20",
    "--set", "specimen.height=20",
    "--set", "particles.d_max=0.8",
    "--set", "particles.d_min=0.3",
    "--set", "run.w_max_over_peak=0",
]  # fmt: skip
COMMANDS = {
    "run": ["run", *LONG, "--quiet"],
    "report": ["report", "paper1987", "--seeds", "0:60"],
    "sweep": ["sweep", "paper1987", "--seeds", "0:400", "--workers", "1", "--quiet"],
}
SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


def consistent(out: Path) -> str:
    """'' if out's summary.json and events.csv agree (or are not there), else why not."""
    summary, events = out / "summary.json", out / "events.csv"
    if not summary.exists():
        return "" if not events.exists() else "events.csv without summary.json"
    s = json.loads(summary.read_text())
    rows = list(csv.DictReader(open(events)))
    cracked = sum(len(r["cracked"].split()) for r in rows)
    if s["counts"]["events"] != len(rows):
        return f"summary counts {s['counts']['events']} events, events.csv {len(rows)}"
    if s["counts"]["cracked"] != cracked:
        return f"summary counts {s['counts']['cracked']} cracked, events.csv {cracked}"
    return ""


def table_ok(out: Path) -> str:
    table = out / "results.csv"
    if not table.exists():
        return "no results.csv"
    lines = [x for x in table.read_text().splitlines()[1:] if x.strip()]
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from rigidint.studies.sweep import read_results

    rows = read_results(table)
    return "" if len(rows) == len(lines) else f"{len(lines) - len(rows)} malformed rows"


#: the module whose import ends with rigidint's signal notes in place (rigidint/__init__.py)
NOTED = "rigidint.cli.signals"


def started(err: str) -> bool:
    """Whether ``-X importtime``'s lines in ``err`` show rigidint's signal notes in place."""
    return any(
        line.startswith("import time:") and line.rsplit("|", 1)[-1].strip() == NOTED
        for line in err.splitlines()
    )


def case(command: str, at: float, sig: int, work: Path) -> tuple[str, str]:
    """('ok' | 'FAIL' | 'early', what happened)."""
    out = work / "out"
    argv = ["-X", "importtime", "-m", "rigidint", *COMMANDS[command], "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, *argv],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(at)
    finished = proc.poll() is not None
    if not finished:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        proc.kill()
        return "FAIL", "no exit within 300 s of the signal"
    rc = proc.returncode
    if not finished and not started(err):
        fatal = "Fatal Python error" in err  # (SIGINT in the site import: status 1)
        default = rc == -sig or (sig == signal.SIGINT and fatal and rc == 1)
        what = f"before rigidint started: status {rc}" + (" (Fatal Python error)" if fatal else "")
        if not default or out.exists():  # (nothing of rigidint ran: nothing can be written)
            return "FAIL", what + ("" if default else ", not the default action")
        return "early", what
    want = 0 if finished else 128 + sig
    problems = []
    if rc != want and not (rc == 0 and not finished):
        problems.append(f"status {rc}, not {want}")
    err = "\n".join(x for x in err.splitlines() if not x.startswith("import time:"))
    if "Traceback" in err:
        problems.append("traceback")
    if command in ("run", "report"):
        problems.append(consistent(out))
    elif out.exists():  # (a sweep stopped before it opened its folder wrote nothing)
        problems.append(table_ok(out))
    why = "; ".join(p for p in problems if p)
    what = "finished first" if finished or rc == 0 else f"status {rc}"
    return ("FAIL" if why else "ok"), why or what


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=20)
    ap.add_argument("--until", type=float, default=40.0)
    ap.add_argument("--commands", default="run,report,sweep")
    a = ap.parse_args()
    moments = [a.until * k / (a.points - 1) for k in range(a.points)] if a.points > 1 else [0.0]
    load = os.getloadavg()[0]
    counts = {"ok": 0, "FAIL": 0, "early": 0}
    for command in a.commands.split(","):
        for k, at in enumerate(moments):
            sig = SIGNALS[k % len(SIGNALS)]
            with tempfile.TemporaryDirectory() as d:
                verdict, what = case(command, at, sig, Path(d))
            counts[verdict] += 1
            name = signal.Signals(sig).name
            print(f"{command:6} {at:5.1f} s {name:7} {verdict:5} {what}", flush=True)
    total = sum(counts.values())
    print(
        f"{counts['FAIL']} of {total} cases failed; {counts['ok']} met the contract, "
        f"{counts['early']} were signalled before rigidint started (the default action); load "
        f"{load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end"
    )
    return 1 if counts["FAIL"] else 0


if __name__ == "__main__":
    sys.exit(main())
