"""aebd on a car profile as an in-process lockstep endpoint (hil_sim's naturalistic replay).

``attach(buses, config_doc, vehicle)`` is :func:`aebd.runtime.inprocess.attach` for a car:
``buses`` maps each channel role of the profile ``vehicle`` (a shipped name or a file, as
``aebd run --vehicle``) to its bus, and the cycle gets the car's input and output stages
(:func:`aebd.runtime.vehicle_setup.vehicle_stages`, transmitting, bus clock), so what runs
is what ``aebd run --vehicle NAME --transmit --clock bus`` runs: the profile's frames
through its codec, the track selector on a ``[radar_tracks]`` car, the car's own
``[vehicle.params]``. hil_sim loads it by name (``module:function``), never by import.

A bad configuration or profile raises a ``ValueError`` (one line per problem) before
anything is built. The returned pump also has ``shutdown()`` (the car's buses, wrapped).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import can

from aebd.config import parse_config
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.inprocess import _database
from aebd.runtime.multibus import MultiBus
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import load_profile


def attach(
    buses: Mapping[str, can.BusABC],
    config_doc: Mapping[str, object],
    vehicle: str,
    source: str = "<in-process>",
) -> Callable[[], None]:
    """Serve the lockstep protocol on the car's ``buses``; the pump serves one SIM_CLOCK."""
    config = parse_config(config_doc, source=source)
    profile = load_profile(vehicle)
    missing = sorted(set(profile.channels) - set(buses))
    if missing:
        raise ValueError(f"vehicle {profile.name}: no bus for channel role(s) {', '.join(missing)}")
    db = _database()
    stages = vehicle_stages(config, db, profile, transmitting=True, bus_clock=True)
    cycle = ControlCycle(config, db, stages=stages)
    bus = MultiBus(buses, cycle.tx_role)
    return _Pump(BusClockServer(cycle, bus), bus)


class _Pump:
    """``pump()`` serves one SIM_CLOCK; ``shutdown()`` closes the car's buses (the caller
    may call it once it is done; the buses' own ends are the caller's)."""

    def __init__(self, server: BusClockServer, bus: MultiBus) -> None:
        self.server = server
        self.bus = bus

    def __call__(self) -> None:
        self.server.poll(0.0)

    def shutdown(self) -> None:
        self.bus.shutdown()
