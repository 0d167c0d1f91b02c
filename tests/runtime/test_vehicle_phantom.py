"""Phantom braking on a car's buses (issue 23), in lockstep in process: one corrupted radar
sample (a Toyota track slot, a Kona SCC11), checksum and counter right, commands nothing;
a consistent ghost over three samples is FULL, ended at once through the release when the
next sample puts the lead back. The same rule as the ICD bus's (tests/runtime/
test_phantom_braking.py), called from the car's input path."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from aebd.config import parse_config
from aebd.icd import AebState
from tests.runtime.vehicle_bench import Answer, CarBench

PROFILES = ["toyota_rav4_2017", "hyundai_kona_ev_2019"]


@pytest.fixture(params=PROFILES)
def bench(request: pytest.FixtureRequest) -> Iterator[CarBench]:
    b = CarBench(request.param)
    yield b
    b.close()


def _radar_period_ticks(b: CarBench) -> int:
    tracks = b.profile.radar_tracks
    name = tracks.message_names()[0] if tracks is not None else None
    if name is None:
        spec = b.profile.inputs["lead_gap_m"]
        assert spec.message is not None
        name = spec.message
    return b._periods[name]


def _to_next_sample(b: CarBench, period: int) -> list[Answer]:
    """Ticks until the next one sends the radar's frame(s)."""
    out = []
    while b.tick % period:
        out.append(b.step())
    return out


def _samples(b: CarBench, period: int, values: list[tuple[float, float]]) -> list[Answer]:
    """One radar sample per (gap, rel speed), each its whole period; then the real lead."""
    w = b.world
    real = (w.lead_gap_m, w.lead_rel_speed_mps)
    out = _to_next_sample(b, period)
    for gap, rel_v in values:
        w.lead_gap_m, w.lead_rel_speed_mps = gap, rel_v
        out += [b.step() for _ in range(period)]
    w.lead_gap_m, w.lead_rel_speed_mps = real
    return out


def _states(answers: list[Answer]) -> list[AebState]:
    return [AebState(a.status.state) for a in answers if a.status is not None]


def test_one_corrupted_radar_sample_commands_nothing(bench: CarBench) -> None:
    period = _radar_period_ticks(bench)
    settle = bench.run(1.0)
    assert _states(settle)[-1] is AebState.STANDBY
    answers = _samples(bench, period, [(2.0, -20.0)])  # the glitch, one sample
    answers += bench.run(1.0)
    assert set(_states(answers)) == {AebState.STANDBY}
    assert not any(c.active for a in answers for c in a.commands)
    assert bench.cycle.last_inputs is not None and bench.cycle.last_inputs.gap_m > 50.0


def test_full_on_a_consistent_ghost_ends_at_once_through_the_release(bench: CarBench) -> None:
    """Three consistent ghost samples (10 m closing at 15 m/s): FULL (a confirmed threat,
    which the rule cannot tell from a real one); the next sample is the real lead at 60 m
    again: FULL ends within that sample's first cycles, through the release."""
    period = _radar_period_ticks(bench)
    bench.run(1.0)
    dt = period * 0.002
    ghost = [(10.0 - 15.0 * dt * i, -15.0) for i in range(3)]
    answers = _samples(bench, period, ghost)
    full = [a.tick for a in answers if a.status is not None and a.status.state == AebState.FULL]
    assert full, _states(answers)
    after = bench.run(2.5)
    states = _states(after)
    assert AebState.FULL not in states[1:], states[:5]  # at most the tick of the switch
    assert states[1] is AebState.PARTIAL_RELEASE and states[-1] is AebState.STANDBY, states


@pytest.mark.parametrize("car", PROFILES)
def test_without_the_rule_the_same_samples_brake(car: str) -> None:
    """The contrast: with ``[lead_consistency] enabled = false`` the one sample commands FULL;
    with ``retract_window_s = 0`` (no retraction) FULL on the ghost lasts far longer."""
    off = CarBench(car, parse_config({"lead_consistency": {"enabled": False}}))
    try:
        off.run(1.0)
        answers = _samples(off, _radar_period_ticks(off), [(2.0, -20.0)]) + off.run(1.0)
        assert AebState.FULL in _states(answers)
    finally:
        off.close()
    held = CarBench(car, parse_config({"lead_consistency": {"retract_window_s": 0.0}}))
    try:
        period = _radar_period_ticks(held)
        held.run(1.0)
        dt = period * 0.002
        answers = _samples(held, period, [(10.0 - 15.0 * dt * i, -15.0) for i in range(3)])
        states = _states(answers + held.run(2.5))
        assert states.count(AebState.FULL) >= 10  # 0.2 s and more (status every 20 ms)
    finally:
        held.close()
