"""The closed-loop engine: spawn ``aebd run --clock bus`` on a fresh bus, run, stop it.

Talks to the daemon only over the bus. The daemon's configuration is the ``--aebd-config``
file (if any) with the scenario's own ``[aebd]`` settings on top (e.g. the radar period of a
20 Hz radar), written to a temporary TOML file. With a car profile aebd gets ``--vehicle``,
``--transmit`` and one channel per role (``--channel-map``), the simulator one bus per role.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from aebd.codec import AebDatabase
from aebd.runtime.bus import BusOpenError, open_bus
from aebd.vehicles import VehicleProfile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.buses import BusSpec, VehicleBusSpec, default_bus, default_vehicle_buses
from hil_sim.car_channels import Channels, open_channels
from hil_sim.lockstep_runner import DEFAULT_OPTIONS, LockstepOptions
from hil_sim.scenario import Scenario
from hil_sim.session import RECEIVE_IDS, Mode, RunResult, run_scenario, write_report
from hil_sim.spawn import Daemon, controller_config
from hil_sim.vehicle_frames import check_vehicle_scenario


class ClosedLoopError(RuntimeError):
    """One line: why the closed loop could not run."""


@dataclass(slots=True)
class ClosedLoopResult:
    result: RunResult | None
    bus: BusSpec | VehicleBusSpec
    bus_reason: str
    daemon_problem: str | None
    report_path: Path | None
    plot_path: Path | None
    daemon_log: Path
    daemon_tail: str = ""
    mcap_path: Path | None = None


def read_aebd_config(path: Path | None) -> dict[str, Any]:
    if path is None:
        return {}
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise ClosedLoopError(f"{path}: cannot read: {e.strerror or e}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ClosedLoopError(f"{path}: not valid TOML: {e}") from None


def run_closed_loop(
    scenario: Scenario,
    out_dir: Path,
    aebd_config: dict[str, Any] | None = None,
    bus: BusSpec | VehicleBusSpec | None = None,
    mode: Mode = "lockstep",
    options: LockstepOptions = DEFAULT_OPTIONS,
    plot: bool = True,
    db: AebDatabase | None = None,
    tag: str = "",
    vehicle: VehicleProfile | None = None,
    vehicle_arg: str | None = None,
    mcap: Path | None = None,
    telemetry: Any = None,
) -> ClosedLoopResult:
    """``vehicle``: a car profile; aebd is spawned with ``--vehicle vehicle_arg`` (the name
    or file it was read from; default its name), ``--transmit`` and one ``--channel-map``
    per role, on one bus per role. A scenario fault the car cannot carry is a
    :class:`VehicleFaultError` before anything is spawned. ``mcap``: aebd records with
    ``--record-mcap``, merged with the plant's truth into this file (hil_sim.mcap_out).
    ``telemetry``: ``(aebd's [HOST:]PORT, the truth feed)``: aebd serves its telemetry there,
    the :class:`hil_sim.live_truth.TruthFeed` the plant's truth."""
    codec: ProfileCodec | None = None
    spec: BusSpec | VehicleBusSpec
    if vehicle is not None:
        codec = ProfileCodec(vehicle)
        check_vehicle_scenario(scenario, vehicle, codec)
        if bus is None:
            spec, why = default_vehicle_buses(list(vehicle.channels))
        else:
            spec, why = bus, "given on the command line"
    elif bus is None:
        spec, why = default_bus()
    else:
        spec, why = bus, "given on the command line"
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = scenario.name + (f"-{tag}" if tag else "")
    if vehicle is not None:
        stem += f"-{vehicle.name}"
    doc = controller_config(scenario, aebd_config or {}, icd_radar=vehicle is None)
    daemon_log = out_dir / f"{stem}.aebd.log"
    aebd_mcap = out_dir / f"{stem}.aebd.mcap" if mcap is not None else None
    daemon = Daemon(
        spec,
        "bus" if mode == "lockstep" else "monotonic",
        daemon_log,
        doc or None,
        out_dir / f"{stem}.aebd.toml",
        vehicle=(vehicle_arg or vehicle.name) if vehicle is not None else None,
        extra=(("--record-mcap", str(aebd_mcap)) if aebd_mcap is not None else ())
        + (("--telemetry", telemetry[0]) if telemetry is not None else ()),
    )
    result: RunResult | None = None
    try:
        sim_bus: can.BusABC | Channels
        try:
            if isinstance(spec, VehicleBusSpec):
                assert vehicle is not None and codec is not None
                sim_bus = open_channels(
                    vehicle, codec, spec.interface, spec.channels, spec.bus_args
                )
            else:
                sim_bus = open_bus(spec.interface, spec.channel, spec.bus_args, RECEIVE_IDS)
        except BusOpenError as e:
            raise ClosedLoopError(str(e)) from None
        try:
            result = run_scenario(
                scenario,
                sim_bus,
                mode,
                bus_name=spec.describe(),
                db=db,
                options=options,
                controller_alive=daemon.alive,
                vehicle=vehicle,
                codec=codec,
                on_start=telemetry[1].on_start if telemetry is not None else None,
                progress=telemetry[1].progress if telemetry is not None else None,
            )
        finally:
            sim_bus.shutdown()
    finally:
        died = not daemon.alive()
        problem = daemon.stop()
        if died and problem is None:
            problem = f"aebd exited during the run (see {daemon_log})"
    report_path = plot_path = None
    if result is not None:
        result.report["daemon_problem"] = problem
        report_path = out_dir / f"{stem}.json"
        write_report(result.report, report_path)
        if plot:
            from hil_sim.plot import plot_run

            plot_path = out_dir / f"{stem}.png"
            plot_run(result.sim, result.log, plot_path)
    tail = daemon.tail(5) if result is None or result.log.error else ""
    mcap_path = None
    if mcap is not None and aebd_mcap is not None and result is not None:
        _write_mcap(mcap, aebd_mcap, result)
        mcap_path = mcap
    return ClosedLoopResult(
        result, spec, why, problem, report_path, plot_path, daemon_log, tail, mcap_path
    )


def _write_mcap(path: Path, aebd_mcap: Path, result: RunResult) -> None:
    """aebd's recording and the plant's truth in one file; aebd's own file removed."""
    from aebd.telemetry.sinks import TelemetryError
    from hil_sim.mcap_out import recorded_messages, truth_messages, write_mcap

    try:
        recorded = recorded_messages(aebd_mcap) if aebd_mcap.exists() else iter(())
        write_mcap(path, recorded, truth_messages(result.sim.trace))
    except TelemetryError as e:
        raise ClosedLoopError(str(e)) from None
    finally:
        aebd_mcap.unlink(missing_ok=True)
