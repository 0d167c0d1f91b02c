"""The sensor side of ``bench/bench_latency.py``: the ICD bus's sensors and a Toyota RAV4's
powertrain messages and radar scans, on udp_multicast, each with its probe (a radar sample
whose answer the bench times) and the test of which received frames are commands."""

from __future__ import annotations

import random
import sys
import time
from collections import deque
from collections.abc import Callable

import can

from aebd.codec import (
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    WheelSpeeds,
    load_database,
)
from aebd.icd import STATUS_ID
from tools.udp_daemon import aebd_run_argv, random_group

R_M = 0.353
TOYOTA = "toyota_rav4_2017"
#: the probe's two gaps: 0.8 m apart, inside the lead-consistency check's 1 m tolerance
GAPS_M = (20.0, 20.8)
REL_SPEED_MPS = -2.0


class Icd:
    """The ICD bus's sensors on one group (udp_multicast) or a kernel channel (socketcan)."""

    def __init__(
        self, daemon_cfg: str, gaps: tuple[float, float] = GAPS_M, socketcan: str | None = None
    ) -> None:
        self.gaps = gaps
        self.db = load_database()
        self.enc = Encoder(self.db)
        if socketcan is None:
            group, port = random_group()
            self.bus = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
            self.argv = aebd_run_argv(group, port, "--config", daemon_cfg, installed=True)
        else:  # a real host's path: the kernel's vcan0 or can0 (receive_own_messages off)
            self.bus = can.Bus(interface="socketcan", channel=socketcan)
            self.argv = [
                sys.executable, "-P", "-m", "aebd", "run", "--interface", "socketcan",
                "--channel", socketcan, "--config", daemon_cfg,
            ]  # fmt: skip
        self.gap_i = 0
        self.k = 0
        self.name = "RADAR_LEAD -> AEB_BRAKE_CMD"

    def buses(self) -> list[can.BusABC]:
        return [self.bus]

    def _send(self, msg: Message) -> None:
        f = self.enc.encode(msg)
        self.bus.send(
            can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
        )

    def tick(self) -> None:
        """The 2 ms sensor grid."""
        k = self.k
        self._send(RadarLead(True, self.gaps[self.gap_i], REL_SPEED_MPS, 0.0))
        self._send(WheelSpeeds(*(20.0 / R_M,) * 4))
        self._send(EgoMotion(20.0, 0.0, 0.0, 0.0))
        if k % 5 == 0:
            self._send(Powertrain(50.0, 5.0))
        if k % 10 == 0:
            self._send(DriverInput(False, True))
        self.k = k + 1

    def probe_ready(self, now_ns: int) -> bool:
        return True  # any moment: the probe is one RADAR_LEAD off the grid

    def background(self, now_ns: int, may_probe: bool) -> None:
        """Nothing off the 2 ms grid but the probes."""

    def probe(self, clock: Callable[[], int]) -> tuple[int, float]:
        """Send the probe; (its send instant, the TTC* it makes)."""
        self.gap_i ^= 1
        t = clock()
        self._send(RadarLead(True, self.gaps[self.gap_i], REL_SPEED_MPS, 0.0))
        return t, self.gaps[self.gap_i] / -REL_SPEED_MPS

    def is_command(self, bus: can.BusABC, arbitration_id: int) -> bool:
        return arbitration_id == 0x200

    def is_own(self, arbitration_id: int, data: bytes) -> bool:
        return False  # the ICD's sensor ids are not the daemon's

    def close(self) -> None:
        self.bus.shutdown()


