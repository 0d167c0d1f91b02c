"""``aebd replay --vehicle``: the real drives through the car profiles, end to end."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from collections import Counter
from dataclasses import fields
from pathlib import Path

import pytest

from aebd.codec import load_database
from aebd.config import AebdConfig, parse_config
from aebd.core.tracks import TrackSelectorParams
from aebd.logs import open_log
from aebd.replay.runner import replay_file
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import load_profile
from aebd.vehicles.channels import roles_of_channels
from tools.rav4_tracks import figures, read_scans, run_selector

DATA = Path(__file__).resolve().parents[1] / "data" / "vehicles"
RAV4 = next((DATA / "toyota_rav4_2017").glob("*.log.gz"))
KONA = next((DATA / "hyundai_kona_ev_2019").glob("*.log.gz"))
DB = load_database()


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def test_rav4_drive_standby_throughout_with_the_car_ahead(tmp_path: Path) -> None:
    trace = tmp_path / "rav4.csv"
    outcome = replay_file(
        RAV4, AebdConfig(), DB, trace=trace, vehicle=load_profile("toyota_rav4_2017")
    )
    stats = outcome.stats
    assert stats.clock == "fixed" and stats.cycles == 10001  # 20 s at 2 ms
    assert stats.unmapped_frames > 0  # can0tx/can1tx: the driving computer's frames
    rows = _rows(trace)
    states = Counter(r["state"] for r in rows)
    # STANDBY from the first cycle (ICD, Receiver: not yet received is not stale)
    assert set(states) == {"STANDBY"}, states
    assert all(r["fcw"] == "0" and r["mode"] == "NONE" for r in rows)  # no warning, no braking
    leads = [r for r in rows if r["lead_valid"] == "1"]
    assert len(leads) > 0.95 * len(rows)
    assert min(float(r["ttc_star_s"]) for r in leads) > 6.0  # above TTC_fcw = 6 s
    gaps = [float(r["lead_gap_m"]) for r in leads]
    assert min(gaps) > 25.0 and max(gaps) < 100.0  # the car ahead at 26-80 m


def test_the_estimator_on_the_rav4_drive_gives_no_false_warning(tmp_path: Path) -> None:
    """The core's estimator on the real tracks (``mode = "filter"``): with the profile's
    low-pass on ACCEL_X (docs/algorithm.md 10.5) no warning and TTC* above 6 s; with the
    accelerometer as it comes (a time constant of 1 us), its jumps of up to 3 m/s^2 between
    two samples make TTC* dip below TTC_fcw and warn (the reason for the low-pass). The
    trace's relative acceleration is the estimate TTC* used, not the tracks' (which carry
    none). With the seed's activation (TTC* alone): the activation gate (issue 24) does not
    warn on that dip either."""
    for tau_s, warns in ((0.0, False), (1e-6, True)):
        trace = tmp_path / f"rav4_{tau_s}.csv"
        est = {"mode": "filter", "ego_accel_filter_s": tau_s}
        config = parse_config({"estimator": est, "activation": {"enabled": False}})
        replay_file(RAV4, config, DB, trace=trace, vehicle=load_profile("toyota_rav4_2017"))
        rows = _rows(trace)
        leads = [r for r in rows if r["lead_valid"] == "1"]
        assert len(leads) > 0.95 * len(rows)
        assert any(r["fcw"] == "1" for r in rows) is warns, tau_s
        assert (min(float(r["ttc_star_s"]) for r in leads) > 6.0) is not warns
        accels = {r["lead_rel_accel_mps2"] for r in leads}
        assert len(accels) > 100  # the estimate moves every cycle


@pytest.mark.parametrize(
    ("log", "name", "cmap"),
    [
        (RAV4, "toyota_rav4_2017", {}),
        # the Kona log has the car's C-CAN twice (pcan and ccan carry the same frames)
        (KONA, "hyundai_kona_ev_2019", {"powertrain": "ccan"}),
    ],
)
def test_every_protected_frame_the_profile_uses_passes_its_checksum(
    log: Path, name: str, cmap: dict[str, str]
) -> None:
    profile = load_profile(name)
    roles = roles_of_channels(profile, cmap)
    stage = vehicle_stages(AebdConfig(), DB, profile, transmitting=False, bus_clock=False)[0]
    for frame in open_log(log):
        role = roles.get(frame.channel)
        if role is not None:
            stage.on_frame(frame, frame.t_s, role)
    checked = bad = 0
    per_message = {}
    for message in set(stage.codec.received_messages().values()):
        c = stage.receiver.counts(message)
        per_message[message] = c["frames_ok"]
        checked += c["frames_ok"]
        bad += c["checksum_errors"] + c["counter_errors"] + c["dlc_errors"]
    assert bad == 0, per_message
    assert checked > 1000 and stage.frames_accepted == checked, per_message


def test_replay_with_a_bad_channel_map_or_profile_is_one_line_exit_2(tmp_path: Path) -> None:
    for args, text in (
        (["--vehicle", "no_such_car"], "no_such_car"),
        (["--vehicle", "toyota_rav4_2017", "--channel-map", "lidar=can3"], "no channel role"),
        (["--vehicle", "toyota_rav4_2017", "--channel-map", "radar"], "ROLE=CHANNEL"),
    ):
        res = subprocess.run(
            [sys.executable, "-m", "aebd", "replay", str(RAV4), *args],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert res.returncode == 2, res.stderr
        assert text in res.stderr and "Traceback" not in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.parametrize("swap", [False, True])
def test_channel_map_moves_the_roles(tmp_path: Path, swap: bool) -> None:
    """With the roles swapped, no powertrain frame is where the radar is expected: the
    replay sees no lead and faults; mapped back, it sees the drive again."""
    trace = tmp_path / "t.csv"
    cmap = {"powertrain": "can1", "radar": "can0"} if swap else {"powertrain": "can0"}
    replay_file(
        RAV4,
        AebdConfig(),
        DB,
        trace=trace,
        vehicle=load_profile("toyota_rav4_2017"),
        channel_map=cmap,
    )
    rows = _rows(trace)
    states = Counter(r["state"] for r in rows)
    if swap:
        # STANDBY only in the start-up window (ICD, Receiver: 100 ms, 50 cycles of 2 ms),
        # then FAULT to the end
        t0 = float(rows[0]["t_s"])
        late = [r["state"] for r in rows if float(r["t_s"]) - t0 >= 0.1 - 1e-6]
        assert set(late) == {"FAULT"} and states["STANDBY"] == len(rows) - len(late) == 50
    else:
        assert states["STANDBY"] > 9900


def _fields(selection: object) -> dict[str, object]:
    """A selection's fields but the corridor's offset, NaN as None: a compiled dataclass
    compares its floats unboxed, where NaN equals nothing, not even itself."""
    out: dict[str, object] = {}
    for f in fields(selection):  # type: ignore[arg-type]
        value = getattr(selection, f.name)
        out[f.name] = None if isinstance(value, float) and math.isnan(value) else value
    del out["path_offset_m"]
    return out


def test_the_profile_selects_as_the_reference_adapter_scan_for_scan() -> None:
    """The RAV4 drive through the Toyota profile's input stage (LAT_DIST read with the
    profile's scale -1) gives the selector the same scans as tools/rav4_tracks.py, whose
    figures docs/tracks.md states (the car ahead in 389 of 390 scans): every selection the
    same, scan for scan. With the sign left out, half the scans differed (a mirrored scene:
    the corridor, bent by the yaw rate, went the wrong way)."""
    profile = load_profile("toyota_rav4_2017")
    roles = roles_of_channels(profile, {})
    stage = vehicle_stages(AebdConfig(), DB, profile, transmitting=False, bus_clock=False)[0]
    selections = []
    for frame in open_log(RAV4):
        role = roles.get(frame.channel)
        if role is None:
            continue
        before = stage.selection
        stage.on_frame(frame, frame.t_s, role)
        if stage.selection is not before and stage.selection is not None:
            selections.append(stage.selection)
    scans = read_scans(RAV4)
    results, _ = run_selector(scans, TrackSelectorParams())
    assert len(selections) == len(results) == 400
    for got, want in zip(selections, [r.selection for r in results], strict=True):
        # the adapter closes a scan at the next scan's first frame, with the yaw rate of
        # then: the corridor's offset differs (by up to 1 m where one of the two low-passed
        # yaw rates is inside the dead band), nothing else
        assert _fields(got) == _fields(want), (got, want)
    fig = figures(scans, results)
    assert (fig.ref_scans, fig.agree_scans, fig.missed_scans) == (390, 389, 0)


def test_the_input_stage_reusing_a_quiet_cycles_inputs_changes_nothing() -> None:
    """Cycles without an accepted frame reuse the last inputs: the same as built afresh,
    cycle for cycle, over 6 s of the RAV4 drive (both stages see the same frames)."""
    profile = load_profile("toyota_rav4_2017")
    roles = roles_of_channels(profile, {})
    cached, fresh = (
        vehicle_stages(AebdConfig(), DB, profile, transmitting=False, bus_clock=False)[0]
        for _ in range(2)
    )
    frames = [(f, roles[f.channel]) for f in open_log(RAV4) if f.channel in roles]
    t0 = frames[0][0].t_s
    i = reused = 0
    for k in range(3000):
        now_s = t0 + 0.002 * k
        before = cached.receiver.accepted
        while i < len(frames) and frames[i][0].t_s <= now_s:
            for stage in (cached, fresh):
                stage.on_frame(frames[i][0], now_s, frames[i][1])
            i += 1
        reused += cached.receiver.accepted == before
        fresh._last = None  # built afresh every cycle
        assert cached.inputs(now_s) == fresh.inputs(now_s), k
    assert reused > 1000  # most 2 ms cycles have no frame
