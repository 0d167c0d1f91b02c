"""``aebd replay``: exit statuses 0 / 1 / 2, one-line errors, bad lines with line numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from aebd.cli import main as aebd_main
from aebd.codec import AebDatabase
from aebd.config import load_config
from aebd.runtime.inputs import EXACT_ICD_RADAR
from tests.logs.conftest import write_log
from tools.synth_log import SynthScenario, synth_frames


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = aebd_main(["replay", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_match_is_exit_0(capsys: pytest.CaptureFixture[str], synth_log: Path) -> None:
    code, out, err = _run(capsys, str(synth_log), "--compare")
    assert code == 0, err
    assert "MATCH: 3300 output frames identical bit for bit" in out
    assert "clock lockstep, 3000 cycles" in out


def test_changed_config_is_exit_1_naming_tick_and_signal(
    capsys: pytest.CaptureFixture[str], synth_log: Path, tmp_path: Path
) -> None:
    config = tmp_path / "aebd.toml"
    config.write_text("[algorithm]\nttc_brake_s = 4.5\n")
    code, out, _ = _run(capsys, str(synth_log), "--compare", "--config", str(config))
    assert code == 1
    diverged = [line for line in out.splitlines() if line.startswith("DIVERGED:")]
    assert len(diverged) == 1
    assert "first divergence at tick " in diverged[0]
    assert " logged " in diverged[0] and " replayed " in diverged[0]
    assert "mismatches per signal:" in out


def test_ignore_e2e_compares_a_log_that_starts_late(
    capsys: pytest.CaptureFixture[str], db: AebDatabase, tmp_path: Path
) -> None:
    """A log whose recording starts in a quiet stretch: the replayed counters start at 0,
    the logged ones do not. Bit for bit it diverges in COUNTER; --ignore-e2e matches. The
    toy loop's radar is exact and declared so, to both runs: a real radar's estimator
    (the default) would start from another state in the cut log than in the whole run."""
    config = tmp_path / "exact.toml"
    config.write_text("[estimator]\n" + "".join(f"{k} = {v}\n" for k, v in EXACT_ICD_RADAR.items()))
    exact = load_config(config)
    whole = write_log(tmp_path / "whole.log", synth_frames(db, SynthScenario(ticks=3000), exact))
    lines = whole.read_text().splitlines(keepends=True)
    start = next(i for i, x in enumerate(lines) if " 7F0#07000000" in x)  # SIM_TICK 7
    start = next(i for i in range(start, 0, -1) if " 120#" in lines[i])  # its first frame
    late = tmp_path / "late.log"
    late.write_text("".join(lines[start : start + 1000]))
    code, out, _ = _run(capsys, str(late), "--compare", "--config", str(config))
    assert code == 1 and ".COUNTER" in out
    code, out, _ = _run(capsys, str(late), "--compare", "--ignore-e2e", "--config", str(config))
    assert code == 0 and "identical but for CRC and COUNTER" in out, out


def test_without_compare_replays_and_writes_out(
    capsys: pytest.CaptureFixture[str], synth_log: Path, tmp_path: Path
) -> None:
    out_log = tmp_path / "replayed.log"
    code, _, err = _run(capsys, str(synth_log), "--out", str(out_log))
    assert code == 0, err
    assert out_log.read_text().count(" 200#") == 3000


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("", "empty file"),
        ("not a log\nat all\n", "no usable frames in 2 lines (first problem: "),
    ],
)
def test_bad_logs_are_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str | None, message: str
) -> None:
    path = tmp_path / "bad.log"
    if content is not None:
        path.write_text(content)
    code, out, err = _run(capsys, str(path))
    assert code == 2
    assert err.startswith("aebd replay: error: ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err + out


def test_out_write_error_is_one_line(
    capsys: pytest.CaptureFixture[str], synth_log: Path, tmp_path: Path
) -> None:
    code, _, err = _run(capsys, str(synth_log), "--out", str(tmp_path / "no" / "dir.log"))
    assert code == 2 and "cannot open for writing" in err and err.count("\n") == 1
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here to stand for a full disk")
    full = tmp_path / "full.log"
    full.symlink_to("/dev/full")  # a disk that is always full: ENOSPC on write
    code, _, err = _run(capsys, str(synth_log), "--out", str(full))
    assert code == 2 and "write error: No space left on device" in err
    assert err.count("\n") == 1


def test_not_really_gzip_is_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "fake.log.gz"
    path.write_text("(0.000000) can0 120#00\n")
    code, _, err = _run(capsys, str(path))
    assert code == 2 and "no usable frames" in err and "unreadable from here" in err
    assert err.count("\n") == 1


def test_bad_arguments_are_exit_2(
    capsys: pytest.CaptureFixture[str], synth_log: Path, tmp_path: Path
) -> None:
    assert _run(capsys, str(synth_log), "--clock", "sundial")[0] == 2
    bad_config = tmp_path / "bad.toml"
    bad_config.write_text("[algorithm]\nttc_brake_s = 'soon'\n")
    code, _, err = _run(capsys, str(synth_log), "--config", str(bad_config))
    assert code == 2 and "ttc_brake_s" in err
    code, _, err = _run(capsys, str(synth_log), "--dbc", str(tmp_path / "none.dbc"))
    assert code == 2 and "none.dbc" in err
    code, _, err = _run(capsys, str(synth_log), "--out", str(synth_log))
    assert code == 2 and "is the log being replayed" in err


def test_nothing_to_compare_is_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "inputs.log"
    path.write_text("(0.000000) can0 120#4E10C40900000000\n(0.002000) can0 130#42306C86CDB01936\n")
    code, out, err = _run(capsys, str(path), "--compare")
    assert code == 2 and "no AEB_BRAKE_CMD/AEB_STATUS in the log to compare" in err
    assert "clock fixed" in out


def test_wrong_clock_pairs_nothing_and_says_so(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, synth_log: Path
) -> None:
    no_clock = tmp_path / "no_clock.log"
    no_clock.write_text(
        "".join(x for x in synth_log.read_text().splitlines(True) if "7F0#" not in x)
    )
    code, _, err = _run(capsys, str(no_clock), "--compare", "--clock", "lockstep")
    assert code == 2 and "3300 logged outputs but none paired" in err and "0 cycles" in err


def test_bad_lines_are_reported_and_skipped(
    capsys: pytest.CaptureFixture[str], synth_log: Path, tmp_path: Path
) -> None:
    lines = synth_log.read_text().splitlines(keepends=True)
    lines.insert(100, "garbage line\n")
    stamp = lines[199].split()[0]
    lines.insert(200, f"{stamp} can0 3A0#0011223344556677\n")  # unknown id, in time order
    path = tmp_path / "dirty.log"
    path.write_text("".join(lines))
    code, out, _ = _run(capsys, str(path), "--compare")
    assert f"{path}:101: not a candump -L line" in out
    assert "1 frames with unknown ids skipped" in out
    assert "1 lines/frames skipped" in out
    # the garbage line and the foreign frame are not inputs: the replay still matches
    assert code == 0 and "MATCH" in out
