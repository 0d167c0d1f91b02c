"""Fuzz the car path (issue 23): seeded invalid frames against aebd on the Toyota and Kona
profiles, in lockstep in process (tests/runtime/vehicle_bench.py).

The genuine traffic is a steady following (60 m, same speed: no threat), so any brake
command is caused by frames a consistent world could not produce. Per car and seed: 3 s of
bus time in which one genuine frame in five is preceded by an invalid frame of
:mod:`hil_sim.hostile_vehicle` aimed at its message (checksum-valid garbage in the radar's
track or SCC11 frames, truncated frames, counter jumps), plus foreign ids at 2,000/s on
every channel; then clean traffic. Asserted: no brake command at any tick, every tick
answered, the garbage reached the lead-consistency rule, and STANDBY without fault flags
within a second after the campaign; and with the rule off the same garbage brakes. Bounded
(a few seconds per case); the long campaign is ``bench/bench_fuzz.py --vehicle``.
"""

from __future__ import annotations

import pytest

from aebd.config import parse_config
from aebd.icd import AebState
from tests.fuzz.vehicle_campaign import Campaign

CARS = ["toyota_rav4_2017", "hyundai_kona_ev_2019"]
CAMPAIGN_S = 3.0
RECOVERY_TICKS = 500  # 1 s


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("car", CARS)
def test_invalid_frames_on_the_car_path_never_brake(car: str, seed: int) -> None:
    c = Campaign(car, seed)
    try:
        c.run(0.5, on=False)
        out = c.bench.cycle.last_outputs
        assert out is not None and out.state is AebState.STANDBY
        c.run(CAMPAIGN_S, on=True)
        ticks = round((0.5 + CAMPAIGN_S) / 0.002)
        assert c.answered == ticks and c.brakes == 0
        made = c.node.made
        assert min(made.values()) >= 10, made
        # the garbage reached the lead's path: samples the rule did not take, or scans in
        # which the lead's slot carried garbage out of the corridor (no lead: no braking)
        assert c.rejected() + c.lead_lost > 0
        for k in range(RECOVERY_TICKS):  # noqa: B007 (k: how long it took)
            c.run(0.002, on=False)
            out = c.bench.cycle.last_outputs
            if out is not None and out.state is AebState.STANDBY and c.bench.cycle.fault_flags == 0:
                break
        assert k < RECOVERY_TICKS - 1 and c.brakes == 0, f"{c.bench.cycle.fault_flags:#x}"
    finally:
        c.bench.close()


def test_without_the_rule_the_same_garbage_brakes() -> None:
    """The contrast (a test that can fail): ``[lead_consistency] enabled = false`` on the
    Kona, whose SCC11 garbage is the lead as it comes. (On the Toyota the selector's own
    rules, three reports in the corridor, already keep random track garbage out: 0 brake
    commands in 8 s with the rule off; the targeted tests there are
    tests/tracks/test_rav4_perturbed.py.)"""
    c = Campaign("hyundai_kona_ev_2019", 1, parse_config({"lead_consistency": {"enabled": False}}))
    try:
        c.run(0.5, on=False)
        c.run(CAMPAIGN_S, on=True)
        assert c.brakes > 0
    finally:
        c.bench.close()
