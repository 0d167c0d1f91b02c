"""aebd as an in-process lockstep endpoint: the ``hil_sim.controllers`` plugin ``aebd``.

``attach(bus, config_doc)`` validates the configuration document (the TOML tables of
``etc/aebd.toml``, as a dict), builds a :class:`~aebd.runtime.cycle.ControlCycle` and a
:class:`~aebd.runtime.bus_clock.BusClockServer` on ``bus`` and returns the pump: call it after
every SIM_CLOCK frame sent on the peer endpoint (the lockstep runner's ``after_clock`` hook);
it serves at most one tick (``server.poll(0.0)``), in the caller's thread. ``pump.close()``
after the run shuts down what the plugin opened itself.

**Car profiles.** ``attach(buses, config_doc, vehicle="toyota_rav4_2017")``: ``buses`` maps
each of the profile's channel roles to its bus, and the cycle gets the car's input and
output stages, exactly as ``aebd run --clock bus --vehicle NAME --transmit`` builds them
(:func:`aebd.runtime.vehicle_setup.vehicle_stages`, the roles behind one
:class:`~aebd.runtime.multibus.MultiBus` sending on the profile's command channel). The
configuration is the same document a car would run; the profile only chooses the frames.
``vehicle="icd"`` (or None) is the ICD bus: ``bus`` one bus, or a mapping of one.

This is how ``hil_sim campaign`` runs thousands of runs in process without importing the
controller: it looks the plugin up by name (``importlib.metadata`` entry points, group
``hil_sim.controllers``, registered in ``pyproject.toml``) and only ever sees a
``can.BusABC`` (or one per channel role) and a callable; it still talks to the controller
over the bus. The commands are bit for bit those of ``aebd run --clock bus`` in a separate
process.

A bad configuration raises :class:`aebd.config.ConfigError` (a ``ValueError``; one line per
problem, ``SOURCE: section.key = value: reason``) and a bad profile or channel set a
``ValueError`` of one line, before anything is built.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import cache

import can

from aebd.codec import AebDatabase, load_database
from aebd.config import parse_config
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.multibus import MultiBus
from aebd.runtime.vehicle_setup import is_icd, vehicle_stages
from aebd.vehicles import ProfileError, VehicleProfile, load_profile


@cache
def _database() -> AebDatabase:
    """The project's DBC, loaded once per process (read-only: shared by every run)."""
    return load_database()


@cache
def _profile(name: str) -> VehicleProfile:
    """A car profile by name or file, loaded once per process; a bad one: one line."""
    try:
        return load_profile(name)
    except ProfileError as e:
        raise ValueError(f"vehicle {name!r}: {e.errors[0] if e.errors else e}") from None


def attach(
    bus: can.BusABC | Mapping[str, can.BusABC],
    config_doc: Mapping[str, object],
    source: str = "<in-process>",
    vehicle: str | None = None,
) -> Callable[[], None]:
    """Serve the lockstep protocol on ``bus`` (with ``vehicle``, a car profile: one bus per
    channel role); the returned pump serves one SIM_CLOCK."""
    config = parse_config(config_doc, source=source)
    profile = _profile(vehicle) if vehicle is not None else None
    if profile is None or is_icd(profile):
        if isinstance(bus, Mapping):
            if len(bus) != 1:
                raise ValueError(f"the ICD bus is one channel, got roles {sorted(bus)}")
            bus = next(iter(bus.values()))
        server = BusClockServer(ControlCycle(config, _database()), bus)
    else:
        if not isinstance(bus, Mapping) or set(bus) != set(profile.channels):
            got = sorted(bus) if isinstance(bus, Mapping) else "one bus"
            raise ValueError(
                f"vehicle {profile.name}: needs one bus per channel role "
                f"{sorted(profile.channels)}, got {got}"
            )
        stages = vehicle_stages(config, _database(), profile, transmitting=True, bus_clock=True)
        multi = MultiBus({role: bus[role] for role in profile.channels}, stages[1].role)
        server = BusClockServer(ControlCycle(config, _database(), stages=stages), multi)
        return _Pump(server, multi)
    return _Pump(server, None)


class _Pump:
    """Serves one SIM_CLOCK per call; ``close()`` shuts down what the plugin opened itself
    (a car's MultiBus over the caller's buses; the caller's buses stay the caller's)."""

    __slots__ = ("_own", "_server")

    def __init__(self, server: BusClockServer, own: can.BusABC | None) -> None:
        self._server = server
        self._own = own

    def __call__(self) -> None:
        self._server.poll(0.0)

    def close(self) -> None:
        if self._own is not None:
            self._own.shutdown()
