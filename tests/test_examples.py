"""Every script in examples/ runs, as a user runs it (another folder, a real interpreter), and
prints or writes what it says it does."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("[0-9][0-9]_*.py"))


def test_there_are_four_to_six_numbered_examples():
    assert 4 <= len(EXAMPLES) <= 6


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs(script, tmp_path):
    out = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "out")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # no warnings, no library chatter
    text = out.stdout
    if script.stem.startswith("01"):
        assert "events (w_max)" in text
        png = tmp_path / "out" / "p_w.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    elif script.stem.startswith("02"):
        assert "cracked interface(s)" in text and "rotation" in text
    elif script.stem.startswith("03"):
        assert "discs from" in text and (tmp_path / "out" / "my_discs.csv").exists()
    elif script.stem.startswith("04"):
        assert text.count("beta = ") == 3
    elif script.stem.startswith("05"):
        assert "three-point bending" in text and "peak" in text
