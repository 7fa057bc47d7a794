"""The navigator's speed ramp for an ageing obstacle scan."""
import math

from ezrassor_autonomy.planning.stale_speed import stale_speed_scale


def test_full_speed_until_slowdown_age_then_linear_to_zero_at_timeout():
    assert stale_speed_scale(0.0, 0.15, 0.25) == 1.0
    assert stale_speed_scale(0.15, 0.15, 0.25) == 1.0
    assert math.isclose(stale_speed_scale(0.20, 0.15, 0.25), 0.5)
    assert stale_speed_scale(0.25, 0.15, 0.25) == 0.0
    assert stale_speed_scale(3.0, 0.15, 0.25) == 0.0


def test_bad_ages_stop_and_a_ramp_at_or_past_the_timeout_is_off():
    assert stale_speed_scale(math.nan, 0.15, 0.25) == 0.0
    assert stale_speed_scale(math.inf, 0.15, 0.25) == 0.0
    assert stale_speed_scale(-0.1, 0.15, 0.25) == 1.0      # future stamps are the stale check's business
    assert stale_speed_scale(0.2, 0.25, 0.25) == 1.0
    assert stale_speed_scale(0.2, 0.30, 0.25) == 1.0
