"""Logs recorded by the real programs replay bit for bit: ``aebd run --clock bus --log`` and
``hil_sim run --lockstep --log`` in two processes over udp_multicast (hop_limit=0, a group of
its own), then ``aebd replay --compare`` on both logs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from aebd.cli import main as aebd_main
from aebd.logs import SyncWriter, open_log, open_writer

BIN = Path(sys.executable).parent


def _group() -> str:
    b = uuid.uuid4().bytes
    return f"239.{b[0]}.{b[1]}.{max(b[2], 1)}"


@pytest.mark.slow
def test_logs_of_aebd_and_hil_sim_replay_bit_for_bit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    group = _group()
    bus = ["--interface", "udp_multicast", "--channel", group, "--bus-arg", "hop_limit=0"]
    aebd_log, sim_log = tmp_path / "aebd.log", tmp_path / "sim.log"
    daemon = subprocess.Popen(
        [str(BIN / "aebd"), "run", "--clock", "bus", *bus, "--log", str(aebd_log)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        sim_cmd = [str(BIN / "hil_sim"), "run", "--scenario", "paper_full", "--lockstep"]
        sim = subprocess.run(
            [*sim_cmd, *bus, "--log", str(sim_log)],
            capture_output=True,
            text=True,
            timeout=180,
            check=False,
        )
    finally:
        daemon.send_signal(signal.SIGTERM)
        _, daemon_err = daemon.communicate(timeout=30)
    assert sim.returncode == 0, sim.stderr[-2000:]
    assert daemon.returncode == 0, daemon_err[-2000:]
    for log, clock in ((sim_log, "lockstep"), (aebd_log, "outputs")):
        assert aebd_main(["replay", str(log), "--compare"]) == 0, capsys.readouterr().out
        out = capsys.readouterr().out
        assert f"clock {clock}" in out and "MATCH:" in out
    assert os.path.getsize(aebd_log) > 100_000


def _convert(src: Path, dst: Path) -> Path:
    writer = SyncWriter(open_writer(dst))
    for f in open_log(src):
        (writer.rx if f.is_rx is not False else writer.tx)(f.arbitration_id, f.data, f.t_s)
    writer.close()
    return dst


@pytest.mark.slow
def test_monotonic_daemon_log_replays_bit_for_bit_in_every_format(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``aebd run --clock monotonic --log`` against ``hil_sim run --realtime``: the daemon's
    log (times: its control clock) replays exactly, also converted to .asc (relative
    times) and .blf."""
    group = _group()
    bus = ["--interface", "udp_multicast", "--channel", group, "--bus-arg", "hop_limit=0"]
    aebd_log = tmp_path / "aebd.log"
    daemon = subprocess.Popen(
        [str(BIN / "aebd"), "run", "--clock", "monotonic", *bus, "--log", str(aebd_log)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        sim_cmd = [str(BIN / "hil_sim"), "run", "--scenario", "paper_full", "--realtime"]
        sim = subprocess.run(
            [*sim_cmd, *bus], capture_output=True, text=True, timeout=180, check=False
        )
    finally:
        daemon.send_signal(signal.SIGTERM)
        _, daemon_err = daemon.communicate(timeout=30)
    assert sim.returncode == 0, sim.stderr[-2000:]
    assert daemon.returncode == 0, daemon_err[-2000:]
    logs = [aebd_log, _convert(aebd_log, tmp_path / "aebd.asc")]
    logs.append(_convert(aebd_log, tmp_path / "aebd.blf"))
    for log in logs:
        assert aebd_main(["replay", str(log), "--compare"]) == 0, capsys.readouterr().out
        out = capsys.readouterr().out
        assert "recorded by aebd, clock outputs" in out and "MATCH:" in out
