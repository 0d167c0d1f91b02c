"""The paper's two scenarios, open loop with crude kinematics (section 3, Fig. 11-12)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest

from aebd.core import AlgorithmParams, ControllerParams
from aebd.core.activation import ActivationParams
from aebd.icd import AebState
from tests.core.openloop import FULL, FULL_JERK, KMH, PARTIAL, PARTIAL_JERK, Trace, run, segments

#: The paper's activation (TTC* alone): the activation gate is not the paper's.
PARAMS = replace(ControllerParams(), activation=ActivationParams(enabled=False))


@pytest.fixture(scope="module")
def partial() -> Trace:
    return run(PARAMS, 110 * KMH, 50.0, PARTIAL, 10.0)


@pytest.fixture(scope="module")
def full() -> Trace:
    return run(PARAMS, 110 * KMH, 20.0, FULL, 5.0)


def _names(trace: Trace) -> list[str]:
    return [name for _, name in segments(trace)]


def test_partial_scenario_zone_sequence(partial: Trace) -> None:
    segs = segments(partial)
    names = _names(partial)
    assert names[0] == "STANDBY"
    assert "FULL" not in names
    assert set(names) <= {"STANDBY", "PARTIAL_RECOVERY", "PARTIAL_RELEASE"}
    first_rec = next(t for t, n in segs if n == "PARTIAL_RECOVERY")
    assert 2.0 <= first_rec <= 3.2  # paper: "at approximately 2.5 s"
    # Every recovery is followed by a release (never an abrupt stop of braking).
    for (_, a), (_, b) in itertools.pairwise(segs):
        if a == "PARTIAL_RECOVERY":
            assert b == "PARTIAL_RELEASE"
    # The second deceleration of the lead (from 5.5 s) brings a second braking.
    assert any(n == "PARTIAL_RECOVERY" and t >= 5.5 for t, n in segs)
    assert min(partial.gap_m) > 15.0


def test_partial_scenario_second_braking_is_stronger(partial: Trace) -> None:
    """Paper: a higher recovery pressure in the second deceleration (smaller gap)."""
    first = max(
        o.pressure_req_mpa for t, o in zip(partial.t_s, partial.outputs, strict=True) if t < 5.5
    )
    second = max(
        o.pressure_req_mpa for t, o in zip(partial.t_s, partial.outputs, strict=True) if t >= 5.5
    )
    assert second > first > 0.0


def _max_jerk(trace: Trace) -> float:
    dt = PARAMS.algorithm.control_period_s
    a = trace.ego_accel_mps2
    return max(abs(a[i + 1] - a[i]) / dt for i in range(len(a) - 1))


def test_cubic_profile_has_less_jerk_than_the_step_baseline(partial: Trace) -> None:
    step_params = replace(PARAMS, algorithm=AlgorithmParams(pressure_profile="step"))
    stiff = run(step_params, 110 * KMH, 50.0, PARTIAL, 10.0)
    assert "FULL" not in _names(stiff)
    assert _max_jerk(partial) < 0.5 * _max_jerk(stiff)


def test_full_scenario_zone_sequence(full: Trace) -> None:
    segs = segments(full)
    names = [n for _, n in segs]
    assert names[:3] == ["STANDBY", "PARTIAL_RECOVERY", "FULL"]
    t_rec, t_full, t_exit = segs[1][0], segs[2][0], segs[3][0]
    assert t_full - t_rec <= 0.55  # paper: partial braking for about 0.4 s
    # FULL is released exactly when the ego has become slower than the lead.
    i_exit = full.t_s.index(t_exit)
    assert full.ego_speed_mps[i_exit] < full.lead_speed_mps[i_exit]
    assert full.ego_speed_mps[i_exit - 1] >= full.lead_speed_mps[i_exit - 1]
    assert full.outputs[i_exit].reason == "rel_speed>0"
    # Full pressure held from entry to exit.
    for i in range(full.t_s.index(t_full), i_exit):
        assert full.outputs[i].state == AebState.FULL
        assert full.outputs[i].pressure_req_mpa == PARAMS.algorithm.full_brake_pressure_mpa
    assert 1.5 <= t_exit <= 3.0  # paper: about 2.31 s
    # No collision; the gap lost during full braking is a few metres (paper: about 2.4 m).
    i_full = full.t_s.index(t_full)
    assert min(full.gap_m) > 10.0
    assert full.gap_m[i_full] - min(full.gap_m[i_full : i_exit + 1]) < 5.0


def test_full_scenario_fcw_before_full(full: Trace) -> None:
    t_fcw = next(t for t, o in zip(full.t_s, full.outputs, strict=True) if o.fcw)
    t_full = next(
        t for t, o in zip(full.t_s, full.outputs, strict=True) if o.state == AebState.FULL
    )
    assert t_fcw < t_full


def test_quantised_sensors_give_the_same_zone_sequence(partial: Trace) -> None:
    """ICD resolutions make the two-point TTC* slope noisy; the zones stay the same."""
    quantised = run(PARAMS, 110 * KMH, 50.0, PARTIAL, 10.0, quantize=True)
    exact = segments(partial)
    noisy = segments(quantised)
    assert [n for _, n in noisy] == [n for _, n in exact]
    for (t_a, _), (t_b, _) in zip(exact, noisy, strict=True):
        assert abs(t_a - t_b) <= 0.02
    p_exact = max(o.pressure_req_mpa for o in partial.outputs)
    p_noisy = max(o.pressure_req_mpa for o in quantised.outputs)
    assert p_noisy == pytest.approx(p_exact, rel=0.1)


def _peak_decel(trace: Trace) -> float:
    return -min(trace.ego_accel_mps2)


def test_bounded_lead_extrapolation_keeps_partial_braking_gentle() -> None:
    """Lead deceleration building up at 10 m/s^3: the paper's literal quadratic extrapolation
    predicts the ramp to go on for the whole plan and brakes the ego at up to 1 g for a lead
    at 2.55 m/s^2; bounded by the observed accelerations the ego stays below the lead."""
    bounded = run(PARAMS, 110 * KMH, 50.0, PARTIAL_JERK, 10.0)
    assert _peak_decel(bounded) < 2.55
    assert "FULL" not in _names(bounded)
    literal_params = replace(PARAMS, algorithm=replace(PARAMS.algorithm, bounded_lead_fit=False))
    literal = run(literal_params, 110 * KMH, 50.0, PARTIAL_JERK, 10.0)
    assert _peak_decel(literal) > 2.0 * _peak_decel(bounded)


def test_sudden_braking_to_a_stop_is_caught_by_full_braking() -> None:
    """hil_sim's paper_full lead (-8 m/s^2 at 40 m/s^3, to a stop): partial, then FULL held
    until both stand, then released (standstill)."""
    trace = run(PARAMS, 110 * KMH, 20.0, FULL_JERK, 7.0)
    names = _names(trace)
    assert names[:3] == ["STANDBY", "PARTIAL_RECOVERY", "FULL"]
    assert min(trace.gap_m) > 5.0
    exit_i = next(
        i
        for i in range(1, len(trace.outputs))
        if trace.outputs[i - 1].state == AebState.FULL and trace.outputs[i].state != AebState.FULL
    )
    assert trace.outputs[exit_i].reason in ("rel_speed>0", "standstill")
