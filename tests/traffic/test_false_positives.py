"""The NHTSA crash-imminent-braking false-positive maneuvers on SUMO networks, each on the
ICD bus and on the Toyota profile (16 radar tracks, yaw rate from the ego's path): no
partial braking, no FULL (docs/traffic.md, "False positives").

On the ICD bus the radar reports the in-path lead by ground truth, so none of these has a
lead: the runs check the traffic, the ego's path and the bus. On the Toyota the track
radar sees everything in its field of view, parked cars, posts and the car next door.

KNOWN lists what aebd does that the acceptance does not allow (found by these scenarios,
for aebd's side to look at; strict xfails, so that a fix shows)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from aebd.icd import AebState
from hil_sim.traffic.networks import ENTRY_M
from tests.closed_loop.harness import describe
from tests.traffic.harness import PROFILES, TOYOTA, run_on, scenario_of, traffic_doc
from tests.traffic.sumo_required import needs_sumo

pytestmark = [needs_sumo, pytest.mark.slow]  # closed loop with aebd in process

BRAKING = {AebState.PARTIAL_RECOVERY.name, AebState.PARTIAL_RELEASE.name, AebState.FULL.name}
#: the parked car's centre from the ego lane's centre: half a lane, 1 m, half a car
SHOULDER_LAT_M = 3.5 / 2.0 + 1.0 + 0.9
SPEED_MPS = 100.0 / 3.6

#: (scenario id, profile) -> what aebd does there (a strict xfail)
KNOWN: dict[tuple[str, str], str] = {
    ("entry-R300", TOYOTA): "partial braking for the parked car dead ahead on the straight, "
    "47-60 m before it (docs/tracks.md rule 4: tracks.stationary_near_confirm_s)",
}


def _entry(radius_m: float) -> dict[str, Any]:
    """The parked car where the curve has brought the right shoulder onto the ego's line."""
    doc = traffic_doc("shoulder_curve_entry")
    at_m = ENTRY_M + math.sqrt(2.0 * radius_m * SHOULDER_LAT_M)
    doc["traffic"]["radius_m"] = radius_m
    doc["traffic"]["parked"][0]["at_m"] = at_m
    doc["traffic"]["ego_start_m"] = ENTRY_M - 160.0
    doc["duration_s"] = (at_m - (ENTRY_M - 160.0)) / SPEED_MPS + 1.0
    return doc


def _exit(radius_m: float) -> dict[str, Any]:
    doc = traffic_doc("shoulder_curve_exit")
    exit_m = ENTRY_M + radius_m * math.radians(45.0)
    start = exit_m - 180.0
    doc["traffic"]["radius_m"] = radius_m
    doc["traffic"]["parked"][0]["at_m"] = exit_m + 30.0
    doc["traffic"]["ego_start_m"] = start
    doc["duration_s"] = (exit_m + 30.0 - start) / SPEED_MPS + 1.0
    return doc


def _adjacent_on_curve() -> dict[str, Any]:
    doc = traffic_doc("adjacent_decel")
    doc["traffic"].update(network="curve", radius_m=500.0, angle_deg=45.0, ego_start_m=620.0)
    doc["name"] = "adjacent_decel_curve"
    return doc


CASES: dict[str, Any] = {
    "entry-R300": lambda: _entry(300.0),
    "entry-R500": lambda: _entry(500.0),
    "entry-R1000": lambda: _entry(1000.0),
    "exit-R300": lambda: _exit(300.0),
    "exit-R1000": lambda: _exit(1000.0),
    "roadside": lambda: traffic_doc("roadside_parked"),
    "adjacent-straight": lambda: traffic_doc("adjacent_decel"),
    "adjacent-curve": _adjacent_on_curve,
    "adjacent-s-bend": lambda: traffic_doc("adjacent_s_bend"),
}


def _params() -> list[Any]:
    out = []
    for case in CASES:
        for profile in PROFILES:
            why = KNOWN.get((case, profile))
            marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
            out.append(pytest.param(case, profile, marks=marks, id=f"{case}-{profile}"))
    return out


@pytest.mark.parametrize(("case", "profile"), _params())
def test_no_partial_braking_and_no_full(case: str, profile: str) -> None:
    scenario = scenario_of(CASES[case]())
    res = run_on(scenario, profile)
    rep = res.report
    assert rep["completed"] and not rep["error"], rep["error"]
    states = {s for _t, s in rep["state_sequence"]}
    assert not states & BRAKING, describe(res)
    assert rep["expectations_met"], rep["expectations"]
    assert not rep["collision"]
    if profile == TOYOTA:
        assert rep["radar_scans"] > 0
