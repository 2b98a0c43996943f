"""Where the first crack starts (studies/tipband.py): the crack band scene's claim on the seeds it
was chosen on, and the counts the study prints."""

from __future__ import annotations

from rigidint.api import load_scene
from rigidint.studies import tipband


def test_crack_band_starts_at_the_tip_and_stays_clear_of_the_grips():
    # chosen on seeds 0-19 (20/20 and 20/20); held out in docs/validation.md
    sc = load_scene("crack_band")
    runs = [tipband.tip_run(sc, s) for s in range(3)]
    assert all(r.at_tip and r.grips_clear for r in runs), runs
    lines = tipband.summary(runs)
    assert [ln.endswith(": 3/3 seeds") for ln in lines[:3]] == [True] * 3
    assert all(r.grips_clear_to_peak for r in runs)


def test_paper1987_grips_cracks_by_its_grips():
    # the paper's kept shear and a 16 in specimen: a crack 1-2 d_max from a grip on seed 0
    r = tipband.tip_run(load_scene("paper1987_grips"), 0)
    assert r.at_tip and not r.grips_clear and 1.0 <= r.grip_min_dmax < tipband.GRIP_CLEAR


def test_the_peak_count_sees_only_the_events_up_to_the_peak():
    # seed 0 of paper1987_grips: its grip cracks come after the peak (w = 1.48 w_peak)
    r = tipband.tip_run(load_scene("paper1987_grips"), 0)
    assert r.grips_clear_to_peak and r.grip_min_peak_dmax > r.grip_min_dmax
