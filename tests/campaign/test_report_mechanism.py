"""The campaign report's section on partial braking's mechanism (issue 26), from rows."""

from __future__ import annotations

from typing import Any

from hil_sim.campaign.report import _mechanism_section


def _row(first: float | None, full: float | None, at_full: float | None, share: float) -> Any:
    return {
        "status": "ok",
        "time_in_state_s__PARTIAL_RECOVERY": 0.5,
        "partial_first_pressure_s": first,
        "first_full_s": full,
        "pressure_at_full_mpa": at_full,
        "partial_pressure_share": share,
    }


def test_the_section_counts_partial_braking_that_never_pressed() -> None:
    rows = [
        _row(0.004, 1.04, 0.39, 0.76),
        _row(None, 1.04, 0.0, 0.66),  # the seed's paper_full: nothing before FULL
        _row(0.35, None, None, 0.86),
        {"status": "ok", "time_in_state_s__PARTIAL_RECOVERY": 0.0},  # never braked
    ]
    html = _mechanism_section(rows)
    assert 'runs with partial braking</td><td class="">3<' in html
    assert "1 of 2" in html  # of the two going FULL, one never pressed before
    assert "0.177 / 0.35" in html  # median / max of 0.004 and 0.35
    assert "0.195 / 0.39" in html
    assert _mechanism_section([rows[-1]]) == ""
