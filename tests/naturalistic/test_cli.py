"""``hil_sim naturalistic``: one synthetic episode end to end in this process, and its
one-line usage errors."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from hil_sim.cli import main
from hil_sim.cli.naturalistic_cmd import apply_setting
from hil_sim.naturalistic.synth import synthesize, write_episode


def test_run_writes_tables_and_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "set"
    (folder / "pairs").mkdir(parents=True)
    write_episode(folder / "pairs" / "e1.csv.gz", synthesize("cut_out"))
    out = tmp_path / "out"
    seed = ["--set", "activation.enabled=false"]  # the seed's activation: FULL comes
    code = main(["naturalistic", "run", str(folder), "--out", str(out), "--workers", "0", *seed])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "| FULL | 1 |" in text and "x real time per CPU" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 1 and summary["full"] == 1 and summary["full_agreed"] == 1
    assert summary["braking_share"] > 0.05
    events = pq.read_table(out / "events.parquet").to_pylist()
    assert {e["kind"] for e in events} >= {"FCW", "PARTIAL", "FULL"}
    rows = pq.read_table(out / "episodes.parquet").to_pylist()
    assert [r["episode"] for r in rows] == ["e1"] and rows[0]["n_full"] == 1
    page = (out / "report.html").read_text()
    assert "Worst" in page and page.count("<img src='data:image/png;base64,") == 2  # 2 brakings


def test_settings_reach_the_controller(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A setting that makes AEB never brake (every TTC* threshold near 0) silences the set."""
    folder = tmp_path / "set"
    folder.mkdir()
    write_episode(folder / "e1.csv", synthesize("cut_out"))
    out = tmp_path / "out"
    args = ["naturalistic", "run", str(folder), "--out", str(out), "--workers", "0", "--no-report"]
    sets = ["algorithm.ttc_brake_s=0.02", "algorithm.ttc_emerg_s=0.01", "algorithm.ttc_fcw_s=0.03"]
    assert main([*args, *(x for s in sets for x in ("--set", s))]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["fcw"], summary["partial"], summary["full"], summary["braking_s"]) == (
        0,
        0,
        0,
        0,
    )
    assert not (out / "report.html").exists()
    capsys.readouterr()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "algorithm.ttc_brake_s=-1"], "ttc_brake_s"),
        (["--set", "nokey"], "expected SECTION.KEY=VALUE"),
        (["--campaign", "no_such_campaign"], "cannot read the campaign"),
        (["--profile", "trabant"], "profile 'trabant': unknown"),
        (["--every", "0"], "--every 0: must be at least 1"),
        (["--profile", "toyota", "--set", "algorithm.ttc_brake_s=-1"], "ttc_brake_s"),
    ],
)
def test_usage_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    code = main(["naturalistic", "run", str(tmp_path), "--workers", "0", *args])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_empty_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["naturalistic", "run", str(tmp_path), "--workers", "0", "--out", str(tmp_path / "o")]
    )
    assert code == 2 and "no episodes" in capsys.readouterr().err


def test_apply_setting() -> None:
    doc: dict[str, object] = {"algorithm": {"ttc_brake_s": 5.0}}
    apply_setting(doc, "algorithm.ttc_emerg_s=1.5")
    apply_setting(doc, "activation.enabled=false")
    apply_setting(doc, "algorithm.pressure_profile=step")
    assert doc == {
        "algorithm": {"ttc_brake_s": 5.0, "ttc_emerg_s": 1.5, "pressure_profile": "step"},
        "activation": {"enabled": False},
    }
