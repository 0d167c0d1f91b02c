"""Process replay of the golden logs in tests/data (made by tools/regen_golden.py from
in-process lockstep runs of hil_sim and aebd): the current controller must reproduce every
logged command and status bit for bit, and a behaviour change must show as a divergence.

The golden logs are the seed's behaviour: they replay under ``[algorithm] profile =
"paper"`` (:mod:`aebd.config_profiles`), which must keep reproducing them whatever the
defaults become. When a change of the paper profile's behaviour is intended: ``python
tools/regen_golden.py`` (docs/logs.md).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from aebd.codec import AebDatabase
from aebd.config import AebdConfig, profile_config
from aebd.replay.runner import replay_file

DATA = Path(__file__).resolve().parents[1] / "data"

#: name -> (clock the replay must pick, commands in the log)
GOLDEN = {
    "paper_partial": ("lockstep", 5000),
    "paper_full": ("lockstep", 3000),
    "paper_full_aebd": ("outputs", 3001),  # 3000 cycles + the shutdown command
    "crc_burst": ("lockstep", 3000),
    "cut_in": ("lockstep", 2500),
}

REGEN = "; if the change is intended, run tools/regen_golden.py"
PAPER = profile_config("paper")


def test_the_golden_set_is_there_and_small() -> None:
    found = {p.name.removesuffix(".log.gz") for p in DATA.glob("*.log.gz")}
    assert found == set(GOLDEN)
    assert sum(p.stat().st_size for p in DATA.rglob("*") if p.is_file()) < 10_000_000


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_log_replays_bit_for_bit(db: AebDatabase, name: str) -> None:
    clock, commands = GOLDEN[name]
    outcome = replay_file(DATA / f"{name}.log.gz", PAPER, db, compare=True)
    cmp = outcome.comparison
    assert cmp is not None
    assert cmp.first is None, cmp.first.describe() + REGEN
    assert outcome.stats.clock == clock
    assert cmp.compared["AEB_BRAKE_CMD"] == commands
    assert cmp.compared["AEB_STATUS"] >= commands // 10
    assert not cmp.unmatched_logged and not cmp.unmatched_replayed
    assert outcome.skipped == 0 and outcome.stats.unknown_id_frames == 0


def _with(**algorithm: Any) -> AebdConfig:
    changed = replace(PAPER.controller.algorithm, **algorithm)
    return replace(PAPER, controller=replace(PAPER.controller, algorithm=changed))


@pytest.mark.parametrize(
    ("name", "change", "message"),
    [
        ("paper_partial", {"ttc_brake_s": 4.5}, None),
        ("paper_full", {"full_brake_pressure_mpa": 11.0}, "AEB_BRAKE_CMD"),
    ],
)
def test_a_behaviour_change_diverges_with_tick_and_signal(
    db: AebDatabase, name: str, change: dict[str, float], message: str | None
) -> None:
    baseline = replay_file(DATA / f"{name}.log.gz", PAPER, db, compare=True).comparison
    assert baseline is not None and baseline.matches
    cmp = replay_file(DATA / f"{name}.log.gz", _with(**change), db, compare=True).comparison
    assert cmp is not None and cmp.first is not None
    first = cmp.first
    assert first.where.tick is not None and 0 < first.where.tick < GOLDEN[name][1]
    assert first.signal not in ("CRC", "COUNTER", "payload")
    if message is not None:
        assert first.message == message
    if "full_brake_pressure_mpa" in change:
        assert first.signal == "BRAKE_PRESSURE_REQ"
        assert float(first.logged) == pytest.approx(12.0, abs=0.01)
        assert float(first.replayed) == pytest.approx(11.0, abs=0.01)
    text = first.describe()
    assert f"tick {first.where.tick}" in text and first.signal in text
