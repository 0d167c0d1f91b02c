"""The FULL-exit rule on the ICD bus (issue 23, docs/algorithm.md 5.1): a ghost RADAR_LEAD
track consistent over ``confirm_samples`` frames is a confirmed threat (FULL); the next
frame puts the real lead back where it was, and FULL ends at once through the release. On
the bus clock, in process (virtual bus), tick by tick; the same rule as the car path's
(tests/runtime/test_vehicle_phantom.py)."""

from __future__ import annotations

from itertools import pairwise

from aebd.config import AebdConfig, parse_config
from aebd.icd import AebMode
from tests.runtime.runtime_harness import Bench, lead


def _ghost_then_back(config: AebdConfig) -> list[tuple[int, float]]:
    """(mode, pressure) of every command from the ghost's first frame on: three frames of
    a ghost at 8 m closing at 15 m/s, then 1 s of the real lead (45 m, closing at 3 m/s)."""
    with Bench(config) as b:
        gap = 45.0
        for _ in range(100):
            gap -= 3.0 * 0.002
            b.sensors.radar = lead(gap, -3.0)
            assert all(not c.brake_req_active for c in b.tick().cmds)
        cmds: list[tuple[int, float]] = []
        for i in range(3):
            b.sensors.radar = lead(8.0 - 15.0 * 0.002 * i, -15.0)
            cmds += [(c.mode, c.pressure_req_mpa) for c in b.tick().cmds]
        for _ in range(500):
            gap -= 3.0 * 0.002
            b.sensors.radar = lead(gap, -3.0)
            cmds += [(c.mode, c.pressure_req_mpa) for c in b.tick().cmds]
        return cmds


def test_full_on_a_consistent_ghost_ends_at_once_through_the_release() -> None:
    cmds = _ghost_then_back(AebdConfig())
    modes = [m for m, _ in cmds]
    first = modes.index(AebMode.FULL)
    assert first == 2  # the third ghost frame: confirmed
    assert modes[first + 1] == AebMode.RELEASE  # the real lead back: retracted at once
    assert AebMode.FULL not in modes[first + 1 :]
    pressures = [p for _, p in cmds[first + 1 :]]
    # the release from FULL's 12 MPa (a FULL of one cycle: not extrapolated beyond it)
    assert 0.0 < pressures[0] <= 12.0 and max(pressures) <= 12.0
    assert all(b <= a + 1e-9 for a, b in pairwise(pressures))


def test_without_the_retraction_full_holds_on_the_ghost() -> None:
    """``retract_window_s = 0``: the real lead is only a candidate; FULL holds on the ghost's
    held sample until it is too old (``max_sample_gap_s``), far longer than one frame."""
    cmds = _ghost_then_back(parse_config({"lead_consistency": {"retract_window_s": 0.0}}))
    full = [i for i, (m, _) in enumerate(cmds) if m == AebMode.FULL]
    assert len(full) > 10
