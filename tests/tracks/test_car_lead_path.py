"""A track car's lead goes through one estimator, the core's (issue 15), not the selector's
filter and then the estimator in series: lag, overshoot and noise by path, as
docs/tracks.md states them (tests/tracks/car_lead_figures.py)."""

from __future__ import annotations

import pytest

from tests.tracks.car_lead_figures import accel_noise_mps2, step_response


def test_one_estimator_follows_a_braking_lead_as_fast_as_the_selector_filter() -> None:
    t50, t90, over = step_response("one")
    assert t50 <= 0.18 and t90 <= 0.36 and over <= 0.06
    s50, _s90, s_over = step_response("series")
    assert s50 > t50 and s_over > 2 * over  # the series path: a scan later, 3x the overshoot


def test_the_egos_own_braking_is_no_lag_for_the_one_estimator() -> None:
    """FULL braking of the ego (-8 m/s^2): the estimator subtracts the ego's measured
    motion; the selector's filter of the relative motion needed 0.3 s to follow it, and in
    series the estimator then dipped 14 % on the lagging samples. (The estimator integrates
    the measured acceleration by the trapezoid rule, this world the speed by Euler steps:
    half a cycle's step apart, 0.4 % of overshoot.)"""
    assert step_response("one", ego=True, step_mps2=-8.0) == (
        0.0,
        0.0,
        pytest.approx(0.0, abs=0.01),
    )
    _t50, t90, _ = step_response("selector", ego=True, step_mps2=-8.0)
    assert t90 >= 0.25
    assert step_response("series", ego=True, step_mps2=-8.0)[2] > 0.1


@pytest.mark.parametrize("seed", [7, 3])
def test_noise_of_the_one_estimator(seed: int) -> None:
    """RAV4 track noise (0.15 m, 0.05 m/s): 0.19 m/s^2 of relative-acceleration noise, the
    selector filter's figure (the series path smoothed it to 0.15 at the cost above)."""
    assert accel_noise_mps2("one", seed) <= 0.23
    assert accel_noise_mps2("series", seed) < accel_noise_mps2("one", seed)
