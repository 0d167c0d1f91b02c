"""A vehicle profile at run time: which stages the cycle gets, and which channel is which.

- The ``icd`` profile is the project's own bus. It runs through the ICD's codec
  (:mod:`aebd.codec`, compiled in the release build), which the profile describes exactly;
  `tests/vehicles/` checks that the two agree frame for frame. So behaviour and bytes on the
  ICD bus are unchanged.
- Any other profile runs through its profile codec:
  :func:`vehicle_stages` gives the cycle the car's input and output stages.
- **Channels.** :func:`channel_names` gives each of the profile's channel roles
  (``powertrain``, ``radar``, ...) its interface channel: the profile's default, or the
  one from ``--channel-map ROLE=NAME``. :func:`parse_channel_map` reads those options,
  with a one-line error for a bad one.
"""

from __future__ import annotations

from collections.abc import Mapping

import can

from aebd.codec import AebDatabase
from aebd.config import AebdConfig
from aebd.icd import SIM_CLOCK_ID
from aebd.runtime.bus import BusOpenError, open_bus
from aebd.runtime.multibus import MultiBus
from aebd.runtime.vehicle_inputs import VehicleInputStage
from aebd.runtime.vehicle_outputs import VehicleOutputStage
from aebd.vehicles import VehicleProfile
from aebd.vehicles.codec import ProfileCodec

#: The profile of the project's own bus (the default).
ICD_PROFILE = "icd"


def is_icd(profile: VehicleProfile | None) -> bool:
    return profile is None or profile.name == ICD_PROFILE


def vehicle_stages(
    config: AebdConfig,
    db: AebDatabase,
    profile: VehicleProfile,
    *,
    transmitting: bool,
    bus_clock: bool,
) -> tuple[VehicleInputStage, VehicleOutputStage]:
    """The input and output stages of a car profile for :class:`ControlCycle`.

    ``transmitting``: frames with our outputs' ids are impersonation (in shadow mode the
    car's own ECU sends them). ``bus_clock``: a simulation; the ICD's AEB_STATUS is sent for
    the bench where the profile has no status message."""
    codec = ProfileCodec(profile)
    inputs = VehicleInputStage(
        codec,
        config.plausibility,
        transmitting=transmitting,
        lead_consistency=config.lead_consistency,
        control_period_s=config.controller.algorithm.control_period_s,
    )
    return inputs, VehicleOutputStage(codec, db, icd_status=bus_clock)


def open_vehicle_buses(
    codec: ProfileCodec,
    interface: str,
    names: Mapping[str, str],
    bus_args: Mapping[str, object],
    tx_role: str,
    transmitting: bool,
) -> MultiBus:
    """One bus per channel role (``names``: role -> channel), each with receive filters
    for the ids the profile reads there and SIM_CLOCK (and, when transmitting, our own
    outputs' ids on the command channel: someone else sending them is impersonation);
    :class:`BusOpenError` (one line, naming the role) if any cannot be opened."""
    wanted: dict[str, set[int]] = {role: {SIM_CLOCK_ID} for role in names}
    for role, frame_id in codec.received_messages():
        wanted.setdefault(role, {SIM_CLOCK_ID}).add(frame_id)
    if transmitting:
        for role, frame_id in codec.output_ids():
            wanted.setdefault(role, {SIM_CLOCK_ID}).add(frame_id)
    opened: dict[str, can.BusABC] = {}
    try:
        for role, name in names.items():
            try:
                opened[role] = open_bus(interface, name, bus_args, sorted(wanted[role]))
            except BusOpenError as err:
                raise BusOpenError(f"channel role {role!r}: {err}") from None
    except BusOpenError:
        for bus in opened.values():
            bus.shutdown()
        raise
    return MultiBus(opened, tx_role, names)
