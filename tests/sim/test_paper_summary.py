"""tools/paper_summary.py: the main job's one page, from the reports it finds."""

from __future__ import annotations

import json
from pathlib import Path

from tools.paper_summary import main, summary


def _write(path: Path, **rep: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rep), encoding="utf-8")


def test_both_configurations_and_the_acceptance(tmp_path: Path) -> None:
    _write(
        tmp_path / "paper_full.json",
        partial_first_pressure_s=0.004,
        first_full_s=1.042,
        collision=False,
        full_release_s=2.408,
        gap_lost_full_m=2.098,
        brake_cmd_sha256="aa",
    )
    _write(
        tmp_path / "paper" / "paper_full.json",
        partial_first_pressure_s=None,
        collision=False,
        first_full_s=1.04,
    )
    page = summary(tmp_path)
    row = next(
        r for r in page.splitlines() if "partial start to first pressure" in r and "paper_full" in r
    )
    assert "| 0.004 | - | `partial_first_pressure_s` |" in row
    # the line: no later than the seed's own run (1.04 s), so 2 ms late is not met
    assert (
        "FULL no later than the seed's (<= the seed's 1.04) | `first_full_s` | 1.042 | NO |" in page
    )
    assert "| `full_release_s` | 2.408 | yes |" in page
    assert "| `peak_jerk_mps3` | - | NO |" in page  # paper_partial not run: not met
    assert (
        "paper_partial | partial braking starts (state PARTIAL_RECOVERY) | ~2.5 s | not run" in page
    )


def test_no_reports_is_a_one_line_error(tmp_path: Path) -> None:
    assert main([str(tmp_path)]) == 2
