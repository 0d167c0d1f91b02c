"""In-process closed loop: hil_sim's lockstep runner + aebd's BusClockServer on one bus.

Tests may import both sides (tests are not hil_sim). The daemon side is pumped in the same
thread through the runner's ``after_clock`` hook, deterministically. The bus is hil_sim's
:class:`~hil_sim.pairbus.PairBus` (fast, single thread), or python-can's ``virtual`` bus with
``bus="virtual"`` (the real python-can path; both give the same commands bit for bit).
"""

from __future__ import annotations

import uuid
from typing import Any, Literal

import can

from aebd.codec import load_database
from aebd.config import parse_config
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.multibus import MultiBus
from aebd.runtime.vehicle_setup import vehicle_stages
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.car_channels import Channels, command_role, receive_ids
from hil_sim.pairbus import PairBus
from hil_sim.scenario import Scenario, load_scenario
from hil_sim.session import RunResult, run_scenario
from hil_sim.spawn import controller_config

DB = load_database()


InProcessBus = Literal["pair", "virtual"]


def open_bus_pair(bus: InProcessBus = "pair") -> tuple[can.BusABC, can.BusABC, str]:
    """(simulator side, controller side, name) of a fresh in-process bus."""
    if bus == "pair":
        sim_pair, aebd_pair = PairBus.pair("cl")
        return sim_pair, aebd_pair, "pair:cl"
    channel = f"cl-{uuid.uuid4().hex}"
    sim_bus = can.Bus(interface="virtual", channel=channel)
    aebd_bus = can.Bus(interface="virtual", channel=channel)
    return sim_bus, aebd_bus, f"virtual:{channel}"


def run_in_process(
    scenario: Scenario | str,
    aebd_doc: dict[str, Any] | None = None,
    bus: InProcessBus = "pair",
) -> RunResult:
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    config = parse_config(controller_config(sc, aebd_doc or {}), source="<test>")
    sim_bus, aebd_bus, bus_name = open_bus_pair(bus)
    try:
        server = BusClockServer(ControlCycle(config, DB), aebd_bus)
        return run_scenario(
            sc,
            sim_bus,
            "lockstep",
            bus_name=bus_name,
            db=DB,
            after_clock=lambda: server.poll(0.0),
        )
    finally:
        sim_bus.shutdown()
        aebd_bus.shutdown()


def run_vehicle_in_process(
    scenario: Scenario | str,
    vehicle: str,
    aebd_doc: dict[str, Any] | None = None,
) -> RunResult:
    """``scenario`` on a car profile: one PairBus pair per channel role, aebd's
    BusClockServer on all of them with the car's stages (transmitting, bus clock)."""
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    profile = load_profile(vehicle)
    codec = ProfileCodec(profile)
    config = parse_config(controller_config(sc, aebd_doc or {}, icd_radar=False), source="<test>")
    sim_side: dict[str, can.BusABC] = {}
    aebd_side: dict[str, can.BusABC] = {}
    for role in profile.channels:
        sim_side[role], aebd_side[role] = PairBus.pair(role)
        sim_side[role].set_filters(
            [
                {"can_id": i, "can_mask": 0x7FF, "extended": False}
                for i in receive_ids(profile, codec, role)
            ]
        )
    aebd_bus = MultiBus(aebd_side, command_role(profile))
    try:
        stages = vehicle_stages(config, DB, profile, transmitting=True, bus_clock=True)
        server = BusClockServer(ControlCycle(config, DB, stages=stages), aebd_bus)
        return run_scenario(
            sc,
            Channels(sim_side, command_role(profile)),
            "lockstep",
            bus_name="pair:" + ",".join(profile.channels),
            db=DB,
            after_clock=lambda: server.poll(0.0),
            vehicle=profile,
            codec=codec,
        )
    finally:
        for bus in sim_side.values():
            bus.shutdown()
        aebd_bus.shutdown()


def describe(result: RunResult) -> str:
    """What the controller did, for assertion messages: states, pressures, TTC*."""
    rep = result.report
    tr = result.sim.trace
    log = result.log
    lines = [
        f"state sequence: {rep['state_sequence']}",
        f"first brake {rep['first_brake_request_s']} s, FULL {rep['first_full_s']} s, "
        f"FULL off {rep['full_release_s']} s, peak cmd {rep['peak_pressure_cmd_mpa']} MPa, "
        f"peak decel {rep['peak_decel_mps2']} (lead {rep['lead_peak_decel_mps2']}) m/s^2, "
        f"min gap {rep['min_gap_m']} m, collision {rep['collision']}",
    ]
    samples = []
    for k, st in zip(log.status_ticks, log.statuses, strict=True):
        if k % 250 == 0 and k < len(tr.t_s):
            samples.append(
                f"t={tr.t_s[k]:.1f}: state={st.state} ttc*={st.ttc_star_s:.1f} "
                f"p_cmd={tr.pressure_cmd_mpa[k]:.2f} a={tr.ego_accel_mps2[k]:.2f}"
            )
    return "\n".join(lines + samples)
