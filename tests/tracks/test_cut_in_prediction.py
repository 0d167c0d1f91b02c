"""Rule 3b (docs/tracks.md): a car moving into the path is taken on its predicted lateral
position when the ego will reach it soon, and nothing that is not moving into the path is.

The cut-in is SUMO's injected one of ``traffic_highway_toyota`` seed 643172102 (the ego at
22 m/s, a car 13.4 m ahead and 3.45 m to the left at 11 m/s, changing lanes at up to
1.7 m/s): its centre never came within ``enter_half_width_m`` before its corner hit the
ego, and the selector (rule 3 alone) never took it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from aebd.core.tracks import TrackSelectorParams

from .world import Obj, World, first_time, ids

P = TrackSelectorParams()
EGO_MPS = 22.0


def _lane_change(lat_speed_mps: float, ramp_s: float = 0.4) -> Callable[[World], None]:
    """The car's lateral speed ramps to ``lat_speed_mps`` over ``ramp_s`` (SUMO's)."""

    def each(w: World) -> None:
        car = w.objs[0]
        share = min(w.t_s / ramp_s, 1.0)
        car.lat_speed_mps = lat_speed_mps * share

    return each


def _cut_in(params: TrackSelectorParams = P) -> World:
    """The seed's car as the radar first reports it (slot 6), before it moves."""
    return World(EGO_MPS, [Obj(6, 13.4, 3.45, 11.0)], params=params)


def test_the_sumo_cut_in_is_taken_before_its_corner_reaches_the_ego() -> None:
    w = _cut_in()
    log = w.run(1.2, _lane_change(-1.7))
    t_sel = first_time(log, 6)
    assert t_sel is not None
    gap_m = 13.4 - (EGO_MPS - 11.0) * t_sel
    # the car's centre is still well outside the corridor, its near edge outside the
    # ego's width: the overlap is predicted, not seen
    lat_m = w.objs[0].y_m
    assert lat_m > P.enter_half_width_m
    assert gap_m > 5.0  # 0.45 s before it reaches the ego
    # and it stays the lead until it reaches the ego
    assert set(ids([(t, s) for t, s in log if t >= t_sel])) == {6}


def test_rule_3_alone_does_not_take_it() -> None:
    w = _cut_in(TrackSelectorParams(cut_in_horizon_s=1e-6))
    log = w.run(1.2, _lane_change(-1.7))
    assert 6 not in ids(log)


@pytest.mark.parametrize("lat_speed_mps", [0.0, -0.3, +0.5, +1.5])
def test_a_closing_car_in_the_next_lane_not_moving_in_is_never_the_lead(
    lat_speed_mps: float,
) -> None:
    """Still, weaving below the noise threshold, or moving away: the same car and closing
    speed as the cut-in."""
    w = _cut_in()
    log = w.run(1.2, _lane_change(lat_speed_mps))
    assert 6 not in ids(log)


def test_a_car_moving_in_too_slowly_to_overlap_the_ego_is_not_taken() -> None:
    """0.8 m/s toward the path from 3.45 m: at the ego 0.9 s later it is 2.7 m over."""
    w = World(EGO_MPS, [Obj(6, 10.0, 3.45, 11.0)])
    log = w.run(0.85, _lane_change(-0.8, ramp_s=0.05))
    assert 6 not in ids(log)


def test_a_car_moving_in_far_ahead_waits_for_the_corridor() -> None:
    """Closing slowly (reached in over ``cut_in_horizon_s``): taken when its centre enters
    the corridor (rule 3), as before."""
    w = World(EGO_MPS, [Obj(6, 30.0, 3.45, 20.0)])
    log = w.run(3.0, _lane_change(-1.0, ramp_s=0.05))
    t_sel = first_time(log, 6)
    assert t_sel is not None
    t_enter = (3.45 - P.enter_half_width_m) / 1.0  # (the ramp and a scan's lag: 0.1 s)
    assert t_enter - 1e-9 <= t_sel <= t_enter + 0.1 + 1e-9


def test_a_closing_car_in_the_next_lane_at_a_curves_entrance_is_not_taken() -> None:
    """The ego turns into a left curve (R 500 m at 27.8 m/s) behind a car in the left lane
    slowing 20 m ahead: in the radar's frame the car drifts right at ``yaw x`` (1.1 m/s)
    while the slow path has not followed yet, a lateral speed toward the path that is the
    ego's own turn (the ``adjacent-curve`` false positive in tests/traffic without it: FULL
    at 20 m, dy 3.9 m, -1.2 m/s, closing at 10.6 m/s): rule 3b waits
    for a settled path (the two yaw filters agreeing within the dead band)."""
    v = 27.8
    car = Obj(6, 30.0, 3.9, v - 10.0)
    w = World(v, [car])

    def turn(world: World) -> None:
        if car.x_m <= 24.0:
            world.yaw_rate_radps = v / 500.0
            car.lat_speed_mps = -world.yaw_rate_radps * car.x_m

    assert 6 not in ids(w.run(2.5, turn))


def test_a_parked_car_the_ego_turns_toward_is_not_taken_by_prediction() -> None:
    """A stationary object never enters by prediction (rule 4 decides it): a parked car
    2.5 m off the path drifting toward it in the radar's frame at 2 m/s, 15 m ahead."""
    w = World(EGO_MPS, [Obj(6, 15.0, 2.5, 0.0, lat_speed_mps=-2.0)])
    assert 6 not in ids(w.run(0.6))


@pytest.mark.parametrize("field", ["cut_in_max_range_m", "cut_in_horizon_s", "swept_half_width_m"])
def test_its_params_are_validated(field: str) -> None:
    with pytest.raises(ValueError, match=field):
        bad: dict[str, Any] = {field: 0.0}
        TrackSelectorParams(**bad)
