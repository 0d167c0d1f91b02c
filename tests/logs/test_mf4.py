"""ASAM MDF4 logs (python-can's MF4 support, asammdf): ``aebd replay`` reads them, the
recorder behind ``aebd run --log FILE.mf4`` writes them, a candump log converted to MF4 and
back replays bit for bit the same, and a malformed MF4 gets a malformed candump's error."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import can
import pytest

from aebd.cli import main as aebd_main
from aebd.logs import open_log, open_recorder

pytest.importorskip("asammdf")

DATA = Path(__file__).resolve().parents[1] / "data"


def _convert(src: Path, dst: Path) -> None:
    """python-can's own reader and writer (what ``python -m can.logconvert`` does)."""
    writer = can.Logger(dst)
    for msg in can.LogReader(src):
        writer.on_message_received(msg)
    writer.stop()


def _frames(path: Path) -> list[tuple[int, int, bytes]]:
    return [(round(f.t_s * 1e6), f.arbitration_id, f.data) for f in open_log(path)]


def test_candump_to_mf4_and_back_replays_bit_for_bit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mf4, back = tmp_path / "full.mf4", tmp_path / "back.log"
    _convert(DATA / "paper_full.log.gz", mf4)
    _convert(mf4, back)
    assert _frames(back) == _frames(mf4) == _frames(DATA / "paper_full.log.gz")
    # the golden log is the seed's behaviour: replayed under profile = "paper" (test_golden.py)
    paper = tmp_path / "paper.toml"
    paper.write_text('[algorithm]\nprofile = "paper"\n')
    for log in (mf4, back):
        assert aebd_main(["replay", str(log), "--compare", "--config", str(paper)]) == 0
        assert "MATCH: 3300 output frames identical bit for bit" in capsys.readouterr().out


def test_the_recorder_writes_mf4_with_directions(tmp_path: Path) -> None:
    path = tmp_path / "run.mf4"
    rec = open_recorder(path, channel="can0")
    for k in range(200):
        rec.rx(0x120, bytes([k % 256, 1, 2, 3, 4, 5, 6, 7]), 1.0 + k * 0.002)
        rec.tx(0x200, bytes([k % 256, 0, 0, 0, 0, 0, 0, 0]), 1.0 + k * 0.002 + 0.0001)
    rec.close()
    assert rec.dropped == 0 and rec.error is None
    frames = list(open_log(path))
    assert len(frames) == 400
    assert [f.is_rx for f in frames[:4]] == [True, False, True, False]
    assert frames[2].data == bytes([1, 1, 2, 3, 4, 5, 6, 7])
    assert round(frames[-1].t_s * 1e6) == round((1.0 + 199 * 0.002 + 0.0001) * 1e6)


@pytest.mark.parametrize(
    "content",
    [b"\x06i!\x84 not an mdf file at all" * 40, b"MDF     4.10    TGT 4.11" + b"\0" * 8],
)
def test_a_malformed_mf4_gets_the_one_line_error_of_a_malformed_candump(
    tmp_path: Path, content: bytes
) -> None:
    bad_mf4, bad_log = tmp_path / "bad.mf4", tmp_path / "bad.log"
    bad_mf4.write_bytes(content)
    bad_log.write_text("garbage\n", encoding="utf-8")
    results = [
        subprocess.run(
            [sys.executable, "-P", "-m", "aebd", "replay", str(p)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        for p in (bad_mf4, bad_log)
    ]
    for r, p in zip(results, (bad_mf4, bad_log), strict=True):
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1, r.stderr  # no traceback (asammdf's __del__ included)
        assert lines[0].startswith(f"aebd replay: error: {p}: no usable frames in ")
        assert "(first problem: " in lines[0]
