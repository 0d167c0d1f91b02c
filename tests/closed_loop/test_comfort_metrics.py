"""The comfort figures of every report (issue 15): pressure-rate reversals with a dead band,
the command's peak rate outside FULL; and that they are in the report and the sweep table."""

from __future__ import annotations

import numpy as np
import pytest

from hil_sim.report import (
    FULL,
    RATE_WINDOW_TICKS,
    peak_partial_pressure_rate_mpaps,
    pressure_rate_reversals,
)
from hil_sim.tables import sweep_table
from tests.closed_loop.harness import run_in_process


@pytest.mark.parametrize(
    ("trace", "expected"),
    [
        ([], 0),
        ([0.0, 0.0, 0.0], 0),
        ([0.0, 0.5, 1.0, 0.5, 0.0], 1),  # one braking: up, then released
        ([0.0, 1.0, 0.5, 1.0, 0.0], 3),  # up, down, up, down
        ([0.0, 1.0, 0.99, 1.0, 0.995, 0.0], 1),  # wiggles inside the 0.02 MPa band
        ([1.0, 0.0, 1.0], 1),
    ],
)
def test_reversals_count_turning_points_beyond_the_band(trace: list[float], expected: int) -> None:
    assert pressure_rate_reversals(np.array(trace)) == expected


def test_peak_rate_ignores_full_steps_and_sees_partial_ramps() -> None:
    n = 400
    p = np.zeros(n)
    p[50:150] = np.linspace(0.0, 1.0, 100)  # 1 MPa in 0.2 s: 5 MPa/s
    p[150:250] = 1.0
    p[250:300] = 12.0  # a FULL step
    mode = np.zeros(n, dtype=int)
    mode[250:300] = FULL
    rate = peak_partial_pressure_rate_mpaps(p, mode)
    assert rate == pytest.approx(1.0 / 99 / 0.002, rel=0.02)
    assert peak_partial_pressure_rate_mpaps(p, np.zeros(n, dtype=int)) > 100.0  # sees FULL
    assert RATE_WINDOW_TICKS == 25  # 50 ms


@pytest.mark.slow
def test_comfort_keys_in_the_report_and_the_sweep_table() -> None:
    rep = run_in_process("paper_partial").report
    for key in ("peak_jerk_mps3", "rms_jerk_mps3", "peak_decel_mps2"):
        assert rep[key] is not None
    # clean paper_partial: two brakings, each up and released (3 turns); with the paper
    # profile (the seed), one more plan and two more turns inside the first
    assert rep["pressure_rate_reversals"] == 3
    paper = run_in_process("paper_partial", {"algorithm": {"profile": "paper"}}).report
    assert paper["pressure_rate_reversals"] == 5
    assert 0.0 < rep["peak_partial_pressure_rate_mpaps"] < 5.0
    table = sweep_table([rep], markdown=True)
    assert "dP/dt reversals" in table and "peak partial dP/dt" in table
