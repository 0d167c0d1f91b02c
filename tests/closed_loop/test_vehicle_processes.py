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
    # ICD, Receiver: the first cycle is STANDBY even with nothing received yet (a daemon that
    # joins a channel's group late runs tick 0 on inputs "not yet received", not stale)
    states = [s for _t, s in sequence]
    assert states[:3] == ["STANDBY", "PARTIAL_RECOVERY", "FULL"], sequence
    assert "FAULT" not in states and int(rep["fault_flags_seen"]) == 0, sequence
    local = run_vehicle_in_process("paper_full", car).report
    if rep["clock_retries"] == 0:  # same frames, same ticks: same answers
        assert rep["brake_cmd_sha256"] == local["brake_cmd_sha256"]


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
