"""The closed loop: the driver model reproduces the human's run when aebd does nothing, and
aebd's braking acts on the plant (more room, speed lost, no collision); the comfort row and
the set's totals; the command line's closed loop end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from hil_sim.cli import main
from hil_sim.naturalistic.comfort import comfort_row, comfort_totals
from hil_sim.naturalistic.loop import run_loop
from hil_sim.naturalistic.synth import synthesize, write_episode

SEED = {"activation": {"enabled": False}}
QUIET = {"algorithm": {"ttc_brake_s": 0.02, "ttc_emerg_s": 0.01, "ttc_fcw_s": 0.03}}


@pytest.fixture(scope="module")
def rows() -> tuple[dict[str, object], dict[str, object]]:
    ep = synthesize("cut_out")
    quiet = comfort_row(ep, run_loop(ep, QUIET, "icd", closed=True))
    braked = comfort_row(ep, run_loop(ep, SEED, "icd", closed=True))
    return quiet, braked


def test_driver_model_reproduces_the_human(rows: tuple[dict[str, float], ...]) -> None:
    quiet, _ = rows
    assert quiet["aeb_braking_s"] == 0.0 and not quiet["collision"]
    assert quiet["max_speed_loss_mps"] < 0.5
    assert abs(quiet["min_gap_m"] - quiet["human_min_gap_m"]) < 0.6
    assert abs(quiet["peak_decel_mps2"] - quiet["human_peak_decel_mps2"]) < 0.5
    assert abs(quiet["peak_jerk_mps3"] - quiet["human_peak_jerk_mps3"]) < 1.5


def test_aebd_braking_acts_on_the_plant(rows: tuple[dict[str, float], ...]) -> None:
    quiet, braked = rows
    assert braked["aeb_braking_s"] > 1.0 and not braked["collision"]
    assert braked["min_gap_m"] > braked["human_min_gap_m"] + 0.2  # braked earlier than the human
    # the speed it cost is distance, never caught up: it stops further back
    assert braked["gap_added_at_end_m"] > quiet["gap_added_at_end_m"]
    assert braked["max_speed_loss_mps"] > quiet["max_speed_loss_mps"]
    assert math.isfinite(braked["braking_peak_jerk_mps3"])
    assert math.isnan(quiet["braking_peak_jerk_mps3"])  # no braking: no braking window


def test_totals(rows: tuple[dict[str, float], ...]) -> None:
    quiet, braked = rows
    hit = dict(braked, collision=True)
    t = comfort_totals([quiet, braked, hit])
    assert (t["episodes"], t["collisions"], t["episodes_braked"]) == (3, 1, 2)
    assert t["min_gap_m"] == min(quiet["min_gap_m"], braked["min_gap_m"])
    assert t["braking_peak_decel_mps2_max"] == braked["braking_peak_decel_mps2"]
    assert t["peak_jerk_mps3_max"] == max(quiet["peak_jerk_mps3"], braked["peak_jerk_mps3"])


def test_cli_closed_loop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "set"
    folder.mkdir()
    write_episode(folder / "e1.csv", synthesize("cut_out"))
    out = tmp_path / "out"
    args = ["naturalistic", "run", str(folder), "--out", str(out), "--workers", "0"]
    code = main([*args, "--loop", "closed", "--set", "activation.enabled=false"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "closed loop: 1 episodes, 0 collisions, aebd braked in 1" in text
    assert "| peak jerk, m/s^3 (aebd brakings) |" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["loop"] == "closed" and summary["comfort"]["collisions"] == 0
    (row,) = pq.read_table(out / "comfort.parquet").to_pylist()
    assert row["episode"] == "e1" and row["aeb_braking_s"] > 1.0
    page = (out / "report.html").read_text()
    assert "Closed loop against the human" in page and "human_braking_peak_jerk_mps3" in page


def test_closed_loop_on_a_car() -> None:
    """The Toyota's track path brakes the plant too (the car's mass, its command's decel)."""
    ep = synthesize("cut_out")
    row = comfort_row(ep, run_loop(ep, SEED, "toyota", closed=True))
    assert row["aeb_braking_s"] > 1.0 and not row["collision"]
    assert row["max_speed_loss_mps"] > 0.3
