"""TTC* (Eq. 1-2): hand-computed tables for every branch, continuity, first-root property."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from aebd.core import ttc_star, ttc_star_stop_aware

INF = math.inf

# (gap, rel_speed, rel_accel, expected TTC*) computed by hand.
TABLE = [
    # a > 0: closing and D > 0: 4 - 5t + t^2 (a = 2) has roots 1 and 4: the first is 1
    (4.0, -5.0, 2.0, 1.0),
    # a > 0, D = 0: 8 - 4t + t^2/... : v^2 = 2 a s0 with s0 = 4, v = -4, a = 2 -> double root 2
    (4.0, -4.0, 2.0, 2.0),
    # a > 0, D < 0: 10 - 2t + t^2 never reaches 0
    (10.0, -2.0, 2.0, INF),
    # a > 0, opening
    (10.0, 1.0, 2.0, INF),
    # a > 0, v = 0
    (10.0, 0.0, 2.0, INF),
    # a = 0, closing: 50 / 10
    (50.0, -10.0, 0.0, 5.0),
    # a = 0, opening or constant
    (50.0, 3.0, 0.0, INF),
    (50.0, 0.0, 0.0, INF),
    # a < 0, v = 0: sqrt(2 s0 / |a|) = sqrt(100 / 4) = 5
    (50.0, 0.0, -4.0, 5.0),
    # a < 0, opening: 12 + 4 t - t^2 = 0 -> t = 2 + sqrt(16) = 6 (a = -2)
    (12.0, 4.0, -2.0, 6.0),
    # a < 0, closing: 16 - 6 t - t^2 = 0 -> t = -3 + 5 = 2 (a = -2)
    (16.0, -6.0, -2.0, 2.0),
    # touching or overlapping
    (0.0, -5.0, 0.0, 0.0),
    (-1.0, 5.0, 1.0, 0.0),
    (0.0, 5.0, 1.0, 0.0),
]


@pytest.mark.parametrize(("gap", "v", "a", "expected"), TABLE)
def test_table(gap: float, v: float, a: float, expected: float) -> None:
    got = ttc_star(gap, v, a)
    if math.isinf(expected):
        assert math.isinf(got) and got > 0
    else:
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("position", [0, 1, 2])
def test_non_finite_rejected(bad: float, position: int) -> None:
    args = [10.0, -1.0, 0.5]
    args[position] = bad
    with pytest.raises(ValueError, match="finite"):
        ttc_star(*args)


@pytest.mark.parametrize("a", [1e-12, -1e-12, 1e-300, -1e-300])
def test_continuous_at_zero_accel(a: float) -> None:
    s0, v = 37.0, -4.2
    assert ttc_star(s0, v, a) == pytest.approx(-s0 / v, rel=1e-9)


def test_no_jump_across_zero_accel() -> None:
    s0, v = 30.0, -3.0
    values = [ttc_star(s0, v, k * 1e-7) for k in range(-50, 51)]
    steps = [abs(b - a) for a, b in itertools.pairwise(values)]
    # Smooth: consecutive differences are all of the same small size (derivative ~ s0^2/v^3).
    assert max(steps) < 1e-5
    assert max(steps) < 1.5 * min(steps)


def test_no_cancellation_when_opening_slowly_decelerating() -> None:
    # v > 0, tiny negative a: the root is about 2 v / |a|, far away but finite and accurate.
    s0, v, a = 10.0, 20.0, -1e-6
    exact = (v + math.sqrt(v * v - 2 * a * s0)) / -a
    assert ttc_star(s0, v, a) == pytest.approx(exact, rel=1e-12)


finite = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)


@given(
    gap=st.floats(min_value=0.01, max_value=400.0),
    v=finite,
    a=st.floats(min_value=-20.0, max_value=20.0),
)
def test_first_positive_root(gap: float, v: float, a: float) -> None:
    t = ttc_star(gap, v, a)
    assert t > 0.0

    def s(x: float) -> float:
        return gap + v * x + 0.5 * a * x * x

    if math.isinf(t):
        # No root: the parabola stays positive (check its minimum over t > 0).
        if a > 0 and v < 0:
            assert s(-v / a) > -1e-9 * gap
        else:
            assert all(s(x) > 0 for x in (0.1, 1.0, 10.0, 100.0))
        return
    scale = gap + abs(v) * t + abs(a) * t * t
    assert abs(s(t)) <= 1e-9 * scale
    for frac in (0.0, 0.25, 0.5, 0.75, 0.99):
        assert s(frac * t) > -1e-9 * scale


@given(
    gap=st.floats(min_value=1.0, max_value=200.0),
    rel_v=st.floats(min_value=-20.0, max_value=5.0),
    rel_a=st.floats(min_value=-8.0, max_value=3.0),
    ego_v=st.floats(min_value=5.0, max_value=40.0),
    ego_a=st.floats(min_value=-3.0, max_value=1.0),
)
def test_stop_aware_agrees_when_nobody_stops_first(
    gap: float, rel_v: float, rel_a: float, ego_v: float, ego_a: float
) -> None:
    lead_v = ego_v + rel_v
    assume(lead_v > 0.5)
    t = ttc_star(gap, rel_v, rel_a)
    assume(math.isfinite(t))
    lead_a = ego_a + rel_a
    stop_l = lead_v / -lead_a if lead_a < 0 else INF
    stop_e = ego_v / -ego_a if ego_a < 0 else INF
    assume(t < min(stop_l, stop_e) - 1e-6)
    assert ttc_star_stop_aware(gap, rel_v, rel_a, ego_v, ego_a) == pytest.approx(t, rel=1e-9)


def test_stop_aware_lead_braking_to_stop() -> None:
    # Both at 20 m/s, gap 30 m; the lead brakes at 8 m/s^2, the ego keeps its speed.
    gap, ego_v = 30.0, 20.0
    plain = ttc_star(gap, 0.0, -8.0)
    assert plain == pytest.approx(math.sqrt(2 * gap / 8.0))  # 2.74 s, lead still "moving"
    # Lead stops after 2.5 s having covered 25 m; gap then 30 + 25 - 50 = 5 m, closing at
    # 20 m/s: contact at 2.75 s. The plain formula's lead would have reversed by then.
    aware = ttc_star_stop_aware(gap, 0.0, -8.0, ego_v, 0.0)
    assert aware == pytest.approx(2.75, rel=1e-12)
    assert aware > plain


def test_stop_aware_ego_stops_before_standing_lead() -> None:
    # Lead standing 30 m ahead; the ego at 10 m/s brakes at 4 m/s^2: stops after 12.5 m.
    aware = ttc_star_stop_aware(30.0, -10.0, 4.0, 10.0, -4.0)
    assert math.isinf(aware)
    # The plain formula agrees here (no real root), but for a harder lead: lead at 10 m/s
    # braking at 9, ego at 10 braking at 4, gap 5: lead stops after 5.56 m (1.11 s).
    aware = ttc_star_stop_aware(5.0, 0.0, -5.0, 10.0, -4.0)
    plain = ttc_star(5.0, 0.0, -5.0)
    assert plain == pytest.approx(math.sqrt(10.0 / 5.0))
    # Exact: the lead's stop at 10/9 s, then 5 + 50/9 - (10 t - 2 t^2) = 0.
    t_root = (10 - math.sqrt(100 - 8 * (5 + 50 / 9))) / 4
    assert t_root > 10 / 9
    assert aware == pytest.approx(t_root, rel=1e-12)


def test_stop_aware_rejects_non_finite() -> None:
    with pytest.raises(ValueError, match="finite"):
        ttc_star_stop_aware(10.0, -1.0, 0.0, math.nan, 0.0)
