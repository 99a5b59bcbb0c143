"""Issue 14's budgets scaled to the machine's learner speed (`pixelracer bench learner`)."""
import pytest

from pixelracer.bench.learner import REFERENCE_STEPS_PER_S, scaled_budgets


def test_the_reference_speed_keeps_the_issues_budgets():
    b = scaled_budgets(REFERENCE_STEPS_PER_S)
    assert b["scale"] == 1.0 and b["privileged_h"] == 1.5 and b["vision_h"] == 3.0


def test_a_slower_machine_gets_proportionally_more_time():
    b = scaled_budgets(11.58)            # the 2-core VM on a slow day
    assert b["scale"] == pytest.approx(18 / 11.58, abs=1e-3)
    assert b["privileged_h"] == pytest.approx(2.33, abs=0.005)
    assert b["vision_h"] == pytest.approx(4.66, abs=0.005)
    assert scaled_budgets(36.0)["privileged_h"] == 0.75


def test_a_non_positive_speed_is_refused():
    with pytest.raises(ValueError, match="steps_per_s must be > 0"):
        scaled_budgets(0.0)
