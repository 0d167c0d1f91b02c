"""``tools/campaign_run.py``: one run of a campaign again, by its seed column."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import load_campaign
from hil_sim.campaign.worker import run_in_process
from tests.campaign.conftest import TINY, write_campaign
from tools.campaign_run import main


def test_the_run_of_a_seed_is_the_campaigns_own(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_campaign(tmp_path, TINY)
    runs = expand(load_campaign(str(path)))
    second = runs[1]
    assert main([str(path), str(second.seed)]) == 0
    out = capsys.readouterr().out
    rep = run_in_process(second, "aebd").report
    assert f"seed {second.seed}:" in out
    assert f"  collision = {rep['collision']}" in out
    assert f"  first_full_s = {rep['first_full_s']}" in out


def test_an_unknown_seed_or_campaign_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_campaign(tmp_path, TINY)
    assert main([str(path), "1"]) == 2
    assert capsys.readouterr().out.strip() == f"campaign_run: {path}: no run has seed 1"
    assert main([str(tmp_path / "none.toml"), "1"]) == 2
    assert capsys.readouterr().out.startswith("campaign_run: ")
