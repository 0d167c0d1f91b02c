"""The activation gate (aebd.core.activation): the required deceleration against closed
forms, the gate's three zones, its parameters, and that ``enabled = false`` is the seed's
behaviour exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aebd.core.activation import OPEN, ActivationParams, activation_gate, required_decel_mps2
from aebd.physics.params import ParameterError


def test_stationary_lead_is_v_squared_over_2s() -> None:
    # CCRs at 50 km/h, 27.8 m: 13.89^2 / (2 * 27.8)
    assert required_decel_mps2(27.8, 13.89, 0.0, 0.0, 0.0, 0.0) == pytest.approx(3.47, abs=0.01)


def test_moving_lead_at_constant_speed_is_the_relative_problem() -> None:
    # closing at 10 m/s over 20 m: 100 / 40
    assert required_decel_mps2(20.0, 30.0, 20.0, 0.0, 0.0, 0.0) == pytest.approx(2.5)
    # the lead also brakes at 2 m/s^2 and is still moving when the speeds match: + 2
    assert required_decel_mps2(20.0, 30.0, 20.0, 0.0, -2.0, 0.0) == pytest.approx(4.5)


def test_lead_stopping_first_is_stopping_behind_it() -> None:
    # lead 10 m/s braking at 5: stops in 2 s after 10 m; speeds would match later (2 s x
    # 30 / 10 = 6 s > 2 s), so the ego stops within 30 + 10 m: 20^2 / 80
    assert required_decel_mps2(30.0, 20.0, 10.0, 0.0, -5.0, 0.0) == pytest.approx(5.0)


def test_opening_gap_and_standstill() -> None:
    assert required_decel_mps2(10.0, 20.0, 25.0, 0.0, 0.0, 0.0) == 0.0
    assert required_decel_mps2(5.0, 0.0, 0.0, 0.0, 0.0, 0.5) == 0.0
    assert required_decel_mps2(0.0, 5.0, 0.0, 0.0, 0.0, 0.0) == math.inf


def test_delay_moves_both_cars_first() -> None:
    # 1 s at 10 m/s closing on a stationary lead 20 m ahead: 10 m left, 100 / 20
    assert required_decel_mps2(20.0, 10.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx(5.0)
    # contact within the delay
    assert required_decel_mps2(5.0, 10.0, 0.0, 0.0, 0.0, 1.0) == math.inf
    # a driver already braking at 5 m/s^2 stops in 1 s within the delay: nothing more needed
    assert required_decel_mps2(20.0, 5.0, 0.0, -5.0, 0.0, 1.0) == 0.0


@given(
    gap=st.floats(0.5, 200.0),
    v_e=st.floats(0.0, 50.0),
    v_l=st.floats(0.0, 50.0),
    a_l=st.floats(-10.0, 3.0),
)
def test_the_required_deceleration_just_avoids_contact(
    gap: float, v_e: float, v_l: float, a_l: float
) -> None:
    """Braking at d (no delay) keeps the gap >= 0; at 0.9 d it does not (where d matters,
    > 0.5 m/s^2)."""
    d = required_decel_mps2(gap, v_e, v_l, 0.0, a_l, 0.0)
    assert d >= 0.0
    if d > 0.5:
        assert _min_gap(gap, v_e, v_l, a_l, d * 1.001) >= -0.01
        assert _min_gap(gap, v_e, v_l, a_l, 0.9 * d) < 0.0


def _min_gap(gap: float, v_e: float, v_l: float, a_l: float, d: float) -> float:
    """The lowest gap while the ego brakes at ``d`` to a stop, on a fine grid of the exact
    positions (each car stops and stays)."""
    t_e = v_e / d
    t = np.linspace(0.0, t_e, 20001)
    x_e = v_e * t - 0.5 * d * t * t
    t_l = np.minimum(t, v_l / -a_l) if a_l < 0.0 else t
    x_l = v_l * t_l + 0.5 * a_l * t_l * t_l
    return float(np.min(gap + x_l - x_e))


def test_gate_zones() -> None:
    p = ActivationParams(enabled=True)
    # CCRs 50 km/h at 27.8 m (TTC 2 s): 3.47 m/s^2 now, more after the 0.3 s delay
    g = activation_gate(p, True, 27.8, -13.89, 0.0, 13.89, 0.0, False)
    assert g.partial and g.full and g.fcw
    # stop-and-go: 3 m/s closing at 2.7 m/s on 5.2 m, the driver easing off at 1 m/s^2
    g = activation_gate(p, True, 5.2, -2.7, 1.0, 3.0, -1.0, False)
    assert not (g.partial or g.full or g.fcw)
    # the same while aebd brakes (its own deceleration is not the driver's)
    g = activation_gate(p, True, 5.2, -2.7, 1.0, 3.0, -1.0, True)
    assert not g.full
    assert not activation_gate(p, False, 5.0, -5.0, 0.0, 10.0, 0.0, False).partial
    off = ActivationParams(enabled=False)
    assert activation_gate(off, False, 5.0, 5.0, 0.0, 1.0, 0.0, False) is OPEN


def test_no_warning_creeping_in_a_queue() -> None:
    """The real set's creep (OpenACC, Toyota path): 0.71 m/s, 0.96 m behind a stopped
    lead. Contact within the reaction time, so the warning's deceleration test holds; the
    speed floor keeps it quiet, and braking stays possible."""
    p = ActivationParams()
    g = activation_gate(p, True, 0.96, -0.71, 0.0, 0.71, 0.0, False)
    assert not g.fcw
    # the braking zones have no floor: 7 km/h, 0.5 m from a stopped car
    g = activation_gate(p, True, 0.5, -2.0, 0.0, 2.0, 0.0, False)
    assert g.partial and g.full and not g.fcw
    assert activation_gate(
        ActivationParams(fcw_min_speed_mps=0.0), True, 0.96, -0.71, 0.0, 0.71, 0.0, False
    ).fcw
    # just above the floor, the same geometry warns
    v = p.fcw_min_speed_mps
    assert activation_gate(p, True, 0.96 * v / 0.71, -v, 0.0, v, 0.0, False).fcw


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("system_delay_s", -0.1),
        ("fcw_reaction_s", 4.0),
        ("full_min_decel_mps2", 16.0),
        ("partial_min_decel_mps2", math.nan),
        ("fcw_min_speed_mps", -1.0),
    ],
)
def test_bad_parameters(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"activation.{field}"):
        ActivationParams(**{field: value})  # type: ignore[arg-type]
