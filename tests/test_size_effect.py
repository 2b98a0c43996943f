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


def test_chi2_fits_tell_the_law_that_made_the_means():
    """Means on Bažant's law (errors 1 %) are fit by it exactly (chi2 = 0, p = 1) and refuse a
    flat strength; means on a straight line pick the line. Six sizes over a 16x range."""
    D = 4.0 * 2.0 ** np.arange(0.0, 4.01, 0.8)
    assert len(D) == 6 and D[-1] / D[0] == pytest.approx(16.0)
    bazant = 300.0 / np.sqrt(1 + D / 20.0)
    fits = {f.name.split(":")[0]: f for f in size_effect.chi2_fits(D, bazant, 0.01 * bazant)}
    assert fits["Bazant"].chi2 < 1e-12 and fits["Bazant"].p == pytest.approx(1.0)
    assert fits["Bazant"].params == pytest.approx((300.0, 20.0), rel=1e-8)
    assert fits["no size effect"].p < 1e-6 and fits["straight line"].chi2 > 1.0
    assert [f.dof for f in fits.values()] == [4, 4, 4, 4, 5]
    line = 300.0 - 2.0 * D
    fits = {f.name.split(":")[0]: f for f in size_effect.chi2_fits(D, line, np.full(6, 3.0))}
    assert fits["straight line"].chi2 < 1e-12 and fits["Bazant"].chi2 > fits["straight line"].chi2
    with pytest.raises(RigidintError, match="standard error"):
        size_effect.chi2_fits(D, line, np.full(6, np.nan))


def test_carpinteri_law_is_told_from_bazants_and_the_figure_is_drawn(tmp_path):
    """Means on Carpinteri's multifractal law (errors 1 %) are fit by it exactly and refuse
    Bazant's; the figure is a PNG file."""
    D = np.array([4.0, 8.0, 12.0, 16.0, 32.0, 64.0])
    mfsl = 300.0 * np.sqrt(1 + 5.0 / D)
    fits = {f.name.split(":")[0]: f for f in size_effect.chi2_fits(D, mfsl, 0.01 * mfsl)}
    assert fits["Carpinteri MFSL"].chi2 < 1e-12
    assert fits["Carpinteri MFSL"].params == pytest.approx((300.0, 5.0), rel=1e-6)
    assert fits["Bazant"].p < 1e-6
    f = size_effect.fit(np.repeat(D, 2), np.repeat(mfsl, 2) * np.tile([0.99, 1.01], 6), 1300.0)
    size_effect.figure(f, tmp_path / "se.png")
    assert (tmp_path / "se.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
