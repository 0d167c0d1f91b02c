"""Phantom braking on the car path, on the real RAV4 drive (the whole minute): perturbed
copies made by ``tools/perturb_log.py`` (every other line the log's, a JSON sidecar saying
what changed) through ``aebd replay --vehicle toyota_rav4_2017`` (docs/tracks.md,
"Consistency"; docs/algorithm.md 5.1).

The log is the project's shared vehicle data, not shipped: these tests skip without it. On
the drive as logged aebd brakes never and warns never: at its very end (a real approach,
24-28 m closing at 3-4 m/s, the driver already braking) the activation gate
(docs/algorithm.md 11) holds the partial braking the bare TTC* rule would start at 57.45 s,
and the warning's test holds for at most 0.2 s at a time, short of ``fcw_confirm_s`` (0.3 s;
with 0 it warns from 58.0 s). The windows checked here end before 57 s.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from aebd.codec import load_database
from aebd.config import AebdConfig, parse_config
from aebd.replay.runner import replay_file
from aebd.vehicles import load_profile
from tests.vehicles.vehicle_logs import shared_vehicle_log
from tools.perturb_log import perturb

CAR = "toyota_rav4_2017"
LOG = shared_vehicle_log(CAR, "rav4_2017_drive_60s.candump.log")
pytestmark = [
    pytest.mark.skipif(
        LOG is None, reason="shared/vehicles/logs/toyota_rav4_2017 (the 60 s drive) is not here"
    ),
    pytest.mark.slow,  # seven replays of the whole minute (about 5 s each on an idle core)
]
DB = load_database()
#: the issue's corrupted frame: the car ahead at 2 m, closing at 20 m/s
GLITCH = {"kind": "glitch", "gap_m": 2.0, "rel_speed_mps": -20.0}
#: the drive's own braking begins here: the checks end before it
OWN_BRAKING_S = 57.0
BACK_S = 2.5  # back in STANDBY within this long

Rows = list[dict[str, Any]]


def _replay(path: Path, config: AebdConfig | None = None) -> Rows:
    trace = path.with_suffix(".csv")
    replay_file(path, config or AebdConfig(), DB, trace=trace, vehicle=load_profile(CAR))
    with trace.open(encoding="utf-8", newline="") as f:
        rows: Rows = list(csv.DictReader(f))
    t0 = float(rows[0]["t_s"])
    for r in rows:
        r["t"] = float(r["t_s"]) - t0
        r["p"] = float(r["p_cmd_mpa"])
        r["gap"] = float(r["lead_gap_m"])
    return rows


@pytest.fixture(scope="module")
def perturbed(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., tuple[Rows, Any]]:
    assert LOG is not None
    folder = tmp_path_factory.mktemp("rav4_perturbed")

    def run(name: str, spec: list[dict[str, Any]]) -> tuple[Rows, Any]:
        out = folder / f"{name}.log"
        sidecar = perturb(LOG, out, spec)
        source, copy = LOG.read_text().splitlines(), out.read_text().splitlines()
        changed = [i for i, (a, b) in enumerate(zip(source, copy, strict=True)) if a != b]
        frames = [f for p in sidecar["perturbations"] for f in p["frames"]]
        assert len(copy) == len(source) and changed == sorted(
            {f["line"] - 1 for f in frames if f["before"] != f["after"]}
        )
        assert sidecar["lines_changed"] == len(changed)
        return _replay(out), sidecar

    return run


def _window(rows: Rows, start_s: float, end_s: float) -> Rows:
    return [r for r in rows if start_s <= r["t"] < end_s]


def _assert_no_phantom(rows: Rows, at_s: list[float]) -> None:
    """No FULL anywhere, no pressure above 1 MPa before the drive's own braking, and each
    perturbation's window back in STANDBY within 2.5 s (to the next one)."""
    assert not [r["t"] for r in rows if r["state"] == "FULL"]
    assert max(r["p"] for r in rows if r["t"] < OWN_BRAKING_S) <= 1.0
    ends = [*at_s[1:], OWN_BRAKING_S]
    for start, end in zip(at_s, ends, strict=True):
        late = _window(rows, start + BACK_S, end)
        assert late and all(r["state"] == "STANDBY" for r in late), start


def test_the_drive_as_logged_brakes_only_at_its_end(
    perturbed: Callable[..., tuple[Rows, Any]],
) -> None:
    """The reference: the lead's slot rewritten with its own values (a copy byte for byte:
    the tool re-encodes exactly) leaves aebd in STANDBY with no pressure and no warning for
    the whole minute. Unconfirmed (``fcw_confirm_s = 0``), the drive's own approach at its
    end warns, and only there."""
    assert LOG is not None
    rows, side = perturbed("same", [{**GLITCH, "slot": 7, "t_s": 30.0, "gap_m": 31.59,
                                     "rel_speed_mps": -2.625}])  # fmt: skip
    frame = side["perturbations"][0]["frames"][0]
    assert frame["before"] == frame["after"] == "217#EB18AEFFC1F971FC"
    assert side["lines_changed"] == 0 and side["target_sha256"] == side["source_sha256"]
    assert {r["state"] for r in rows} == {"STANDBY"} and max(r["p"] for r in rows) == 0.0
    assert not [r["t"] for r in rows if r["fcw"] == "1"]
    at_once = _replay(LOG, parse_config({"activation": {"fcw_confirm_s": 0.0}}))
    warned = [r["t"] for r in at_once if r["fcw"] == "1"]
    assert warned and min(warned) > OWN_BRAKING_S


