"""``hil_sim run``: one scenario against a controller already on the bus (ICD command line);
``--vehicle NAME|FILE`` sends that car's frames on its channels (``--channel-map``)."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

import can

from aebd.logs import LogError, open_recorder
from aebd.runtime.bus import BusArgError, BusOpenError, add_bus_arguments, open_bus, parse_bus_args
from aebd.vehicles.channels import ChannelMapError
from aebd.vehicles.codec import ProfileCodec
from hil_sim.car_channels import Channels, command_role, open_channels, parse_channel_map
from hil_sim.cli.common import (
    EXIT_FAIL,
    EXIT_USAGE,
    VehicleArgError,
    add_timing_arguments,
    add_vehicle_argument,
    err,
    expectations_code,
    load_vehicle,
    print_outputs,
    view_missing,
)
from hil_sim.faults_vehicle import VehicleFaultError
from hil_sim.lockstep_runner import LockstepOptions
from hil_sim.report import summary_line
from hil_sim.scenario import ScenarioError, load_scenario
from hil_sim.session import RECEIVE_IDS, run_scenario, write_report
from hil_sim.vehicle_frames import check_vehicle_scenario


def add_subparser(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "run",
        help="run one scenario against a controller on the bus",
        description="Run one scenario against aebd on the given bus (start aebd yourself: "
        "'aebd run --clock bus' for --lockstep, '--clock monotonic' for --realtime).",
    )
    p.add_argument(
        "--scenario",
        required=True,
        metavar="NAME_OR_FILE",
        help="built-in scenario name (see 'hil_sim list') or a TOML file",
    )
    add_bus_arguments(p)
    add_vehicle_argument(p)
    p.add_argument(
        "--channel-map",
        action="append",
        default=[],
        metavar="ROLE=CHANNEL",
        help="with --vehicle: the channel of a role of the profile (repeatable; default the "
        "profile's default_channel); all roles on --interface with the same --bus-arg",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--lockstep",
        dest="mode",
        action="store_const",
        const="lockstep",
        help="simulator is the clock master, SIM_CLOCK per tick (default)",
    )
    mode.add_argument(
        "--realtime",
        dest="mode",
        action="store_const",
        const="realtime",
        help="500 Hz on the monotonic clock; controller on its own clock",
    )
    p.set_defaults(mode="lockstep")
    p.add_argument("--report", type=Path, metavar="FILE.json", help="write the JSON report")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="write the figure")
    p.add_argument(
        "--log",
        type=Path,
        metavar="FILE",
        help="record every frame sent and received (.log candump, .asc, .blf)",
    )
    p.add_argument(
        "--mcap",
        type=Path,
        metavar="FILE.mcap",
        help="write the plant's truth (50 Hz) and the frames sent and received to an MCAP "
        "file (record aebd's side with 'aebd run --record-mcap'; the 'view' extra)",
    )
    p.add_argument(
        "--telemetry",
        metavar="[HOST:]PORT",
        help="serve the plant's truth live over the Foxglove WebSocket protocol "
        "(/hil_sim/truth, 50 Hz; beside 'aebd run --telemetry'; the 'view' extra)",
    )
    add_timing_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
        vehicle, _ = load_vehicle(args.vehicle)
    except (ScenarioError, VehicleArgError) as e:
        err(str(e))
        return EXIT_USAGE
    try:
        bus_args = parse_bus_args(args.bus_arg)
    except BusArgError as e:
        err(str(e))
        return EXIT_USAGE
    if not args.interface:
        err("no CAN interface given (use --interface and --channel)")
        return EXIT_USAGE
    missing = view_missing(args)
    if missing:
        err(missing)
        return EXIT_USAGE
    codec: ProfileCodec | None = None
    bus: can.BusABC | Channels
    if vehicle is not None:
        if args.channel:
            err("with --vehicle give each channel with --channel-map ROLE=CHANNEL, not --channel")
            return EXIT_USAGE
        codec = ProfileCodec(vehicle)
        try:
            channel_of = parse_channel_map(args.channel_map, vehicle)
            check_vehicle_scenario(scenario, vehicle, codec)
        except (ChannelMapError, VehicleFaultError) as e:
            err(str(e))
            return EXIT_USAGE
        rec_channel = channel_of[command_role(vehicle)]
        bus_name = f"{args.interface} " + ", ".join(f"{r}={c}" for r, c in channel_of.items())
    elif args.channel_map:
        err("--channel-map needs --vehicle")
        return EXIT_USAGE
    else:
        rec_channel = args.channel or ""
        bus_name = f"{args.interface}:{args.channel}"
    try:
        if vehicle is not None and codec is not None:
            bus = open_channels(vehicle, codec, args.interface, channel_of, bus_args)
        else:
            bus = open_bus(args.interface, args.channel, bus_args, RECEIVE_IDS)
    except BusOpenError as e:
        err(str(e))
        return EXIT_FAIL
    log_path = args.log
    with tempfile.TemporaryDirectory(prefix="hil_sim-") as tmp:
        if log_path is None and args.mcap is not None:
            log_path = Path(tmp) / "frames.asc"  # .asc: with each frame's direction
        code = _run_recorded(args, scenario, vehicle, codec, bus, bus_name, log_path, rec_channel)
    return code


def _truth_feed(endpoint: str) -> Any:
    """The live truth server (None: it could not start; said in one line)."""
    from aebd.telemetry.sinks import TelemetryError
    from hil_sim.live_truth import TruthFeed

    try:
        feed = TruthFeed(endpoint)
    except TelemetryError as e:
        err(str(e))
        return None
    print(f"telemetry: truth on ws://{feed.server.host}:{feed.server.port}", flush=True)
    return feed


def _run_recorded(
    args: argparse.Namespace,
    scenario: Any,
    vehicle: Any,
    codec: ProfileCodec | None,
    bus: Any,
    bus_name: str,
    log_path: Path | None,
    rec_channel: str,
) -> int:
    recorder = None
    feed = None
    try:
        if args.telemetry is not None:
            feed = _truth_feed(args.telemetry)
            if feed is None:
                return EXIT_USAGE
        if log_path is not None:
            try:
                recorder = open_recorder(log_path, rec_channel)
            except LogError as e:
                err(str(e))
                return EXIT_USAGE
        opts = LockstepOptions(args.timeout, args.retries, args.startup_timeout)
        result = run_scenario(
            scenario,
            bus,
            args.mode,
            bus_name=bus_name,
            recorder=recorder,
            options=opts,
            vehicle=vehicle,
            codec=codec,
            on_start=feed.on_start if feed is not None else None,
            progress=feed.progress if feed is not None else None,
        )
    finally:
        if feed is not None:
            feed.close()
        if recorder is not None:
            recorder.close()
        bus.shutdown()
    rep = result.report
    print(summary_line(rep))
    if rep["error"]:
        err(rep["error"])
    try:
        if args.report is not None:
            write_report(rep, args.report)
        if args.plot is not None:
            from hil_sim.plot import plot_run

            plot_run(result.sim, result.log, args.plot)
    except OSError as e:
        err(f"cannot write output: {e.strerror or e}: {e.filename or ''}")
        return EXIT_FAIL
    print_outputs(args.report, args.plot)
    if args.mcap is not None and log_path is not None:
        from aebd.telemetry.sinks import TelemetryError
        from hil_sim.mcap_out import log_frames, truth_messages, write_mcap

        try:
            write_mcap(args.mcap, log_frames(log_path), truth_messages(result.sim.trace))
        except TelemetryError as e:
            err(str(e))
            return EXIT_FAIL
        print(f"mcap: {args.mcap}")
    return expectations_code(rep)
