"""Issue 26's acceptance on the paper's two scenarios in the default configuration (exact
ICD radar, in process): partial braking that brakes, and comfort, measured on the mechanism.

- paper_full: nonzero pressure within 0.1 s of PARTIAL_RECOVERY, the brake pressure rising
  until FULL, FULL at the end of the first plan at the latest, no collision, full braking
  released and gap lost within 0.5 s / 1.0 m of the paper's 2.31 s / 2.4 m.
- paper_partial: peak jerk (10 Hz low-pass, the report's) at most 2.5 m/s^3, no FULL,
  partial braking within 0.2 s of the paper's 2.5 s.

The seed's behaviour on the same scenarios (``profile = "paper"``) fails the first and the
jerk (the can-fail half of each test).
"""

from __future__ import annotations

import functools
from itertools import pairwise

import numpy as np
import pytest

from aebd.icd import AebMode
from hil_sim.report import arrays
from hil_sim.session import RunResult
from tests.closed_loop.harness import describe, run_in_process

PAPER_FULL_RELEASE_S = 2.31
PAPER_GAP_LOST_M = 2.4
PAPER_PARTIAL_START_S = 2.5
#: the seed's FULL in paper_full (TTC* < 2 s on the cycle of 1.038 s, in effect from 1.040 s)
#: and one control cycle: the first plan (0.540 s) ends at 1.040 s, where the next one asks
#: for more than partial braking (docs/algorithm.md 10.3's FULL rule)
SEED_FULL_S = 1.04
CYCLE_S = 0.002

pytestmark = pytest.mark.slow


@functools.cache
def run(name: str, profile: str = "default") -> RunResult:
    return run_in_process(name, {"algorithm": {"profile": profile}})


def _partial_braking_brakes(res: RunResult) -> tuple[bool, str]:
    rep = res.report
    first = rep["partial_first_pressure_s"]
    if first is None or first > 0.1:
        return False, f"first partial pressure {first} s after PARTIAL_RECOVERY"
    a = arrays(res.sim.trace)
    t, p_act = a["t_s"], a["pressure_mpa"]
    start = rep["first_partial_s"] + first
    window = (t >= start) & (t < rep["first_full_s"])
    cmd = a["pressure_cmd_mpa"][window]
    if not (cmd > 0.0).all():
        return False, "the partial command drops to zero before FULL"
    # rising: never below its running maximum by more than half the command's 0.01 MPa
    # resolution on the bus (the quantised command wiggles the actual pressure by 0.1 kPa),
    # and at FULL well above where it started
    p = p_act[window]
    sag = float((np.maximum.accumulate(p) - p).max())
    if sag > 0.005:
        return False, f"the brake pressure falls by {sag:.4f} MPa before FULL"
    if not p[-1] > p[0] + 0.2:
        return False, f"the brake pressure goes from {p[0]:.3f} to {p[-1]:.3f} MPa only"
    return True, ""


def test_paper_full_partial_braking_brakes_until_full() -> None:
    res = run("paper_full")
    rep = res.report
    ok, why = _partial_braking_brakes(res)
    assert ok, why + "\n" + describe(res)
    assert rep["pressure_at_full_mpa"] > 0.2  # what partial braking built when FULL came
    # over the whole run (the recoveries after FULL included) more of PARTIAL_RECOVERY
    # presses than the seed's (0.76 against 0.67 when written)
    assert (
        rep["partial_pressure_share"] > run("paper_full", "paper").report["partial_pressure_share"]
    )
    assert not rep["collision"]
    assert rep["first_full_s"] <= SEED_FULL_S + CYCLE_S + 1e-9
    assert abs(rep["full_release_s"] - PAPER_FULL_RELEASE_S) <= 0.5
    assert abs(rep["gap_lost_full_m"] - PAPER_GAP_LOST_M) <= 1.0
    # the zone sequence starts as the paper's: partial braking, then FULL
    modes = [m for _, m in rep["state_sequence"][:3]]
    assert modes == ["STANDBY", "PARTIAL_RECOVERY", "FULL"]


def test_paper_full_seed_commands_nothing_in_partial_braking() -> None:
    """The seed (``profile = "paper"``): PARTIAL_RECOVERY from 0.54 s with no pressure until
    FULL, the figure the issue reports."""
    res = run("paper_full", "paper")
    ok, why = _partial_braking_brakes(res)
    assert not ok and res.report["partial_first_pressure_s"] is None, why
    assert res.report["pressure_at_full_mpa"] == 0.0


def test_paper_partial_is_comfortable() -> None:
    rep = run("paper_partial").report
    assert rep["peak_jerk_mps3"] <= 2.5
    assert rep["first_full_s"] is None
    assert abs(rep["first_partial_s"] - PAPER_PARTIAL_START_S) <= 0.2
    seed = run("paper_partial", "paper").report
    assert seed["peak_jerk_mps3"] > 5.0  # the 5.49


def test_full_starts_from_the_plan_that_asks_more_than_partial_braking() -> None:
    """Where paper_full's FULL comes from: the first plan runs its 0.5 s (the paper's rule),
    and the next one asks for more than ``partial_max_decel_mps2``."""
    res = run("paper_full")
    a = arrays(res.sim.trace)
    t, mode = a["t_s"], a["mode"].astype(int)
    recovery = np.flatnonzero(mode == int(AebMode.RECOVERY))
    full = np.flatnonzero(mode == int(AebMode.FULL))
    assert recovery.size and full.size
    partial_s = float(t[full[0]] - t[recovery[0]])
    assert partial_s == pytest.approx(0.5, abs=CYCLE_S + 1e-9)


def _full_runs_s(res: RunResult) -> list[tuple[float, float]]:
    """(start, duration) of every run of FULL commands in the trace."""
    a = arrays(res.sim.trace)
    t, full = a["t_s"], a["mode"].astype(int) == int(AebMode.FULL)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], full.astype(int), [0]))))
    return [(float(t[i]), float(t[j - 1] - t[i]) + CYCLE_S) for i, j in pairwise(edges[:])][::2]


def test_paper_full_brakes_partially_after_full_no_flicker() -> None:
    """After the first FULL's release (the relative speed positive) the lead is still at
    -7 m/s^2: partial braking, as the seed did, not FULL pulses of one cycle nor plans that
    start from FULL's 12 MPa while the brakes hold a quarter of it (docs/algorithm.md 10.7)."""
    res = run("paper_full")
    runs = _full_runs_s(res)
    assert len(runs) == 1 and runs[0][1] > 1.0, runs
    a = arrays(res.sim.trace)
    mode = a["mode"].astype(int)
    starts = np.flatnonzero(
        (mode == int(AebMode.RECOVERY)) & (np.roll(mode, 1) != int(AebMode.RECOVERY))
    )
    after = starts[a["t_s"][starts] > runs[0][0]]
    assert after.size  # the recoveries after FULL
    # a plan's first command never above the pressure the brakes have (rate-continuous)
    assert (a["pressure_cmd_mpa"][after] <= a["pressure_mpa"][after] + 0.05).all()
    # and they brake: at least the seed's peak after FULL
    seed_res = run("paper_full", "paper")
    seed_runs = _full_runs_s(seed_res)
    assert len(seed_runs) == 1  # the seed's one FULL
    seed = arrays(seed_res.sim.trace)
    late = a["t_s"] > sum(runs[0])
    seed_late = seed["t_s"] > sum(seed_runs[0])
    assert a["pressure_cmd_mpa"][late].max() >= seed["pressure_cmd_mpa"][seed_late].max()