class Toyota:
    """The RAV4 profile's powertrain messages and radar scans, one group per channel."""

    def __init__(self, daemon_cfg: str, gaps: tuple[float, float] = GAPS_M) -> None:
        from aebd.vehicles import load_profile

        self.gaps = gaps
        from aebd.vehicles.codec import ProfileCodec, TrackValues

        self.db = load_database()
        self._track_values = TrackValues
        self.profile = load_profile(TOYOTA)
        self.codec = ProfileCodec(self.profile)
        # IPv6 groups: an IPv4 udp_multicast socket bound to the port hears every group of
        # that port joined on the host (IP_MULTICAST_ALL), and TRACK_A_0 is 0x210, the id
        # of AEB_STATUS; the channel map gives one port for both channels
        _group, port = random_group()
        base = random.randrange(1, 0xFF00)
        groups = {
            role: f"ff15:7079:7468:6f6e:6465:6d6f:6d63:{base + i:x}"
            for i, role in enumerate(("powertrain", "radar"))
        }
        self.role_bus = {
            role: can.Bus(interface="udp_multicast", channel=g, port=port, hop_limit=0)
            for role, g in groups.items()
        }
        self.argv = [
            sys.executable,
            "-P",
            "-m",
            "aebd",
            "run",
            "--vehicle",
            TOYOTA,
            "--transmit",
            "--interface",
            "udp_multicast",
            "--bus-arg",
            f"port={port}",
            *(a for role, g in groups.items() for a in ("--channel-map", f"{role}={g}")),
            "--config",
            daemon_cfg,
        ]
        rx = self.codec.received_messages()
        self.own_ids = {fid for _role, fid in rx}
        self.tracks = self.profile.radar_tracks
        assert self.tracks is not None
        self.track_names = self.tracks.message_names()
        self.periodic = [
            (name, role, fid, max(1, round(self.profile.messages[name].period_s / 0.002)))
            for (role, fid), name in sorted(rx.items(), key=lambda kv: kv[1])
            if name not in self.track_names
        ]
        self.ids = {name: (role, fid) for (role, fid), name in rx.items()}
        wheel = 20.0 / self.profile.params.rolling_radius_m
        self.values: dict[str, float | bool] = {
            "ego_speed_mps": 20.0,
            "ego_accel_mps2": 0.0,
            **{f"wheel_speed_{w}_radps": wheel for w in ("fl", "fr", "rl", "rr")},
            "yaw_rate_radps": 0.0,
            "steering_angle_rad": 0.0,
            "brake_pressure_mpa": 0.0,
            "brake_pedal": False,
            "accel_pedal_pct": 5.0,
            "drive_torque_nm": 50.0,
            "aeb_switch_on": True,
        }
        self._sent: deque[tuple[int, bytes]] = deque(maxlen=64)
        self.gap_i = 0
        self.k = 0
        self.scans = 0
        self.next_scan_ns = 0
        self.name = "scan end (last TRACK_A) -> command"

    def buses(self) -> list[can.BusABC]:
        """Where the commands and AEB_STATUS come (this host's sockets of one port hear
        every channel's frames: :meth:`is_own` tells this process's own apart)."""
        return [self.role_bus["powertrain"]]

    def _send(self, name: str, track: object = None) -> None:
        role, fid = self.ids[name]
        data = self.codec.encode_sensor(name, self.values, track=track).data  # type: ignore[arg-type]
        self._sent.append((fid, bytes(data)))
        self.role_bus[role].send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def is_own(self, arbitration_id: int, data: bytes) -> bool:
        return (arbitration_id, data) in self._sent

    def tick(self) -> None:
        k = self.k
        for name, _role, _fid, every in self.periodic:
            if k % every == 0:
                self._send(name)
        self.k = k + 1

    def probe_ready(self, now_ns: int) -> bool:
        """Every third scan is a probe (sent by :meth:`probe`)."""
        return now_ns >= self.next_scan_ns and (self.scans + 1) % 3 == 0

    def background(self, now_ns: int, may_probe: bool) -> None:
        """The other scans when due (a probe's turn too, while no probe may go out)."""
        if now_ns >= self.next_scan_ns and not (may_probe and (self.scans + 1) % 3 == 0):
            self._scan()

    def _scan(self, clock: Callable[[], int] | None = None) -> int:
        """Send one scan (slot 0: the lead); the instant before its last frame went out."""
        tv = self._track_values
        t_last = 0
        for i, name in enumerate(self.track_names):
            if clock is not None and i == len(self.track_names) - 1:
                t_last = clock()
            if i == 0:
                self._send(name, tv(0, self.gaps[self.gap_i], 0.0, REL_SPEED_MPS, True, False))
            else:
                self._send(name, tv(i, 0.0, 0.0, 0.0, False, False))
        self.scans += 1
        self.next_scan_ns = time.monotonic_ns() + random.randint(40_000_000, 60_000_000)
        return t_last

    def probe(self, clock: Callable[[], int]) -> tuple[int, float]:
        self.gap_i ^= 1
        return self._scan(clock), float("nan")

    def is_command(self, bus: can.BusABC, arbitration_id: int) -> bool:
        return arbitration_id != STATUS_ID and arbitration_id not in self.own_ids

    def close(self) -> None:
        for bus in self.role_bus.values():
            bus.shutdown()
