"""The objectivity study's change on halving (studies/objectivity.py): Welch's interval."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import ttest_ind

from rigidint.studies import objectivity


def test_change_is_welchs_difference_and_interval():
    rng = np.random.default_rng(3)
    a, h = rng.normal(1.2, 0.2, 16), rng.normal(1.4, 0.4, 12)
    d, se, lo, hi = objectivity.change(a, h)
    assert d == pytest.approx(h.mean() - a.mean(), rel=1e-12)
    assert se == pytest.approx(np.hypot(objectivity.sem(a), objectivity.sem(h)), rel=1e-12)
    ci = ttest_ind(h, a, equal_var=False).confidence_interval(objectivity.CONFIDENCE)
    assert (lo, hi) == pytest.approx((ci.low, ci.high), rel=1e-9)
    assert objectivity.change(np.ones(4), np.ones(4)) == (0.0, 0.0, 0.0, 0.0)


def test_table_gives_each_part_its_interval():
    res = {
        k: {p: np.linspace(1.0, 1.3, 5) + (0.1 if k == "halved" else 0) for p in objectivity.PARTS}
        for k in ("as is", "halved")
    }
    text = objectivity.table(res)
    for p in objectivity.PARTS:
        assert f"  {p}: +0.100 ± " in text
    assert "95 % interval [" in text and "n = 5 and 5" in text
