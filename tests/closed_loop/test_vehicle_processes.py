"""Two processes on a car profile: ``aebd run --vehicle ... --clock bus --transmit`` and
``hil_sim run|closed-loop --vehicle ...``, over udp_multicast (one group per channel role,
hop_limit 0), in lockstep and in real time."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.closed_loop.harness import run_vehicle_in_process

TOYOTA, KONA = "toyota_rav4_2017", "hyundai_kona_ev_2019"


def _hil_sim(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hil_sim", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.slow
@pytest.mark.parametrize("car", [TOYOTA, KONA])
def test_closed_loop_spawns_aebd_on_the_car_profile(car: str, tmp_path: Path) -> None:
    sim = _hil_sim(
        "closed-loop",
        "--scenario",
        "paper_full",
        "--vehicle",
        car,
        "--out",
        str(tmp_path),
        "--no-plot",
        "--startup-timeout",
        "180",
    )
    assert sim.returncode == 0, sim.stdout + sim.stderr
    assert "udp_multicast" in sim.stdout or "socketcan" in sim.stdout
    rep = json.loads((tmp_path / f"paper_full-{car}.json").read_text())
    assert rep["vehicle"] == car and rep["completed"] and not rep["collision"]
    assert rep["daemon_problem"] is None
    sequence = rep["state_sequence"]
    started_stale = _startup_stale(sequence, int(rep["fault_flags_seen"]))
    states = [s for _t, s in sequence[1:] if started_stale] or [s for _t, s in sequence]
    assert states[:3] == ["STANDBY", "PARTIAL_RECOVERY", "FULL"], sequence
    local = run_vehicle_in_process("paper_full", car).report
    if rep["clock_retries"] == 0 and not started_stale:  # same frames, same ticks: same answers
        assert rep["brake_cmd_sha256"] == local["brake_cmd_sha256"]


def _startup_stale(sequence: list[list[Any]], flags_seen: int) -> bool:
    """aebd ran tick 0 without its inputs: FAULT from 0 s, for at most 0.1 s, and no flag but
    the three stale ones (0-2) in the whole run. Over udp_multicast the daemon can join a
    channel's group between a startup retry's tick-0 frames and its SIM_CLOCK(0), and so run
    tick 0 with nothing received (docs/simulator.md, lockstep). Anything else fails."""
    if len(sequence) < 2 or sequence[0][1] != "FAULT":
        return False
    assert sequence[0][0] == 0.0 and sequence[1][0] <= 0.1 + 1e-9, sequence
    assert flags_seen & ~0b111 == 0, f"fault flags {flags_seen:#x}"
    return True


def _udp_channels(roles: list[str]) -> tuple[list[str], list[str]]:
    """(bus args, --channel-map args) of fresh groups, one per role, on one port."""
    r = random.SystemRandom()
    base = r.randrange(1, 0xFF00)
    args = ["--interface", "udp_multicast", "--bus-arg", f"port={r.randrange(20000, 60000)}"]
    args += ["--bus-arg", "hop_limit=0"]
    cmap: list[str] = []
    for i, role in enumerate(roles):
        cmap += ["--channel-map", f"{role}=ff15:7079:7468:6f6e:6465:6d6f:6d63:{base + i:x}"]
    return args, cmap


@pytest.mark.slow
def test_hil_sim_run_against_aebd_run_with_the_same_channel_map(tmp_path: Path) -> None:
    bus, cmap = _udp_channels(["powertrain", "radar"])
    log = (tmp_path / "aebd.log").open("w")
    aebd = [sys.executable, "-m", "aebd", "run", "--vehicle", TOYOTA, "--clock", "bus"]
    daemon = subprocess.Popen(
        [*aebd, "--transmit", *bus, *cmap],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        report = tmp_path / "r.json"
        sim = _hil_sim(
            "run",
            "--scenario",
            "paper_partial",
            "--vehicle",
            TOYOTA,
            *bus,
            *cmap,
            "--report",
            str(report),
            "--startup-timeout",
            "180",
        )
    finally:
        daemon.send_signal(signal.SIGTERM)
        code = daemon.wait(30)
        log.close()
    assert sim.returncode == 0, sim.stdout + sim.stderr + (tmp_path / "aebd.log").read_text()
    rep = json.loads(report.read_text())
    assert rep["completed"] and not rep["collision"] and rep["brake_cmd_count"] == 5000
    assert rep["radar_scans"] == 200  # 10 s at 20 Hz on the radar channel
    assert code == 0, (tmp_path / "aebd.log").read_text()[-2000:]


@pytest.mark.slow
def test_real_time_on_the_kona_profile(tmp_path: Path) -> None:
    """Real time: each message at its own period, aebd on its monotonic clock (no
    AEB_STATUS on a car in real time: the report has the commands, not the states)."""
    sim = _hil_sim(
        "closed-loop",
        "--scenario",
        "paper_full",
        "--vehicle",
        KONA,
        "--realtime",
        "--out",
        str(tmp_path),
        "--no-plot",
        "--startup-timeout",
        "180",
    )
    rep = json.loads((tmp_path / f"paper_full-{KONA}.json").read_text())
    assert rep["error"] is None, sim.stdout + sim.stderr
    assert rep["completed"] and not rep["collision"]
    assert rep["peak_pressure_cmd_mpa"] > 5.0  # full braking, at the Kona's 10 m/s^2 limit
    assert rep["daemon_problem"] is None
