"""An in-process car for aebd's vehicle-profile runtime: the car's frames on one PairBus per
channel role (through the same profile codec), SIM_CLOCK on every channel, aebd's
BusClockServer answering on the command channel. Faults: a silent channel, lost frames,
corrupted checksums, frozen counters."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import can

from aebd.codec import AebStatus, Encoder, SimClock, decode, load_database
from aebd.config import AebdConfig
from aebd.icd import SIM_CLOCK_ID, STATUS_ID
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import VehicleProfile, load_profile
from aebd.vehicles.codec import DecodedCommand, FrameStatus, ProfileCodec, TrackValues
from hil_sim.pairbus import PairBus

DB = load_database()
TICK_S = 0.002


@dataclass(slots=True)
class World:
    """What the car's sensors see (SI): ego speed, lead (gap, relative speed) or none."""

    ego_speed_mps: float = 20.0
    ego_accel_mps2: float = 0.0
    lead_gap_m: float | None = 60.0
    lead_rel_speed_mps: float = 0.0


@dataclass(slots=True)
class Faults:
    silent_roles: set[str] = field(default_factory=set)  # sensors silent (SIM_CLOCK comes)
    silent: set[str] = field(default_factory=set)  # message names not sent
    lost: set[str] = field(default_factory=set)  # message names sent but lost (counter moves)
    corrupt: set[str] = field(default_factory=set)  # message names: checksum byte flipped
    frozen: set[str] = field(default_factory=set)  # message names: the last frame again


@dataclass(slots=True)
class Answer:
    tick: int
    commands: list[DecodedCommand]
    status: AebStatus | None


class CarBench:
    def __init__(self, profile_name: str, config: AebdConfig | None = None) -> None:
        self.profile = load_profile(profile_name)
        self.car = ProfileCodec(self.profile)  # the car's side: its own counters
        config = config or AebdConfig()
        stages = vehicle_stages(config, DB, self.profile, transmitting=True, bus_clock=True)
        self.cycle = ControlCycle(config, DB, stages=stages)
        self.tx_role = stages[1].role
        self.sim: dict[str, PairBus] = {}
        ours: dict[str, PairBus] = {}
        for role in self.profile.channels:
            self.sim[role], ours[role] = PairBus.pair(role)
        self.server = BusClockServer(self.cycle, ours)
        self.clock = Encoder(DB)
        self.world = World()
        self.faults = Faults()
        self.tick = 0
        self._last: dict[str, bytes] = {}
        #: (role, id, payload) of a genuine frame -> the frames sent in its place (a fuzzer
        #: puts an invalid one before it)
        self.tamper: Callable[[str, int, bytes], list[tuple[str, int, bytes]]] | None = None
        #: extra frames per tick, sent after the genuine ones, before SIM_CLOCK (a fuzzer)
        self.inject: Callable[[int], Iterable[tuple[str, int, bytes]]] | None = None
        self._periods = periods_ticks(self.profile)

    def _send(self, role: str, frame_id: int, data: bytes, sensor: bool = True) -> None:
        if sensor and role in self.faults.silent_roles:
            return  # the channel's sensors are silent; the bench's SIM_CLOCK still comes
        self.sim[role].send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    def step(self) -> Answer:
        """One tick: the due frames on each channel, SIM_CLOCK on each, the answer."""
        k = self.tick
        values = sensor_values(self.profile, self.world)
        for name, role, frame_id, track in due_messages(self.car, self.world, self._periods, k):
            if name in self.faults.silent:
                continue
            data = self.car.encode_sensor(name, values, track=track).data
            if name in self.faults.frozen and name in self._last:
                data = self._last[name]
            self._last[name] = data
            if name in self.faults.corrupt:
                data = data[:-1] + bytes((data[-1] ^ 0x5A,))
            if name in self.faults.lost:
                continue
            if self.tamper is None:
                self._send(role, frame_id, data)
            else:
                for r, i, d in self.tamper(role, frame_id, data):
                    self._send(r, i, d)
        if self.inject is not None:
            for role, frame_id, data in self.inject(k):
                self._send(role, frame_id, data)
        clock = self.clock.encode(SimClock(k, 2000))
        for role in self.profile.channels:
            self._send(role, SIM_CLOCK_ID, clock.data, sensor=False)
        for _ in range(4):
            self.server.poll(0.0)
        commands: list[DecodedCommand] = []
        status = None
        while (m := self.sim[self.tx_role].recv(0.0)) is not None:
            if m.arbitration_id == STATUS_ID:
                st = decode(DB, STATUS_ID, bytes(m.data)).message
                status = st if isinstance(st, AebStatus) else None
                continue
            cmd = self.car.decode_command(self.tx_role, m.arbitration_id, bytes(m.data))
            if cmd is not None:
                assert cmd.status is FrameStatus.OK, cmd
                commands.append(cmd)
        self.tick += 1
        return Answer(k, commands, status)

    def run(self, seconds: float) -> list[Answer]:
        return [self.step() for _ in range(math.ceil(seconds / TICK_S))]

    def close(self) -> None:
        for bus in self.sim.values():
            bus.shutdown()
        self.server.io._bus.shutdown()


def periods_ticks(profile: VehicleProfile) -> dict[str, int]:
    """Each message's period in 2 ms ticks (at least one)."""
    return {n: max(1, round(spec.period_s / TICK_S)) for n, spec in profile.messages.items()}


def sensor_values(profile: VehicleProfile, w: World) -> dict[str, float | bool]:
    """The car's input values (SI) in the world ``w``."""
    wheel = w.ego_speed_mps / profile.params.rolling_radius_m
    lead = w.lead_gap_m is not None
    return {
        "ego_speed_mps": w.ego_speed_mps,
        "ego_accel_mps2": w.ego_accel_mps2,
        "wheel_speed_fl_radps": wheel,
        "wheel_speed_fr_radps": wheel,
        "wheel_speed_rl_radps": wheel,
        "wheel_speed_rr_radps": wheel,
        "yaw_rate_radps": 0.0,
        "steering_angle_rad": 0.0,
        "brake_pressure_mpa": 0.0,
        "brake_pedal": False,
        "accel_pedal_pct": 0.0,
        "drive_torque_nm": 0.0,
        "aeb_switch_on": True,
        "lead_valid": lead,
        "lead_gap_m": w.lead_gap_m if w.lead_gap_m is not None else 0.0,
        "lead_rel_speed_mps": w.lead_rel_speed_mps if lead else 0.0,
        "lead_rel_accel_mps2": 0.0,
    }


def due_messages(
    car: ProfileCodec, w: World, periods: dict[str, int], k: int
) -> list[tuple[str, str, int, TrackValues | None]]:
    """(name, role, id, track) of each message the car sends at tick ``k``: the lead in
    track slot 0 (the other slots empty), or in the one-object lead message."""
    rx = {name: key for key, name in car.received_messages().items()}
    tracks = car.profile.radar_tracks
    track_names = tracks.message_names() if tracks is not None else ()
    out: list[tuple[str, str, int, TrackValues | None]] = []
    for name, (role, frame_id) in sorted(rx.items()):
        if k % periods[name]:
            continue
        track = None
        if name in track_names:
            index = track_names.index(name)
            present = index == 0 and w.lead_gap_m is not None
            track = TrackValues(
                index,
                w.lead_gap_m if present and w.lead_gap_m is not None else 0.0,
                0.0,
                w.lead_rel_speed_mps if present else 0.0,
                present,
                False,
            )
        out.append((name, role, frame_id, track))
    return out
