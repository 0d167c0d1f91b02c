"""FULL's exit (docs/algorithm.md 5.1): the paper's for a confirmed lead, at once through the
release for a lead the consistency rule retracted (``Inputs.lead_retracted``)."""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

from aebd.core.params import ControllerParams
from aebd.icd import AebMode, AebState
from tests.core.machine_helpers import CLEAR, EMERG, NO_LEAD, Runner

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
