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


@contextmanager
def quiet() -> Iterator[None]:
    """Run the body with descriptors 1 and 2 and Python warnings captured and counted."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):  # pragma: no cover - a closed or odd stream
            pass
    _flush_c()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                yield
        finally:
            _flush_c()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            CAUGHT["messages"] += sum(1 for line in text.splitlines() if line.strip())
            CAUGHT["messages"] += len(caught)
