"""An episode on a vehicle profile, open or closed loop, through hil_sim's lockstep runner.

The episode is hil_sim's world (:class:`~hil_sim.naturalistic.world.ReplayWorld`): the
recorded lead, the ego recorded (open loop) or hil_sim's plant driven by the driver model
(closed loop). The frames are the profile's, made by the simulator's own builders: the ICD
bus (:meth:`Simulation.sensor_frames`), or a car's (:class:`hil_sim.car_channels.CarLink`:
the Toyota's 16 radar tracks from the clutter model with the lead as one of them, the
Kona's SCC11 from the radar model), on one in-process pair bus per channel role. The
controller is in process, the plugin ``controller`` found by name (``aebd``:
:func:`aebd.runtime.inprocess.attach`): on the ICD bus ``attach(bus, config_doc)``, on a
car ``attach(buses, config_doc, vehicle=NAME)`` with one bus per channel role, as
``hil_sim campaign`` runs a car profile.

:func:`run_loop` returns what the controller did as a :class:`ShadowRun` (so that the
events and rates are those of the open loop on the ICD bus) and the world as it ran, as an
:class:`Episode` (closed loop: the simulated gap and ego, at 10 ms).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Final, cast

import can
import numpy as np

from aebd.codec import AebDatabase, load_database
from aebd.icd import STATUS_TICK_MODULO, AebState
from aebd.vehicles import VehicleProfile, load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.campaign.controller import load_controller
from hil_sim.car_channels import CarLink, Channels, command_role
from hil_sim.lockstep_runner import run_lockstep
from hil_sim.naturalistic.episode import Episode
from hil_sim.naturalistic.shadow import ShadowError, ShadowRun
from hil_sim.naturalistic.world import DriverModelParams, ReplayWorld, trajectories
from hil_sim.pairbus import PairBus
from hil_sim.report import arrays
from hil_sim.runlog import RunLog
from hil_sim.scenario import Scenario, parse_scenario
from hil_sim.simulation import Simulation
from hil_sim.vehicle_frames import vehicle_scenario

#: ``--profile`` names: the ICD bus and the two shipped cars.
PROFILES: Final = {"icd": "icd", "toyota": "toyota_rav4_2017", "kona": "hyundai_kona_ev_2019"}
#: The world as it ran is kept every this many ticks (10 ms).
WORLD_EVERY: Final = 5

VehicleAttach = Callable[..., Callable[[], None]]


def profile_name(name: str) -> str:
    """A ``--profile`` name (icd, toyota, kona) or a profile's own name; ValueError if
    neither."""
    if name in PROFILES:
        return PROFILES[name]
    if name in PROFILES.values():
        return name
    raise ValueError(f"profile {name!r}: unknown (known: {', '.join(PROFILES)})")


def replay_scenario(ep: Episode, sensor_period_s: float, closed: bool = True) -> Scenario:
    """The scenario an episode runs in: its length, the recorded start, an exact radar at
    the campaign's sensor period (the recording is itself a sensor's). In the open loop the
    plant's motion is thrown away every tick (the recorded ego replaces it): its ABS and
    suspension are off there, which only saves their time."""
    v0 = max(float(ep.ego_speed_mps[0]), 0.0)
    off = {} if closed else {"abs": {"enabled": False}, "suspension": {"enabled": False}}
    sc = parse_scenario(
        {
            **off,
            "duration_s": 1.0,
            "ego": {"speed_mps": v0},
            "lead": {
                "speed_mps": max(float(ep.lead_speed_mps[0]), 0.0),
                "gap_m": float(ep.gap_m[0]),
            },
            "radar": {"rate_hz": min(1.0 / sensor_period_s, 500.0)},
        },
        ep.name,
    )
    return dataclasses.replace(sc, duration_s=ep.duration_s, description="naturalistic replay")


@dataclass(frozen=True, slots=True)
class LoopRun:
    run: ShadowRun
    world: Episode  # the world as it ran (closed loop: simulated ego and gap)
    collision: bool
    impact_speed_mps: float
    accel_mps2: np.ndarray  # the ego's per tick (as hil_sim/report.py's jerk takes it)
    speed_mps: np.ndarray


def run_loop(
    ep: Episode,
    controller_doc: Mapping[str, object],
    profile: str = "icd",
    closed: bool = False,
    controller: str = "aebd",
    sensor_period_s: float = 0.01,
    driver_params: DriverModelParams | None = None,
    db: AebDatabase | None = None,
) -> LoopRun:
    """Run ``ep`` on ``profile`` (see the module docstring); :class:`ShadowError` (one
    line) if the controller stopped answering."""
    db = db or load_database()
    name = profile_name(profile)
    vehicle: VehicleProfile | None = None if name == "icd" else load_profile(name)
    sc = replay_scenario(ep, sensor_period_s, closed)
    sim = Simulation(vehicle_scenario(sc, vehicle) if vehicle is not None else sc, db)
    world = ReplayWorld(trajectories(ep), closed, driver_params)
    sim.world = world
    world.start(sim)
    car = CarLink(sim, vehicle, ProfileCodec(vehicle)) if vehicle is not None else None
    pairs: dict[str, tuple[PairBus, PairBus]] = {}
    pump: Callable[[], None] | None = None
    try:
        if vehicle is None:
            sim_bus, ctl_bus = pairs.setdefault("icd", PairBus.pair(f"loop-{ep.name}"))
            pump = load_controller(controller)(ctl_bus, controller_doc)
            bus: can.BusABC | Channels = sim_bus
        else:
            for role in vehicle.channels:
                pairs[role] = PairBus.pair(f"loop-{ep.name}-{role}")
            attach = cast(VehicleAttach, load_controller(controller))
            pump = attach({r: p[1] for r, p in pairs.items()}, controller_doc, vehicle=vehicle.name)
            bus = Channels({r: p[0] for r, p in pairs.items()}, command_role(vehicle))
        log = run_lockstep(sim, bus, after_clock=pump, bus_name="pair", car=car)
    finally:
        close = getattr(pump, "close", None) if pump is not None else None
        if callable(close):
            close()
        for a, b in pairs.values():
            a.shutdown()
            b.shutdown()
    if log.error:
        raise ShadowError(f"{ep.name}: {log.error}")
    return _loop_run(ep, sim, log)


def _loop_run(ep: Episode, sim: Simulation, log: RunLog) -> LoopRun:
    a = arrays(sim.trace)
    t = a["t_s"]
    n = t.size
    m = (n + STATUS_TICK_MODULO - 1) // STATUS_TICK_MODULO
    state = np.full(m, int(AebState.STANDBY), dtype=np.int8)
    fcw = np.zeros(m, dtype=bool)
    ttc = np.full(m, np.inf)
    flags = np.zeros(m, dtype=np.int16)
    for tick, st in zip(log.status_ticks, log.statuses, strict=True):
        s = tick // STATUS_TICK_MODULO
        if s < m:
            state[s], fcw[s], ttc[s], flags[s] = st.state, st.fcw, st.ttc_star_s, st.fault_flags
    run = ShadowRun(
        t - t[0],
        a["pressure_cmd_mpa"],
        a["req_active"] > 0.5,
        a["mode"].astype(np.int8),
        (t - t[0])[::STATUS_TICK_MODULO],
        state,
        fcw,
        ttc,
        flags,
    )
    k = slice(None, None, WORLD_EVERY)
    world = Episode(
        ep.name,
        t[k],
        a["gap_m"][k],
        a["ego_speed_mps"][k],
        a["ego_accel_mps2"][k],
        a["lead_speed_mps"][k],
        a["lead_accel_mps2"][k],
    )
    return LoopRun(
        run,
        world,
        bool(sim.collision),
        float(sim.impact_speed_mps),
        a["ego_accel_mps2"],
        a["ego_speed_mps"],
    )
