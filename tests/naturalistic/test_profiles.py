"""An episode on each vehicle profile: the ICD bus through hil_sim's simulation agrees with
the shadow replay, and the cars' own frames (Toyota's radar tracks among the clutter,
Kona's SCC11) reach the daemon's car path, which brakes the synthetic emergency."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_sim.naturalistic.campaign import LoopSpec, run_episode
from hil_sim.naturalistic.events import find_events
from hil_sim.naturalistic.loop import profile_name, run_loop
from hil_sim.naturalistic.shadow import run_shadow
from hil_sim.naturalistic.synth import synthesize, write_episode

SEED = {"activation": {"enabled": False}}  # the seed's activation: the emergency gets FULL
QUIET = {"algorithm": {"ttc_brake_s": 0.02, "ttc_emerg_s": 0.01, "ttc_fcw_s": 0.03}}


def _kinds(events: list[object]) -> list[str]:
    return [e.kind for e in events]  # type: ignore[attr-defined]


def test_icd_through_the_simulation_is_the_shadow_replay() -> None:
    """The same episode, the same frames' content: the same events at the same times."""
    ep = synthesize("cut_out")
    shadow = find_events(ep, run_shadow(ep, SEED))
    loop = find_events(ep, run_loop(ep, SEED, "icd").run)
    assert [(e.kind, e.t_s) for e in loop] == [(e.kind, e.t_s) for e in shadow]
    assert "FULL" in _kinds(shadow)


@pytest.mark.parametrize("profile", ["toyota", "kona"])
def test_car_profile_brakes_the_emergency(profile: str) -> None:
    ep = synthesize("cut_out")
    lr = run_loop(ep, SEED, profile)
    kinds = _kinds(find_events(ep, lr.run))
    assert "PARTIAL" in kinds and "FULL" in kinds, kinds
    assert lr.run.pressure_mpa.max() > 5.0  # the command came back through the car's codec
    assert not lr.collision  # open loop: the recorded ego, the recorded gap
    quiet = run_loop(ep, QUIET, profile)
    assert not quiet.run.active.any()  # the settings reach the car's daemon too


def test_profile_names() -> None:
    assert profile_name("toyota") == "toyota_rav4_2017"
    assert profile_name("hyundai_kona_ev_2019") == "hyundai_kona_ev_2019"
    with pytest.raises(ValueError, match="unknown"):
        profile_name("trabant")


def test_episode_row_names_its_profile_and_errors_are_rows(tmp_path: Path) -> None:
    path = write_episode(tmp_path / "e.csv", synthesize("opening"))
    res = run_episode(path, SEED, LoopSpec(profile="kona"))
    assert res.row["status"] == "ok" and res.row["duration_s"] > 10.0
    bad = run_episode(path, SEED, LoopSpec(profile="trabant"))
    assert bad.row["status"] == "error" and "trabant" in bad.row["error"]
