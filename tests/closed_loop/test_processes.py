"""The two real processes over udp_multicast: ``aebd run --clock bus`` + ``hil_sim run``."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hil_sim.scenario import load_scenario
from hil_sim.spawn import controller_config, to_toml
from tests.closed_loop.harness import run_in_process


def _bus_args() -> list[str]:
    r = random.SystemRandom()
    group = f"ff15:7079:7468:6f6e:6465:6d6f:6d63:{r.randrange(1, 0xFFFF):x}"
    return [
        "--interface",
        "udp_multicast",
        "--channel",
        group,
        "--bus-arg",
        f"port={r.randrange(20000, 60000)}",
        "--bus-arg",
        "hop_limit=0",
    ]


@pytest.mark.slow
def test_paper_full_across_processes_over_udp_multicast(tmp_path: Path) -> None:
    bus = _bus_args()
    # the daemon started by hand is told the simulator's radar, as closed-loop tells it
    # (docs/simulator.md): without it aebd takes RADAR_LEAD for a real radar's and filters
    config = tmp_path / "aebd.toml"
    config.write_text(to_toml(controller_config(load_scenario("paper_full"), {})))
    daemon_log = (tmp_path / "aebd.log").open("w")
    daemon = subprocess.Popen(
        [sys.executable, "-m", "aebd", "run", "--clock", "bus", "--config", str(config), *bus],
        stdout=daemon_log,
        stderr=subprocess.STDOUT,
    )
    try:
        report = tmp_path / "paper_full.json"
        sim = subprocess.run(
            [
                sys.executable,
                "-m",
                "hil_sim",
                "run",
                "--scenario",
                "paper_full",
                *bus,
                "--lockstep",
                "--report",
                str(report),
                "--startup-timeout",
                "180",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        daemon.send_signal(signal.SIGTERM)
        code = daemon.wait(30)
        daemon_log.close()
    assert sim.returncode == 0, sim.stdout + sim.stderr
    rep = json.loads(report.read_text())
    assert rep["completed"] and not rep["collision"]
    assert rep["brake_cmd_count"] == 3000
    assert code == 0, (tmp_path / "aebd.log").read_text()[-2000:]
    # Same controller, same inputs: the same commands, bit for bit, as in process
    # (unless a lost frame had to be re-sent across the tick, which the report counts).
    local = run_in_process("paper_full").report
    if rep["clock_retries"] == 0:
        assert rep["brake_cmd_sha256"] == local["brake_cmd_sha256"]


SHORT = """
name = "short_brake"
description = "3 s: the lead brakes at -4 m/s^2"
duration_s = 3.0
[ego]
speed_kph = 90.0
[lead]
speed_kph = 90.0
gap_m = 25.0
[[lead.segments]]
start_s = 0.5
accel_mps2 = -4.0
"""


@pytest.mark.slow
def test_realtime_against_the_daemon_on_its_own_clock(tmp_path: Path) -> None:
    bus = _bus_args()
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    daemon_log = (tmp_path / "aebd.log").open("w")
    daemon = subprocess.Popen(
        [sys.executable, "-m", "aebd", "run", "--clock", "monotonic", *bus],
        stdout=daemon_log,
        stderr=subprocess.STDOUT,
    )
    try:
        report = tmp_path / "rt.json"
        can_log = tmp_path / "rt.log"
        sim = subprocess.run(
            [
                sys.executable,
                "-m",
                "hil_sim",
                "run",
                "--scenario",
                str(scenario),
                *bus,
                "--realtime",
                "--report",
                str(report),
                "--log",
                str(can_log),
                "--startup-timeout",
                "180",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
    finally:
        daemon.send_signal(signal.SIGTERM)
        daemon.wait(30)
        daemon_log.close()
    assert sim.returncode in (0, 3), sim.stdout + sim.stderr  # no expectations stated: 0
    rep = json.loads(report.read_text())
    assert rep["mode"] == "realtime" and rep["completed"]
    assert rep["brake_cmd_count"] == 1500
    assert rep["first_brake_request_s"] is not None  # the controller braked
    assert not rep["collision"]
    lines = can_log.read_text().splitlines()
    assert any(" 200#" in ln for ln in lines) and any(" 120#" in ln for ln in lines)


@pytest.mark.slow
def test_closed_loop_and_sweep_commands(tmp_path: Path) -> None:
    cl = subprocess.run(
        [
            sys.executable,
            "-m",
            "hil_sim",
            "closed-loop",
            "--scenario",
            "fault_radar_silence",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cl.returncode == 0, cl.stdout + cl.stderr
    assert cl.stdout.startswith("bus: ") and "expectations met" in cl.stdout
    rep = json.loads((tmp_path / "fault_radar_silence.json").read_text())
    assert rep["fault_flags_seen"] & 1 and rep["daemon_problem"] is None
    assert (tmp_path / "fault_radar_silence.png").stat().st_size > 10_000
    sw = subprocess.run(
        [
            sys.executable,
            "-m",
            "hil_sim",
            "sweep",
            "--scenario",
            "steady_following",
            "--markdown",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert sw.returncode == 0, sw.stdout + sw.stderr
    assert "| steady_following | no |" in sw.stdout


@pytest.mark.slow
def test_closed_loop_reports_a_daemon_that_exits_at_once(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[algorithm]\nttc_brake_s = -3.0\n")
    cl = subprocess.run(
        [
            sys.executable,
            "-m",
            "hil_sim",
            "closed-loop",
            "--scenario",
            "steady_following",
            "--aebd-config",
            str(bad),
            "--out",
            str(tmp_path),
            "--no-plot",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert cl.returncode == 1
    assert "controller process exited at tick 0" in cl.stderr
    assert "ttc_brake_s" in cl.stdout  # the daemon's own line, from its log
    assert "Traceback" not in cl.stderr + cl.stdout
