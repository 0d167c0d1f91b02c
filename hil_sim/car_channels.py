"""A car's several CAN channels on the simulator's side: one bus per channel role.

:class:`Channels` holds the open buses by role, in the profile's order, and which one
carries the controller's command (the channel of the profile's ``[outputs]``; aebd sends
its lockstep AEB_STATUS there too). :class:`CarLink` is what a runner needs of a vehicle
profile: the car's frames of each tick (:class:`hil_sim.vehicle_frames.VehicleFrames`),
the command channel, and the decoder of the answer
(:class:`hil_sim.runlog.ProfileControllerFrames`). :func:`open_channels` opens one bus per
role with the same interface and bus arguments, each on its own channel (udp_multicast:
``aebd.runtime.bus.open_bus`` makes each socket hear only its own group, so the roles may
share a port).

The ICD bus is the one-channel case: :meth:`Channels.single`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import can

from aebd.codec import AebDatabase, CanFrame
from aebd.icd import STATUS_ID
from aebd.runtime.bus import BusOpenError, open_bus
from aebd.vehicles import VehicleProfile
from aebd.vehicles.channels import channel_names
from aebd.vehicles.channels import parse_channel_map as parse_vehicle_channel_map
from aebd.vehicles.codec import ProfileCodec
from hil_sim.pairbus import PairBus
from hil_sim.runlog import ProfileControllerFrames, RunLog
from hil_sim.simulation import Simulation
from hil_sim.vehicle_frames import VehicleFrames

ICD_ROLE = "bus"


@dataclass(slots=True)
class Channels:
    """The simulator's open buses by channel role (send order) and the command's role."""

    buses: dict[str, can.BusABC]
    command_role: str

    @classmethod
    def single(cls, bus: can.BusABC, role: str = ICD_ROLE) -> Channels:
        return cls({role: bus}, role)

    @property
    def command_bus(self) -> can.BusABC:
        return self.buses[self.command_role]

    def shutdown(self) -> None:
        for bus in self.buses.values():
            bus.shutdown()


def command_role(profile: VehicleProfile) -> str:
    """The channel role of the profile's outputs (aebd sends them all on one channel)."""
    roles = [profile.messages[o.message].channel for o in profile.outputs.values()]
    return roles[0] if roles else next(iter(profile.channels))


def parse_channel_map(items: Iterable[str], profile: VehicleProfile) -> dict[str, str]:
    """``["radar=vcan1", ...]`` -> role -> channel for every role of ``profile`` (the
    profile's ``default_channel`` where not given); :class:`ChannelMapError` on a bad item."""
    return channel_names(profile, parse_vehicle_channel_map(items, profile))


def receive_ids(profile: VehicleProfile, codec: ProfileCodec, role: str) -> list[int]:
    """What the simulator listens to on ``role``: the outputs there, and AEB_STATUS on the
    command channel."""
    ids = sorted({fid for r, fid in codec.output_ids() if r == role})
    if role == command_role(profile):
        ids.append(STATUS_ID)
    return ids


def open_channels(
    profile: VehicleProfile,
    codec: ProfileCodec,
    interface: str,
    channel_of: Mapping[str, str],
    bus_args: Mapping[str, object],
) -> Channels:
    """One bus per role of ``profile``; :class:`BusOpenError` (one line) if one fails, the
    ones already open are shut down."""
    buses: dict[str, can.BusABC] = {}
    try:
        for role in profile.channels:
            buses[role] = open_bus(
                interface, channel_of[role], bus_args, receive_ids(profile, codec, role)
            )
    except BusOpenError:
        for bus in buses.values():
            bus.shutdown()
        raise
    return Channels(buses, command_role(profile))


def pair_channels(
    profile: VehicleProfile, codec: ProfileCodec, name: str
) -> tuple[Channels, dict[str, can.BusABC]]:
    """In process: one :class:`~hil_sim.pairbus.PairBus` pair per role of ``profile``, the
    simulator's ends filtered like :func:`open_channels` (its :class:`Channels`) and the
    controller's ends by role (no filters: the controller sets its own)."""
    sim_side: dict[str, can.BusABC] = {}
    ctl_side: dict[str, can.BusABC] = {}
    for role in profile.channels:
        sim_side[role], ctl_side[role] = PairBus.pair(f"{name}:{role}")
        sim_side[role].set_filters(
            [
                {"can_id": i, "can_mask": 0x7FF, "extended": False}
                for i in receive_ids(profile, codec, role)
            ]
        )
    return Channels(sim_side, command_role(profile)), ctl_side


class CarLink:
    """A vehicle profile as a runner sees it: the car's frames, the command's channel and
    the answer's decoder (one :class:`ProfileCodec` for the run)."""

    def __init__(self, sim: Simulation, profile: VehicleProfile, codec: ProfileCodec) -> None:
        self.profile = profile
        self.codec = codec
        self.frames = VehicleFrames(sim, profile, codec)
        self.command_role = command_role(profile)
        self.roles = tuple(profile.channels)

    def tick_frames(self) -> list[tuple[str, CanFrame]]:
        return self.frames.frames()

    def answers(self, db: AebDatabase, log: RunLog) -> ProfileControllerFrames:
        return ProfileControllerFrames(db, log, self.codec, self.command_role)