def test_one_corrupted_frame_of_the_car_ahead_commands_nothing(
    perturbed: Callable[..., tuple[Rows, Any]],
) -> None:
    """The issue's frame: slot 7 at 30.003 s (logged 31.59 m, -2.625 m/s) becomes 2.0 m
    closing at 20 m/s, VALID, checksum right. Before the rule: FULL at 12 MPa for 3.18 s."""
    rows, side = perturbed("glitch", [{**GLITCH, "slot": 7, "t_s": 30.0}])
    (frame,) = side["perturbations"][0]["frames"]
    assert frame["t_s"] == pytest.approx(30.0029, abs=1e-4) and frame["frame_id"] == "0x217"
    assert frame["logged"]["LONG_DIST"] == pytest.approx(31.59)
    _assert_no_phantom(rows, [30.0])
    near = _window(rows, 30.0, 30.0 + BACK_S)
    assert max(r["p"] for r in near) == 0.0 and min(r["gap"] for r in near) > 25.0


def test_the_glitch_on_20_other_in_path_frames_commands_nothing(
    perturbed: Callable[..., tuple[Rows, Any]],
) -> None:
    """The same corrupted values on the car ahead's report (the nearest in-path slot, which
    the tool picks) in 20 scans spread over the drive, 2.7 s apart."""
    times = [round(3.0 + 2.7 * k, 3) for k in range(20)]
    rows, side = perturbed("glitch20", [{**GLITCH, "slot": "lead", "t_s": t} for t in times])
    slots = {f["frame_id"] for p in side["perturbations"] for f in p["frames"]}
    assert side["lines_changed"] == 20 and len(slots) >= 2  # the lead moved between slots
    _assert_no_phantom(rows, times)
    leads = [r for r in rows if r["lead_valid"] == "1" and r["t"] < OWN_BRAKING_S]
    assert min(r["gap"] for r in leads) > 20.0  # no 2 m sample ever reached the core


def test_flickering_tracks_command_nothing(perturbed: Callable[..., tuple[Rows, Any]]) -> None:
    """Two cars in adjacent slots swap (the lead's second reflection with the car ahead of
    it in the lane, two scans; the lead with the next lane's car, one scan), a ghost in the
    corridor at 8 m for one scan, the lead's slot's VALID toggling over six reports."""
    spec = [
        {"kind": "swap", "t_s": 33.0, "slot": 10, "other": 11, "scans": 2},
        {"kind": "ghost", "t_s": 36.0, "slot": 13, "gap_m": 8.0, "lat_m": 0.0,
         "rel_speed_mps": -10.0},
        {"kind": "swap", "t_s": 39.0, "slot": 7, "other": 8, "scans": 1},
        {"kind": "valid_toggle", "t_s": 42.0, "slot": 7, "scans": 6},
    ]  # fmt: skip
    rows, side = perturbed("flicker", spec)
    assert [len(p["frames"]) for p in side["perturbations"]] == [4, 1, 2, 3]
    times = [33.0, 36.0, 39.0, 42.0]
    _assert_no_phantom(rows, times)
    for t in times:
        window = _window(rows, t, t + BACK_S)
        assert max(r["p"] for r in window) == 0.0, t
        assert min(r["gap"] for r in window if r["lead_valid"] == "1") > 20.0, t


def test_hard_braking_of_the_car_ahead_still_reaches_full_in_time(
    perturbed: Callable[..., tuple[Rows, Any]],
) -> None:
    """The car ahead's slots rewritten from 30 s on as that car braking at 6 m/s^2 (TRACK_A
    and TRACK_B consistent): FULL no later than 0.4 s after TTC* of that motion < 2 s."""
    rows, side = perturbed("hard_brake", [{"kind": "hard_brake", "t_s": 30.0, "slot": 7,
                                           "decel_mps2": 6.0}])  # fmt: skip
    assert side["hard_brake_slots"] == [7, 10]
    ttc2 = side["ttc_below_2s_s"]
    assert 30.5 < ttc2 < 32.0
    full = [r["t"] for r in rows if r["state"] == "FULL"]
    assert full and 30.0 < full[0] <= ttc2 + 0.4, (full[:1], ttc2)
    assert max(r["p"] for r in rows if r["t"] < 30.0) == 0.0


def test_full_on_a_consistent_ghost_ends_at_once_through_the_release(
    perturbed: Callable[..., tuple[Rows, Any]],
) -> None:
    """A ghost in the lead's slot consistent over three scans (8 m closing at 15 m/s) is a
    confirmed threat: FULL. The next scan puts the car back where it was: the ghost is
    retracted and FULL ends at once, through the release (docs/algorithm.md 5.1), not when
    the relative speed turns positive; STANDBY again within 2.5 s."""
    spec = [{"kind": "glitch", "slot": 7, "t_s": 30.0, "scans": 3, "gap_m": 8.0,
             "rel_speed_mps": -15.0}]  # fmt: skip
    rows, side = perturbed("ghost3", spec)
    last_ghost = side["perturbations"][0]["frames"][-1]["t_s"]
    full = [r for r in rows if r["state"] == "FULL"]
    assert full and full[0]["t"] == pytest.approx(last_ghost, abs=0.01)
    assert full[-1]["t"] - full[0]["t"] <= 0.06  # one radar scan, 50 ms
    after = _window(rows, full[-1]["t"] + 0.001, full[-1]["t"] + 0.01)
    assert after[0]["state"] == "PARTIAL_RELEASE" and after[0]["mode"] == "RELEASE"
    late = _window(rows, full[0]["t"] + BACK_S, OWN_BRAKING_S)
    assert late and {r["state"] for r in late} == {"STANDBY"}
