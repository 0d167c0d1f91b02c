"""One run of one scenario on an open bus, and writing its outputs (report, figure)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import can

from aebd.codec import AebDatabase
from aebd.icd import BRAKE_CMD_ID, STATUS_ID
from aebd.logs import Recorder
from aebd.vehicles import VehicleProfile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.car_channels import CarLink, Channels
from hil_sim.lockstep_runner import DEFAULT_OPTIONS, LockstepOptions, run_lockstep
from hil_sim.realtime_runner import run_realtime
from hil_sim.report import build_report
from hil_sim.runlog import RunLog
from hil_sim.scenario import Scenario
from hil_sim.simulation import Simulation
from hil_sim.vehicle_frames import vehicle_scenario

Mode = Literal["lockstep", "realtime"]
RECEIVE_IDS = (BRAKE_CMD_ID, STATUS_ID)


@dataclass(slots=True)
class RunResult:
    sim: Simulation
    log: RunLog
    report: dict[str, Any]


def run_scenario(
    scenario: Scenario,
    bus: can.BusABC | Channels,
    mode: Mode = "lockstep",
    bus_name: str = "",
    db: AebDatabase | None = None,
    after_clock: Callable[[], object] | None = None,
    recorder: Recorder | None = None,
    options: LockstepOptions = DEFAULT_OPTIONS,
    progress: Callable[[int], None] | None = None,
    controller_alive: Callable[[], bool] | None = None,
    vehicle: VehicleProfile | None = None,
    codec: ProfileCodec | None = None,
    on_start: Callable[[Simulation], None] | None = None,
) -> RunResult:
    """One run; with ``vehicle`` (a car profile, ``bus`` the :class:`Channels` of its
    roles) the car's own frames on its channels and the plant on the car's parameters.
    ``on_start(sim)``: the simulation, before the first tick (a live truth feed)."""
    car: CarLink | None = None
    sc = vehicle_scenario(scenario, vehicle) if vehicle is not None else scenario
    sim = new_simulation(sc, db)
    try:
        if vehicle is not None:
            car = CarLink(sim, vehicle, codec if codec is not None else ProfileCodec(vehicle))
        if on_start is not None:
            on_start(sim)
        log, late = _run(
            sim,
            bus,
            mode,
            bus_name,
            after_clock,
            recorder,
            options,
            progress,
            controller_alive,
            car,
        )
    finally:
        if sim.world is not None:
            sim.world.close()
    report = _report(sim, log)
    if mode == "realtime":
        report["late_ticks"] = late
    if car is not None:
        report["vehicle"] = car.profile.name
        report["radar_scans"] = car.frames.scans
    return RunResult(sim, log, report)


def _report(sim: Simulation, log: RunLog) -> dict[str, Any]:
    if sim.world is None:
        return build_report(sim, log)
    from hil_sim.traffic.metrics import long_run_report
    from hil_sim.traffic.simulation import traffic_report

    report = build_report(sim, log) if sim.trace_every == 1 else long_run_report(sim, log)
    report.update(traffic_report(sim, log) or {})
    return report


def new_simulation(scenario: Scenario, db: AebDatabase | None = None) -> Simulation:
    """The scenario's simulation: SUMO traffic's when it has a ``[traffic]`` table."""
    if scenario.traffic is None:
        return Simulation(scenario, db)
    from hil_sim.traffic.simulation import traffic_simulation  # the traffic extra

    return traffic_simulation(scenario, db)


def _run(
    sim: Simulation,
    bus: can.BusABC | Channels,
    mode: Mode,
    bus_name: str,
    after_clock: Callable[[], object] | None,
    recorder: Recorder | None,
    options: LockstepOptions,
    progress: Callable[[int], None] | None,
    controller_alive: Callable[[], bool] | None,
    car: CarLink | None,
) -> tuple[RunLog, int]:
    late = 0
    if mode == "lockstep":
        log = run_lockstep(
            sim,
            bus,
            options,
            after_clock=after_clock,
            recorder=recorder,
            bus_name=bus_name,
            progress=progress,
            controller_alive=controller_alive,
            car=car,
        )
    else:
        log, late = run_realtime(
            sim,
            bus,
            recorder=recorder,
            bus_name=bus_name,
            startup_timeout_s=options.startup_timeout_s,
            progress=progress,
            car=car,
        )
    return log, late


def write_report(report: dict[str, Any], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
