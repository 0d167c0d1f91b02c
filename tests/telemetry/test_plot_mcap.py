"""tools/plot_mcap.py: an MCAP recording plotted headless (docs/see-it.md's figure)."""

from __future__ import annotations

from pathlib import Path

import pytest

from aebd.codec import load_database
from aebd.config import AebdConfig
from aebd.replay.runner import replay_file
from tools.plot_mcap import CYCLE, main, read_channels

pytest.importorskip("mcap")

DATA = Path(__file__).resolve().parents[1] / "data"


def test_a_replay_recording_plots_headless(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mcap, png = tmp_path / "full.mcap", tmp_path / "full.png"
    replay_file(DATA / "paper_full.log.gz", AebdConfig(), load_database(), mcap=mcap)
    n = len(read_channels(mcap)[CYCLE])
    assert main([str(mcap), str(png)]) == 0
    assert f"plot_mcap: {n} cycle messages plotted" in capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
