"""Bažant's size-effect law (studies/size_effect.py): the fit recovers a law exactly, reads a
sweep's table, and refuses what it cannot fit."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from rigidint.errors import RigidintError
from rigidint.studies import size_effect


def test_fit_recovers_the_law_exactly():
    D = np.repeat([8.0, 16.0, 32.0, 64.0], 3)
    sigma = 0.3 * 355.0 / np.sqrt(1 + D / 12.0)
    f = size_effect.fit(D, sigma, 355.0)
    assert f.B == pytest.approx(0.3, rel=1e-12) and f.D0 == pytest.approx(12.0, rel=1e-12)
    assert f.R2 == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(f.law(f.D), f.sigma, rtol=1e-12) and list(f.n) == [3] * 4


def test_fit_is_least_squares_on_sigma_and_refuses_no_size_effect():
    D = np.array([8.0, 16.0, 32.0, 64.0])
    sigma = 100.0 / np.sqrt(1 + D / 20.0) * np.array([1.02, 0.97, 1.01, 1.0])
    f = size_effect.fit(D, sigma, 355.0)
    sse = float(np.sum((f.law(D) - sigma) ** 2))
    for dB, dD0 in [(1e-4, 0), (-1e-4, 0), (0, 1e-3), (0, -1e-3)]:  # a minimum in (B, D0)
        other = size_effect._law(D, 355.0, f.B * (1 + dB), f.D0 * (1 + dD0))
        assert np.sum((other - sigma) ** 2) > sse
    assert 0.9 < f.R2 < 1.0
    with pytest.raises(RigidintError, match="does not fall"):
        size_effect.fit(D, 100.0 + D / 64, 355.0)


def test_reads_a_sweep_table_and_refuses_too_few_sizes(tmp_path):
    rows = [
        {
            "status": "ok",
            "height": h,
            "width": h,
            "thickness": 1.0,
            "P_peak": p,
            "fpz_width_dmax": b,
        }
        for h, p, b in [(8, 800.0, ""), (16, 1300.0, 0.5), (32, 2000.0, 0.7), (32, 0.0, "")]
    ]
    rows[-1]["status"] = "error"
    with (tmp_path / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    D, s = size_effect.sweep_rows(tmp_path)
    assert list(D) == [8, 16, 32] and list(s) == [100.0, 1300.0 / 16, 2000.0 / 32]
    assert size_effect.main([str(tmp_path)]) == 0
    assert size_effect.bands(tmp_path).endswith(
        "D = 8: - (0 of 1), D = 16: 0.50 (1 of 1), D = 32: 0.70 (1 of 1)"
    )
    with pytest.raises(RigidintError, match="at least 3 sizes"):
        size_effect.fit(D[:2], s[:2], 355.0)
    assert size_effect.main([str(tmp_path / "nothing")]) == 2
