"""No library prints to the terminal: C-level output and Python warnings of solver calls are
captured and counted (the engine reports the count in its numerics).

CHOLMOD (inside cholespy and scikit-sparse) prints "CHOLMOD warning: ..." with C stdio, straight
to file descriptors 1 and 2; ``quiet()`` points both at a temporary file around a call (flushing
the C buffers before it restores them) and counts the lines it caught.
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: lines of solver messages caught so far in this process (read differences, not the value)
CAUGHT = {"messages": 0}

_fflush: Any
try:
    _libc = ctypes.CDLL(None)
    _fflush = _libc.fflush
except (OSError, AttributeError):  # pragma: no cover - no C library to flush
    _fflush = None


def _flush_c() -> None:
    if _fflush is not None:
        _fflush(None)


_lock = threading.Lock()
#: the capture in force: threads' windows overlap (the explorer's sessions build engines at once),
#: so the first to enter points 1 and 2 at the file and the last to leave points them back; a
#: thread restoring what another had saved left descriptor 1 pointing at a deleted file for the
#: rest of the process (seen: every later print lost)
_active: dict[str, Any] = {"depth": 0}


def _flush_all() -> None:
    """Python's streams and C's stdio buffers out to descriptors 1 and 2."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):  # pragma: no cover - a closed or odd stream
            pass
    _flush_c()


def _enter() -> None:
    with _lock:
        if _active["depth"] == 0:
            _flush_all()
            saved = [os.dup(1), os.dup(2)]
            tmp = tempfile.TemporaryFile()
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            recorder = warnings.catch_warnings(record=True)
            caught = recorder.__enter__()
            warnings.simplefilter("always")
            _active.update(saved=saved, tmp=tmp, recorder=recorder, caught=caught)
        _active["depth"] += 1


def _leave() -> None:
    with _lock:
        _active["depth"] -= 1
        if _active["depth"] > 0:
            return
        saved, tmp, recorder, caught = (
            _active.pop(k) for k in ("saved", "tmp", "recorder", "caught")
        )
        try:
            _flush_all()
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            recorder.__exit__(None, None, None)
        with tmp:
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
        CAUGHT["messages"] += sum(1 for line in text.splitlines() if line.strip())
        CAUGHT["messages"] += len(caught)


@contextmanager
def quiet() -> Iterator[None]:
    """Run the body with descriptors 1 and 2 and Python warnings captured and counted. Safe in
    threads: overlapping bodies share one capture (what other threads print meanwhile is caught
    with it)."""
    _enter()
    try:
        yield
    finally:
        _leave()
