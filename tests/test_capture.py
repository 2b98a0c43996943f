"""The solver's output capture (rigidint.solve.capture) in threads: the explorer's sessions build
engines at once, each inside ``quiet()``."""

from __future__ import annotations

import os
import threading
import time

from rigidint.solve.capture import CAUGHT, quiet


def test_overlapping_captures_in_threads_catch_everything_and_restore_the_descriptors():
    before = [(s.st_dev, s.st_ino) for s in map(os.fstat, (1, 2))]
    n0 = CAUGHT["messages"]

    def work() -> None:
        for _ in range(100):
            with quiet():
                os.write(1, b"CHOLMOD warning: a solver says something\n")
                time.sleep(0.0005)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # every line caught and counted, and 1 and 2 point where they did (a thread that restored
    # what another had saved left them at a deleted file: every later print was lost)
    assert CAUGHT["messages"] - n0 == 300
    assert [(s.st_dev, s.st_ino) for s in map(os.fstat, (1, 2))] == before
