"""Numerical-stability stress cases: the fast subset runs in CI, the rest behind -m slow."""

import pytest

from rigidint.solve.solvers import available_engines
from rigidint.studies.stress import cases, check


@pytest.mark.parametrize("engine", available_engines()[1:])
@pytest.mark.parametrize("case", cases(quick=True), ids=lambda c: c.name)
def test_stress_quick(case, engine):
    r = check(case, engine)
    assert r["first_differing_event"] is None
    if case.per_event:
        assert r["max_rel_err"] < 1e-9
    else:  # floppy packings: P/w against the initial stiffness (see studies/stress.py)
        assert r["max_err_secant"] < 1e-9 and r["max_rel_err"] < 1e-4
    assert r["max_residual"] < 1e-8
    assert r["finite"] and r["ok"]


@pytest.mark.slow
@pytest.mark.parametrize("case", cases(quick=False), ids=lambda c: c.name)
def test_stress_full(case):
    assert check(case)["ok"]
