"""Events injected through TraCI, closed loop with aebd in process: a lead braking at 6 and
9 m/s^2, a cut-in, a cut-out revealing a stopped car. Each against what it must do, and
the lead's braking and the cut-in against their scripted-lead twins (the same event on
hil_sim's one-lead road): no collision where the twin avoids it."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from hil_sim.models.lead import LeadParams, LeadSegment
from hil_sim.scenario import load_scenario
from hil_sim.traffic.simulation import TrafficWorld
from tests.closed_loop.harness import describe, run_in_process
from tests.traffic.harness import TOYOTA, run_on, scenario_of, traffic_doc
from tests.traffic.sumo_required import needs_sumo

pytestmark = [needs_sumo, pytest.mark.slow]  # closed loop with aebd in process

BRAKING = {"PARTIAL_RECOVERY", "PARTIAL_RELEASE", "FULL"}


def _lead_brakes(decel_mps2: float) -> dict[str, Any]:
    doc = traffic_doc("lead_brakes")
    doc["traffic"]["events"][0]["decel_mps2"] = decel_mps2
    return doc


def _twin_of_lead_brakes(decel_mps2: float) -> Any:
    """The scripted road: the same speeds, gap and braking (at once: no jerk limit)."""
    sc = load_scenario("lead_brake_hard_close")
    return dataclasses.replace(
        sc,
        name="lead_brakes_twin",
        duration_s=9.0,
        ego_speed_mps=25.0,
        lead_speed_mps=25.0,
        gap_m=40.0,
        lead=LeadParams((LeadSegment(2.0, -decel_mps2, 0.0),), 1000.0),
        driver=dataclasses.replace(sc.driver, set_speed_mps=25.0),
        expect=dataclasses.replace(sc.expect, states_seen=(), max_state=None, min_gap_m=None),
    )


@pytest.mark.parametrize("decel_mps2", [6.0, 9.0])
def test_a_lead_braking_hard_is_braked_for_as_its_scripted_twin(decel_mps2: float) -> None:
    res = run_on(scenario_of(_lead_brakes(decel_mps2)), "icd")
    twin = run_in_process(_twin_of_lead_brakes(decel_mps2))
    rep = res.report
    assert rep["completed"], rep["error"]
    world = res.sim.world
    assert isinstance(world, TrafficWorld)
    assert [(e.kind, v) for e, _t, v in world.events.fired] == [("brake", "lead")]
    assert {s for _t, s in rep["state_sequence"]} & BRAKING, describe(res)
    if not twin.report["collision"]:
        assert not rep["collision"], describe(res) + "\ntwin:\n" + describe(twin)
    # the same event: aebd's first brake request within 0.2 s of the twin's
    assert rep["first_brake_request_s"] == pytest.approx(
        twin.report["first_brake_request_s"], abs=0.2
    )


def test_a_lead_braking_hard_on_the_toyota() -> None:
    res = run_on(scenario_of(_lead_brakes(8.0)), TOYOTA)
    rep = res.report
    assert rep["completed"] and not rep["collision"], describe(res)
    assert {s for _t, s in rep["state_sequence"]} & BRAKING


def test_a_cut_in_is_braked_for_as_its_scripted_twin() -> None:
    res = run_on(load_scenario("traffic/cut_in"), "icd")
    twin = run_in_process("cut_in")
    rep = res.report
    tr = res.sim.trace
    first = next(k for k, seen in enumerate(tr.lead_visible) if seen)
    assert tr.t_s[first] > 2.0  # the car becomes the lead during its lane change
    # once its footprint overlaps the ego's lane (21.9 m), before SUMO's leader (17.4 m,
    # where the twin's appears: 18 m)
    assert tr.gap_m[first] == pytest.approx(21.9, abs=1.0)
    assert {s for _t, s in rep["state_sequence"]} & BRAKING, describe(res)
    assert not twin.report["collision"] and not rep["collision"], describe(res)


@pytest.mark.parametrize("profile", ["icd", TOYOTA])
def test_a_cut_out_revealing_a_stopped_car(profile: str) -> None:
    res = run_on(load_scenario("traffic/cut_out"), profile)
    rep = res.report
    world = res.sim.world
    assert isinstance(world, TrafficWorld)
    assert [e.kind for e, _t, _v in world.events.fired] == ["cut_out"]
    assert world.world.leader is not None and world.world.leader.vehicle_id == "stopped"
    assert {s for _t, s in rep["state_sequence"]} & BRAKING, describe(res)
    assert not rep["collision"], describe(res)
    assert res.sim.ego.speed_mps < 5.0  # (nearly) stopped behind it
