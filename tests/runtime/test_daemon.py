"""``aebd run`` as a real subprocess over udp_multicast (unique group per test, hop_limit 0).

udp_multicast may lose a datagram now and then: the scripted simulator repeats a SIM_CLOCK
whose answer did not come (which the ICD's lockstep protocol is made for).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import can
import pytest

from aebd.codec import (
    AebBrakeCmd,
    AebStatus,
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    SimClock,
    WheelSpeeds,
    decode,
    load_database,
)
from aebd.icd import AebState
from tools.udp_daemon import aebd_run_argv, random_group

DB = load_database()
R = 0.353
pytestmark = pytest.mark.slow


class Sim:
    def __init__(self, group: str, port: int) -> None:
        self.bus = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
        self.enc = Encoder(DB)
        self.inputs = True

    def send(self, msg: Message) -> None:
        f = self.enc.encode(msg)
        self.bus.send(
            can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
        )

    def tick(self, k: int, timeout_s: float = 0.5, tries: int = 20) -> list[Message]:
        if self.inputs:
            self.send(RadarLead(False, 0.0, 0.0, 0.0))
            self.send(WheelSpeeds(*(20.0 / R,) * 4))
            self.send(EgoMotion(20.0, 0.0, 0.0, 0.0))
            if k % 5 == 0:
                self.send(Powertrain(100.0, 10.0))
            if k % 10 == 0:
                self.send(DriverInput(False, True))
        want = 2 if k % 10 == 0 else 1
        for _ in range(tries):
            self.send(SimClock(k, 2000))
            got: list[Message] = []
            deadline = time.monotonic() + timeout_s
            while len(got) < want and time.monotonic() < deadline:
                m = self.bus.recv(0.05)
                if m is not None and m.arbitration_id in (0x200, 0x210):
                    msg = decode(DB, m.arbitration_id, bytes(m.data)).message
                    if msg is not None:
                        got.append(msg)
            if len(got) >= want:
                return got
        raise AssertionError(f"no answer to tick {k}")

    def wait_ready(self, proc: subprocess.Popen[str]) -> None:
        """Tick 0 until the daemon answers (it needs a moment to import and open the bus;
        the limit is a guard against a hang, not a speed limit)."""
        deadline = time.monotonic() + 180.0
        while time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            try:
                self.tick(0, timeout_s=0.3, tries=1)
                return
            except AssertionError:
                continue
        raise AssertionError("daemon never answered")

    def close(self) -> None:
        self.bus.shutdown()


def drain(bus: can.BusABC, duration_s: float) -> Message | None:
    """Read for ``duration_s``; return the last AEB_BRAKE_CMD seen (None if none)."""
    last = None
    t_end = time.monotonic() + duration_s
    while time.monotonic() < t_end:
        m = bus.recv(0.01)
        if m is not None and m.arbitration_id == 0x200:
            last = decode(DB, 0x200, bytes(m.data)).message
    return last


def _start(group: str, port: int, *extra: str) -> subprocess.Popen[str]:
    env = dict(os.environ)
    env.pop("NOTIFY_SOCKET", None)
    return subprocess.Popen(
        aebd_run_argv(group, port, "--clock", "bus", *extra),
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=env,
    )


def test_daemon_lockstep_fault_and_clean_sigterm(tmp_path: Path) -> None:
    group, port = random_group()
    log_path = tmp_path / "run.log"
    proc = _start(group, port, "--log", str(log_path))
    sim = Sim(group, port)
    try:
        sim.wait_ready(proc)
        for k in range(1, 41):
            answer = sim.tick(k)
            assert isinstance(answer[0], AebBrakeCmd)
            if k % 10 == 0:
                assert isinstance(answer[1], AebStatus)
        last = answer[1]
        assert isinstance(last, AebStatus) and last.state == AebState.STANDBY
        # inputs stop: FAULT with the stale bits within 100 ms of bus time (50 ticks)
        sim.inputs = False
        status = None
        for k in range(41, 100):
            ans = sim.tick(k)
            if k % 10 == 0:
                status = ans[1]
                assert isinstance(status, AebStatus)
                if status.state == AebState.FAULT:
                    break
        assert status is not None and status.state == AebState.FAULT
        assert status.fault_flags & 0x07 == 0x07
        assert k - 40 <= 50
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=10)
        # the last command on the bus is a zero command
        cmds: list[AebBrakeCmd] = []
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            m = sim.bus.recv(0.1)
            if m is not None and m.arbitration_id == 0x200:
                msg = decode(DB, 0x200, bytes(m.data)).message
                assert isinstance(msg, AebBrakeCmd)
                cmds.append(msg)
        assert rc == 0
        assert cmds and cmds[-1] == AebBrakeCmd(0.0, False, 0)
        err = proc.stderr.read() if proc.stderr else ""
        assert "Traceback" not in err
        assert "-> FAULT" in err and "aebd stopped" in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sim.close()
    # the recording: rx frames stamped with the tick that consumed them, tx with the tick
    from aebd.logs import open_log

    frames = list(open_log(log_path))
    tx = [f for f in frames if f.arbitration_id in (0x200, 0x210)]
    rx = [f for f in frames if f.arbitration_id not in (0x200, 0x210)]
    assert tx and rx
    assert all(round(f.t_s * 1e6) % 2000 == 0 for f in frames)
    assert any(f.arbitration_id == 0x7F0 for f in rx) is False  # SIM_CLOCK is not an input


def test_monotonic_daemon_paces_notifies_reloads_and_stops(tmp_path: Path) -> None:
    group, port = random_group()
    config = tmp_path / "aebd.toml"
    config.write_text('[runtime]\nlog_level = "info"\n')
    notify_path = tmp_path / "notify.sock"
    notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    notify.bind(str(notify_path))
    notify.setblocking(False)
    env = dict(os.environ)
    env.pop("WATCHDOG_PID", None)
    env.update(NOTIFY_SOCKET=str(notify_path), WATCHDOG_USEC="200000", JOURNAL_STREAM="8:1")
    err_path = tmp_path / "aebd.err"
    err_file = err_path.open("w")
    proc = subprocess.Popen(
        aebd_run_argv(group, port, "--config", str(config)),
        stderr=err_file,
        stdout=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    sim = Sim(group, port)
    try:
        cmds: list[tuple[float, Message]] = []
        deadline = time.monotonic() + 180.0  # a guard against a hang, not a speed limit
        while len(cmds) < 200 and time.monotonic() < deadline:
            assert proc.poll() is None
            m = sim.bus.recv(0.1)
            if m is not None and m.arbitration_id in (0x200, 0x210):
                msg = decode(DB, m.arbitration_id, bytes(m.data)).message
                assert msg is not None
                cmds.append((time.monotonic(), msg))
        assert len(cmds) >= 200
        statuses = [m for _, m in cmds if isinstance(m, AebStatus)]
        commands = [m for _, m in cmds if isinstance(m, AebBrakeCmd)]
        # one status per 20 ms of deadline time: per 10 commands, plus one per 10 skipped
        # deadlines (+-1 at the edges); FAULT: nothing is sent to it
        skipped = (statuses[-1].cycle_overruns - statuses[0].cycle_overruns) % 256
        assert len(commands) // 10 - 1 <= len(statuses) <= (len(commands) + skipped) // 10 + 2
        # nothing ever received: STANDBY with no flag in the ICD's start-up window (from the
        # first cycle, 20 ms for the radar, wheels and ego motion, 100 ms for the others: at
        # most 6 statuses, if the bus was joined that early), then FAULT to the end, with all
        # five stale bits from 100 ms on
        n_up = next(
            (i for i, s in enumerate(statuses) if s.state != AebState.STANDBY), len(statuses)
        )
        assert n_up <= 6 and all(s.fault_flags == 0 for s in statuses[:n_up]), statuses[:8]
        faults = statuses[n_up:]
        assert faults and all(
            s.state == AebState.FAULT and s.fault_flags & 0x07 == 0x07 for s in faults
        )
        assert all(s.fault_flags & 0x1F == 0x1F for s in faults[6:]), faults[:8]
        # SIM_CLOCK is ignored on the monotonic clock: no extra answers, no crash
        sim.send(SimClock(5, 2000))
        # a bad configuration on SIGHUP is logged and the old one kept
        config.write_text("[runtime]\nlog_level = 3\n")
        proc.send_signal(signal.SIGHUP)
        # SIGTERM only once the reload has been handled, however slow the machine (keep
        # reading meanwhile: a full socket buffer would drop the last frames)
        hang = time.monotonic() + 60.0
        while "reload rejected" not in err_path.read_text() and time.monotonic() < hang:
            drain(sim.bus, 0.05)
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        last_cmd = None
        while proc.poll() is None and time.monotonic() - t0 < 10.0:
            last_cmd = drain(sim.bus, 0.05) or last_cmd
        stop_s = time.monotonic() - t0
        last_cmd = drain(sim.bus, 0.3) or last_cmd
        rc = proc.wait(timeout=10)
        err = err_path.read_text()
        assert rc == 0, err
        assert "reload rejected" in err and "runtime.log_level = 3" in err
        assert "Traceback" not in err
        print(f"stopped {stop_s * 1e3:.0f} ms after SIGTERM")  # figure, not an assert
        # journald style: "LEVEL message", no timestamps
        assert all(
            line.split(" ", 1)[0] in ("INFO", "WARNING", "ERROR")
            for line in err.strip().splitlines()
        ), err
        datagrams: list[bytes] = []
        while True:
            try:
                datagrams.append(notify.recv(4096))
            except BlockingIOError:
                break
        assert datagrams[0].startswith(b"READY=1")
        assert datagrams[-1].startswith(b"STOPPING=1")
        # watchdog pings at half of WATCHDOG_USEC while deadlines are met; withheld (by
        # design) only while more than 5 % of them are missed, which the status counts show
        missed = skipped / max(1, len(commands) + skipped)
        assert b"WATCHDOG=1" in datagrams or missed > 0.05, (missed, datagrams)
        assert last_cmd == AebBrakeCmd(0.0, False, 0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sim.close()
        notify.close()
        err_file.close()
