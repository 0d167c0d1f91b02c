"""aebd on a car profile closed-loops with hil_sim speaking that car (issue 10): every
built-in scenario on the Toyota (two channels, 16 radar tracks) and the Hyundai (one
channel, one lead object), in process (one PairBus pair per role, aebd's BusClockServer),
against the same scenario on the ICD bus; and the fault tests per profile.

What is compared with the ICD run: no collision, the scenario's own expectations, the
highest zone reached (standby, partial braking, FULL), and no FAULT where the ICD run has
none. The zone *sequences* differ
in the number of PARTIAL_RECOVERY/PARTIAL_RELEASE alternations and in timing, for reasons
of the car, not of the bus: the tracks and SCC11 carry no relative acceleration (the
core's lead-state estimator estimates it, with lag, and runs the car's defaults of
docs/algorithm.md 10.5), the radars report at 20 and 50 Hz instead of
500 Hz, and the car's command is limited (Toyota PRE_COLLISION 20 kN = 7.1 MPa, Kona
10 m/s^2 = 6.4 MPa, where the ICD passes 12 MPa). docs/vehicles.md ("hil_sim") has the
figures.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import pytest

from aebd.icd import AebState
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.faults_vehicle import VehicleFaultError
from hil_sim.scenario import TICK_S, builtin_names, load_scenario
from hil_sim.sensors.faults import FaultSpec
from hil_sim.session import RunResult
from hil_sim.vehicle_frames import check_vehicle_scenario
from tests.closed_loop.harness import describe, run_in_process, run_vehicle_in_process

TOYOTA, KONA = "toyota_rav4_2017", "hyundai_kona_ev_2019"
CARS = (TOYOTA, KONA)
ZONE = {"STANDBY": 0, "PARTIAL_RECOVERY": 1, "PARTIAL_RELEASE": 1, "FULL": 2}

#: (car, scenario) -> why the car cannot run it (checked: the error says so)
NOT_ON_THE_CAR = {
    (TOYOTA, "fault_crc_burst"): "WHEEL_SPEEDS has a checksum",  # it has none
    (TOYOTA, "fault_frozen_counter"): "has a counter",  # EGO_MOTION's messages: none
    (KONA, "fault_implausible"): "ego_speed_mps",  # the wheels' mean: no signal of its own
    (TOYOTA, "aeb_switch_off"): "AEB switch",  # both profiles: aeb_switch_on constant
    (KONA, "aeb_switch_off"): "AEB switch",
}

#: (car, scenario) -> what differs from the ICD run (found, to be looked at on aebd's side),
#: run as strict xfails. Toyota noisy_radar left when the radar tracks became one
#: group for staleness; Toyota stationary_target (lead lost for 0.6 s twice while the radar
#: moved the stopped car to new slots, then FULL at 6.0 s) when a track where the lead's
#: filter predicts it continued the lead's confirmation (docs/tracks.md, rule 7).
KNOWN: dict[tuple[str, str], str] = {
    # Under the activation gate (issue 24, on by default; docs/algorithm.md 11), measured
    # 2026-12-25 03:55 UTC against the ICD bus under profile = "paper" with the gate on:
    (TOYOTA, "cut_in"): (
        "activation gate: partial braking from 2.24 s when 2.5 m/s^2 are needed, with TTC* "
        "of the tracked lead just over 2 s: FULL at 2.32 s (min gap 11.0 m); ICD: partial "
        "from 2.22 s only (4.75 m). To calibrate on the car's track path"
    ),
    (TOYOTA, "stationary_target"): (
        "activation gate: partial braking from 1.26 s as on the ICD bus, then FULL at 6.1 s "
        "in the last metres of the creep to the stopped car (min gap 3.08 m); ICD: partial "
        "only (3.63 m). To calibrate on the car's track path"
    ),
    (KONA, "lead_brake_medium"): (
        "activation gate: partial braking from 1.26 s (ICD 1.12 s, SCC11's confirmation), "
        "then FULL at 7.66 s near the stop (min gap 3.27 m); ICD: partial only (5.02 m)"
    ),
    (KONA, "cut_in"): (
        "the lead-consistency rule confirms the car cutting in over three SCC11 samples "
        "(40 ms, docs/algorithm.md 5.1): partial braking from 2.04 s instead of 2.02 s, then "
        "FULL at 2.2 s (ICD: partial only); minimum gap 11.7 m instead of 2.8 m"
    ),
}


@cache
def _icd(scenario: str) -> dict[str, Any]:
    """The ICD run the car is compared with: the paper's path (``profile = "paper"``), which
    the car's defaults of docs/algorithm.md 10.5 were chosen to reproduce zone for zone, with
    the activation gate on as in every default (issue 24, docs/algorithm.md 11). The
    ICD bus's own default (issue 26: the jerk budget and the partial_max rule on the exact
    radar too) goes FULL in cut_in, lead_brake_medium and stationary_target where the paper's
    path and the cars stay partial (docs/algorithm.md 10.6)."""
    return run_in_process(
        scenario, {"algorithm": {"profile": "paper"}, "activation": {"enabled": True}}
    ).report


def _top(report: dict[str, Any]) -> int:
    """The highest zone reached: standby 0, partial braking 1 (recovery or release: how
    often they alternate depends on the radar, docs/vehicles.md), FULL 2."""
    seen = [ZONE[s] for _t, s in report["state_sequence"] if s in ZONE]
    return max(seen) if seen else 0


def _cases() -> list[Any]:
    out = []
    for car in CARS:
        for sc in builtin_names():
            marks = [pytest.mark.slow]
            if (car, sc) in KNOWN:
                marks.append(pytest.mark.xfail(strict=True, reason=KNOWN[(car, sc)]))
            out.append(pytest.param(car, sc, marks=marks, id=f"{car}-{sc}"))
    return out


@pytest.mark.parametrize(("car", "scenario"), _cases())
def test_every_scenario_closed_loop_on_the_car_as_on_the_icd_bus(car: str, scenario: str) -> None:
    profile = load_profile(car)
    why = NOT_ON_THE_CAR.get((car, scenario))
    if why is not None:
        with pytest.raises(VehicleFaultError, match=why):
            check_vehicle_scenario(load_scenario(scenario), profile, ProfileCodec(profile))
        return
    res = run_vehicle_in_process(scenario, car)
    rep = res.report
    icd = _icd(scenario)
    assert rep["error"] is None and rep["completed"], rep["error"]
    assert not rep["collision"], describe(res)
    assert rep["expectations_met"], (rep["expectations"], describe(res))
    assert _top(rep) == _top(icd), (rep["state_sequence"], icd["state_sequence"])
    states = {s for _t, s in rep["state_sequence"]}
    icd_states = {s for _t, s in icd["state_sequence"]}
    assert ("FAULT" in states) == ("FAULT" in icd_states), rep["state_sequence"]
    assert (
        rep["vehicle"] == car
        and len(rep["brake_cmd_hex"]) == round(load_scenario(scenario).duration_s / TICK_S)
    ) or rep["collision"]


# -- faults per profile ------------------------------------------------------------------

#: car -> (kind, target, window, the message period behind it, the fault bit)
FAULTS = {
    TOYOTA: [
        ("silence", "RADAR_LEAD", (3.0, 3.5), 0.050, 1 << 0),  # the whole radar channel
        ("crc", "EGO_MOTION", (2.0, 2.2), 0.024, 1 << 5),  # SPEED, KINEMATICS
        ("frozen_counter", "RADAR_LEAD", (2.0, 2.4), 0.050, 1 << 5),  # TRACK_A COUNTER
    ],
    KONA: [
        ("silence", "RADAR_LEAD", (3.0, 3.5), 0.020, 1 << 0),  # SCC11
        ("crc", "WHEEL_SPEEDS", (2.0, 2.2), 0.020, 1 << 5),  # WHL_SPD11
        ("frozen_counter", "EGO_MOTION", (2.0, 2.2), 0.010, 1 << 5),  # ESP12, WHL_SPD11
    ],
}


def _fault_cases() -> list[Any]:
    return [
        pytest.param(car, *f, id=f"{car}-{f[0]}-{f[1]}")
        for car, faults in FAULTS.items()
        for f in faults
    ]


def _state_times(res: RunResult) -> list[tuple[float, int, int]]:
    return [
        (k * TICK_S, int(st.state), int(st.fault_flags))
        for k, st in zip(res.log.status_ticks, res.log.statuses, strict=True)
    ]


@pytest.mark.slow
@pytest.mark.parametrize(("car", "kind", "target", "window", "period_s", "bit"), _fault_cases())
def test_each_fault_ends_in_fault_within_the_icd_limits_and_recovers(
    car: str, kind: str, target: str, window: tuple[float, float], period_s: float, bit: int
) -> None:
    start, end = window
    sc = dataclasses.replace(
        load_scenario("steady_following"),
        name=f"{car}_{kind}",
        duration_s=5.0,
        faults=(FaultSpec(kind, target, start, end),),  # type: ignore[arg-type]
    )
    res = run_vehicle_in_process(sc, car)
    assert res.log.error is None and not res.report["collision"]
    times = _state_times(res)
    fault = [t for t, s, f in times if s == int(AebState.FAULT) and f & bit]
    assert fault, describe(res)
    status_s = 0.02  # AEB_STATUS every 10 ticks
    if kind == "silence":  # stale: 10 periods, capped at 100 ms, after the last frame
        limit = start + min(10 * period_s, 0.1) + period_s + status_s
    else:  # invalid at the fifth error: five frames of the window
        limit = start + 5 * period_s + period_s + status_s
    assert start <= fault[0] <= limit + 1e-9, (fault[0], limit)
    assert all(t < end + 0.2 + 10 * period_s for t in fault), fault[-1]
    # recovered: valid again after at most ten good frames (plus the status period)
    after = [s for t, s, _f in times if t >= end + 10 * period_s + 0.1 + status_s]
    assert after and all(s == int(AebState.STANDBY) for s in after)
    assert not [t for t, s, _f in times if t < start and s == int(AebState.FAULT)]
    assert res.report["faults_injected"] > 0
