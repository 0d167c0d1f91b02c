"""Helpers for the daemon tests on vcan0: a kernel-side sensor feeder, the daemon process.

The feeder uses SocketCAN's broadcast manager (can_bcm): each sensor message is
handed to the kernel as a cycle of 15 frames (COUNTER 0..14, each with its CRC),
which the kernel then sends at the message's period without any Python in the
loop; guest Python is 20 to 35 times slower than the host's, so a Python feeder
would compete with the daemon for the CPU.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from aebd.codec import (
    AebStatus,
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    WheelSpeeds,
    decode,
    load_database,
)

BIN = Path(sys.executable).parent  # the venv of this checkout
STATUS_ID = 0x210
CMD_ID = 0x200
# Start-up of a Python daemon in the emulated guest takes tens of seconds.
START_TIMEOUT_S = 120.0

# A car standing still, no lead, AEB switched on, driver off the pedals.
STANDSTILL: list[tuple[Message, float]] = [
    (RadarLead(lead_valid=False, gap_m=0.0, rel_speed_mps=0.0, rel_accel_mps2=0.0), 0.002),
    (WheelSpeeds(fl_radps=0.0, fr_radps=0.0, rl_radps=0.0, rr_radps=0.0), 0.002),
    (EgoMotion(speed_mps=0.0, accel_mps2=0.0, brake_pressure_mpa=0.0, road_grade_pct=0.0), 0.002),
    (Powertrain(drive_torque_nm=0.0, accel_pedal_pct=0.0), 0.010),
    (DriverInput(brake_pedal=False, aeb_switch_on=True), 0.020),
]


def start_feeder(bus: can.BusABC) -> list[can.broadcastmanager.CyclicSendTaskABC]:
    """Kernel-cyclic sensor frames, counters and CRCs valid; stop() each task to end."""
    enc = Encoder(load_database())
    tasks = []
    for msg, period_s in STANDSTILL:
        frames = [enc.encode(msg) for _ in range(15)]
        cycle = [
            can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
            for f in frames
        ]
        tasks.append(bus.send_periodic(cycle, period_s))
    return tasks


@dataclass
class StatusWatch:
    """AEB_STATUS states seen on the bus, in order (consecutive repeats collapsed)."""

    states: list[int] = field(default_factory=list)
    frames: int = 0
    bus_errors: int = 0

    def add(self, state: int) -> None:
        self.frames += 1
        if not self.states or self.states[-1] != state:
            self.states.append(state)


def watch_status(
    bus: can.BusABC, until: Callable[[int], bool], timeout_s: float, watch: StatusWatch
) -> bool:
    """Read AEB_STATUS until `until(state)` holds; False on timeout."""
    db = load_database()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            msg = bus.recv(0.2)
        except can.CanOperationError:
            watch.bus_errors += 1
            time.sleep(0.05)
            continue
        if msg is None or msg.arbitration_id != STATUS_ID or msg.is_error_frame:
            continue
        res = decode(db, msg.arbitration_id, bytes(msg.data))
        if isinstance(res.message, AebStatus):
            watch.add(res.message.state)
            if until(res.message.state):
                return True
    return False


@dataclass
class Daemon:
    proc: subprocess.Popen[bytes]
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


@contextmanager
def aebd(args: list[str], log_path: Path) -> Iterator[Daemon]:
    """`aebd run ARGS` with its stderr in `log_path`; SIGTERM (then SIGKILL) at the end."""
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            [str(BIN / "aebd"), "run", *args], stdout=log, stderr=subprocess.STDOUT
        )
    try:
        yield Daemon(proc, log_path)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def run_cli(args: list[str], timeout_s: float = 180.0) -> subprocess.CompletedProcess[str]:
    """Run one of the venv's console scripts, capturing its output."""
    return subprocess.run(
        [str(BIN / args[0]), *args[1:]],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def socketcan_bus(channel: str, **kwargs: Any) -> can.BusABC:
    return can.Bus(interface="socketcan", channel=channel, **kwargs)


def status_bus(channel: str) -> can.BusABC:
    """AEB_STATUS only, filtered in the kernel: the test's (slow, emulated) Python then
    does not have to read the thousands of sensor frames per second too."""
    only_status = [{"can_id": STATUS_ID, "can_mask": 0x7FF, "extended": False}]
    return socketcan_bus(channel, can_filters=only_status, ignore_rx_error_frames=True)
