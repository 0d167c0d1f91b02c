"""``aebd run --record-mcap`` and ``hil_sim run --mcap``: the two processes of a bench each
write their side (belief; truth and the frames the simulator saw)."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from aebd.icd import SIM_CLOCK_ID
from aebd.telemetry.schemas import CAN_TOPIC, CYCLE_TOPIC, TRUTH_TOPIC
from tests.closed_loop.test_processes import SHORT, _bus_args
from tests.telemetry.live_daemon import read_stream, spawn_reading_first_line
from tests.telemetry.mcap_read import read_mcap

pytest.importorskip("mcap")


@pytest.mark.slow
def test_both_sides_record_their_mcap(tmp_path: Path) -> None:
    bus = _bus_args()
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT, encoding="utf-8")
    belief, truth = tmp_path / "aebd.mcap", tmp_path / "sim.mcap"
    daemon = subprocess.Popen(
        [
            *(sys.executable, "-P", "-m", "aebd", "run", "--clock", "bus"),
            *(*bus, "--record-mcap", str(belief)),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    live: list[tuple[int, dict[str, float]]] = []
    try:
        sim, first = spawn_reading_first_line(
            [
                *(sys.executable, "-P", "-m", "hil_sim", "run", "--scenario", str(scenario)),
                *(*bus, "--lockstep", "--mcap", str(truth), "--startup-timeout", "30"),
                *("--telemetry", "127.0.0.1:0"),
            ]
        )
        assert sim.stdout is not None
        assert first.startswith("telemetry: truth on ws://"), first
        reader = threading.Thread(target=read_stream, args=(first.split()[-1], TRUTH_TOPIC, live))
        reader.start()
        out = first + sim.stdout.read()
        sim.wait(300)
        reader.join(30)
    finally:
        daemon.send_signal(signal.SIGTERM)
        _, err = daemon.communicate(timeout=30)
    assert sim.returncode in (0, 3), out
    assert daemon.returncode == 0, err
    assert f"MCAP to {belief}" in err
    sim_side = read_mcap(truth)[0]
    assert len(sim_side[TRUTH_TOPIC]) == 150  # 3 s at 50 Hz
    # the live truth: the file's messages at the same times (a client may join late)
    recorded = dict(sim_side[TRUTH_TOPIC])
    assert len(live) >= 10
    for t_ns, msg in live:
        assert recorded[t_ns] == msg
    sent = [m for _, m in sim_side[CAN_TOPIC] if m["dir"] == "tx"]
    got = [m for _, m in sim_side[CAN_TOPIC] if m["dir"] == "rx"]
    assert {m["id"] for m in sent} >= {0x120, 0x130, 0x140, SIM_CLOCK_ID}  # sensors and SIM_CLOCK
    assert {m["id"] for m in got} == {0x200, 0x210}
    aebd_side = read_mcap(belief)[0]
    assert len(aebd_side[CYCLE_TOPIC]) >= 150
    # every command the simulator received is one aebd recorded as sent, same bytes
    commands = [m["data"] for _, m in aebd_side[CAN_TOPIC] if m["id"] == 0x200]
    received = [m["data"] for m in got if m["id"] == 0x200]
    assert set(received) <= set(commands) and len(received) >= 1500
