"""Issue 15 in closed loop (in process): the paper's and the hard-braking scenarios under
seeded radar noise, low rates and latency, with the lead-state estimator in the loop.

The scenario files (``noisy_*``) set the radar and tell aebd's estimator the 1x noise
figures, the rate and the latency. Acceptance (issue 15), against each scenario's clean run:

- partial: no FULL, partial braking within 0.2 s of the clean run's; peak jerk <= 2.5 m/s^3
  at the 1x noise, <= 5 at twice the noise. What makes the 2.5 (docs/algorithm.md 10.4), each
  shown to be needed: the drive-torque feed-forward (without it the driver lifting off adds
  to the first plan's cubic) and the partial-braking jerk budget (without it the plan after
  a lead's braking ramp catches up at more than 2.5).
- full and hard-close at 20 Hz, 50 ms late: no collision, FULL no later than 50 ms after the
  clean run's FULL plus the latency.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from hil_sim.report import arrays, jerk_mps3
from hil_sim.scenario import load_scenario
from hil_sim.session import RunResult
from tests.closed_loop.harness import describe, run_in_process

pytestmark = pytest.mark.slow


@functools.cache
def clean(name: str) -> RunResult:
    return run_in_process(name)


@functools.cache
def noisy(name: str, scale: float = 1.0) -> RunResult:
    sc = load_scenario(name)
    if scale != 1.0:
        r = sc.radar
        sc = replace(
            sc,
            radar=replace(
                r,
                noise_gap_m=r.noise_gap_m * scale,
                noise_rel_speed_mps=r.noise_rel_speed_mps * scale,
                noise_rel_accel_mps2=r.noise_rel_accel_mps2 * scale,
            ),
        )
    return run_in_process(sc)


def test_noisy_partial_no_full_and_starts_with_the_clean_run() -> None:
    res, ref = noisy("noisy_partial"), clean("paper_partial")
    rep = res.report
    assert rep["first_full_s"] is None and not rep["collision"], describe(res)
    assert abs(rep["first_partial_s"] - ref.report["first_partial_s"]) <= 0.2, describe(res)


def test_noisy_partial_peak_jerk() -> None:
    rep1 = noisy("noisy_partial").report
    rep2 = noisy("noisy_partial", 2.0).report
    assert rep1["peak_jerk_mps3"] <= 2.5, describe(noisy("noisy_partial"))
    assert rep2["peak_jerk_mps3"] <= 5.0, describe(noisy("noisy_partial", 2.0))
    assert rep2["first_full_s"] is None


def _first_second_jerk(res: RunResult) -> float:
    """Peak ego jerk (the report's filtered jerk) in the first second of partial braking."""
    a = arrays(res.sim.trace)
    t0 = res.report["first_partial_s"]
    window = (a["t_s"] >= t0) & (a["t_s"] < t0 + 1.0)
    return float(np.abs(jerk_mps3(a["ego_accel_mps2"]))[window].max())


def test_the_drive_torque_feedforward_keeps_the_lift_off_out_of_the_first_plan() -> None:
    """The simulated driver lifts off over 0.3 s as partial braking starts (0.33 m/s^2, about
    1.1-1.3 m/s^3 on its own). Fed forward, the brake gives back what the drive torque loses
    and the first second stays below the budget; held at t0 (the paper's), the lift-off adds
    to the cubic (can fail)."""
    budget = 2.5
    fed = _first_second_jerk(noisy("noisy_partial"))
    held = run_in_process("noisy_partial", {"estimator": {"drive_torque_feedforward": False}})
    assert fed < budget < _first_second_jerk(held), (fed, describe(held))


def test_the_jerk_budget_is_what_holds_the_second_braking() -> None:
    """Without the budget the plan after the lead's second braking ramp asks for more than
    2.5 m/s^3 (the held lead acceleration under-predicts the ramp in progress)."""
    off = run_in_process("noisy_partial", {"estimator": {"partial_max_jerk_mps3": 0.0}})
    assert off.report["peak_jerk_mps3"] > 2.5 >= noisy("noisy_partial").report["peak_jerk_mps3"]
    assert off.report["first_full_s"] is None


def test_the_estimator_is_what_makes_it_comfortable() -> None:
    """The same noisy radar on the paper's path (``profile = "paper"``: raw samples, none of
    the comfort shaping of docs/algorithm.md 10.4): jerk above the issue's 5 m/s^3 mark
    (filtered: below)."""
    sc = load_scenario("noisy_partial")
    sc = replace(sc, radar=replace(sc.radar, noise_rel_accel_mps2=0.2, noise_gap_m=0.1))
    raw = run_in_process(sc, {"algorithm": {"profile": "paper"}}).report
    filt = run_in_process(sc).report
    assert raw["peak_jerk_mps3"] > 5.0 > filt["peak_jerk_mps3"]


@pytest.mark.parametrize(
    ("name", "reference", "latency_s"),
    [
        ("noisy_full_20hz", "paper_full", 0.05),
        ("noisy_hard_close_20hz", "lead_brake_hard_close", 0.05),
    ],
)
def test_full_braking_in_time_under_noise_rate_and_latency(
    name: str, reference: str, latency_s: float
) -> None:
    res, ref = noisy(name), clean(reference)
    rep, f0 = res.report, ref.report["first_full_s"]
    assert not rep["collision"], describe(res)
    assert rep["first_full_s"] is not None, describe(res)
    assert rep["first_full_s"] <= f0 + 0.05 + latency_s + 1e-9, describe(res)
