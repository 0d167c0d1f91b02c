"""FULL's exit (docs/algorithm.md 5.1): the paper's for a confirmed lead, at once through the
release for a lead the consistency rule retracted (``Inputs.lead_retracted``)."""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import pairwise

import pytest

from aebd.core.params import ControllerParams
from aebd.icd import AebMode, AebState
from tests.core.machine_helpers import CLEAR, EMERG, NO_LEAD, OPENING, PARAMS, Runner, mk

FULL_MPA = ControllerParams().algorithm.full_brake_pressure_mpa


def _in_full() -> Runner:
    r = Runner()
    r.run(CLEAR, 10)
    assert r.run(EMERG, 5).state is AebState.FULL
    return r


def test_a_confirmed_lead_that_goes_far_keeps_full_while_closing() -> None:
    """The paper: FULL holds until the relative speed turns positive, whatever TTC* says."""
    r = _in_full()
    out = r.run(CLEAR, 100)  # 50 m, closing at 5 m/s: TTC* 10 s, still closing
    assert out.state is AebState.FULL and out.pressure_req_mpa == FULL_MPA


def test_a_retracted_lead_ends_full_at_once_through_the_release() -> None:
    r = _in_full()
    out = r.tick(replace(CLEAR, lead_retracted=True))
    assert out.state is AebState.PARTIAL_RELEASE and out.mode is AebMode.RELEASE
    assert out.reason == "lead_retracted" and 0.0 < out.pressure_req_mpa <= FULL_MPA
    release_s = ControllerParams().algorithm.release_time_s
    pressures = [r.tick(CLEAR).pressure_req_mpa for _ in range(round(release_s / 0.002) + 5)]
    assert all(b <= a for a, b in pairwise(pressures))  # a ramp down
    assert r.outputs[-1].state is AebState.STANDBY and pressures[-1] == 0.0


def test_a_retraction_onto_an_emergency_keeps_full() -> None:
    """The track the ghost displaced is itself an emergency: FULL goes on."""
    r = _in_full()
    out = r.tick(replace(EMERG, lead_retracted=True))
    assert out.state is AebState.FULL and out.pressure_req_mpa == FULL_MPA


def test_a_vanished_new_lead_ends_full_through_the_release() -> None:
    """No lead and retracted (it vanished within the window): the release, not the step."""
    r = _in_full()
    out = r.tick(replace(NO_LEAD, lead_retracted=True))
    assert out.state is AebState.PARTIAL_RELEASE and out.pressure_req_mpa > 0.0
    plain = _in_full().tick(NO_LEAD)  # the paper's: a lead lost ends FULL with a step
    assert plain.state is AebState.STANDBY and plain.pressure_req_mpa == 0.0


def _after_full_exit(ticks_in_full: int = 200) -> Runner:
    """FULL long enough for the brakes to build its pressure, then its exit (opening)."""
    r = Runner()
    r.run(CLEAR, 10)
    assert r.run(EMERG, ticks_in_full).state is AebState.FULL
    assert r.tick(OPENING).state is AebState.STANDBY
    return r


def test_standby_after_full_records_the_pressure_the_brakes_still_have() -> None:
    """FULL's exit is a step to 0 (the paper's); the desired actual pressure a next plan
    starts from is the hydraulics' first-order decay from FULL's pressure, not 0
    (docs/algorithm.md 10.7)."""
    tau_s = ControllerParams().algorithm.hydraulic_time_constant_s
    r = _after_full_exit()
    p_exit = r.state.pressure_1_mpa
    assert 0.5 * FULL_MPA < p_exit < FULL_MPA
    out = r.run(OPENING, 20)
    assert out.pressure_req_mpa == 0.0
    expected = p_exit * math.exp(-20 * 0.002 / tau_s)
    assert r.state.pressure_1_mpa == pytest.approx(expected, rel=1e-9)
    assert r.run(OPENING, 500).state is AebState.STANDBY and r.state.pressure_1_mpa == 0.0


def test_a_plan_after_full_starts_from_the_brakes_pressure_not_from_full() -> None:
    """A lead braking harder than the ego while the ego is just slower (TTC* under
    ttc_brake through the relative acceleration): a plan, continuous with the decaying
    pressure, not one from FULL's 12 MPa."""
    r = _after_full_exit()
    r.run(OPENING, 10)
    p_now = r.state.pressure_1_mpa
    out = r.tick(mk(0.2, gap=17.0, rel_a=-3.0))
    assert out.state is AebState.PARTIAL_RECOVERY
    assert out.pressure_req_mpa <= p_now < 0.9 * FULL_MPA


def test_a_plan_needing_more_than_partial_braking_goes_full_only_while_closing() -> None:
    """The partial_max rule's FULL (docs/algorithm.md 10.3) where FULL's own exit rule does
    not hold at once: closing. Just opening, the plan brakes (no FULL of one cycle)."""
    closing = _after_full_exit()
    out = closing.tick(mk(-0.2, gap=17.0, rel_a=-3.0))
    assert out.state is AebState.FULL and out.reason == "recovery>partial_max"
    opening = _after_full_exit()
    states = {opening.tick(mk(0.2, gap=17.0, rel_a=-3.0)).state for _ in range(100)}
    assert states == {AebState.PARTIAL_RECOVERY}


def test_the_seed_profile_keeps_a_zero_pressure_after_full() -> None:
    """profile = "paper" (no rate-continuous plans): STANDBY's desired pressure is 0."""
    seed = replace(PARAMS, estimator=replace(PARAMS.estimator, rate_continuous_plans=False))
    r = Runner(seed)
    r.run(CLEAR, 10)
    r.run(EMERG, 200)
    r.tick(OPENING)
    assert r.state.pressure_1_mpa == 0.0
