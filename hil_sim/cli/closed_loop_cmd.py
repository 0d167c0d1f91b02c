"""``hil_sim closed-loop``: spawn aebd on a fresh bus, run one scenario, report, stop aebd;
``--vehicle NAME|FILE``: the car's frames on its channels, aebd on the same profile."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from aebd.vehicles.codec import ProfileCodec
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
from hil_sim.closed_loop import ClosedLoopError, read_aebd_config, run_closed_loop
from hil_sim.faults_vehicle import VehicleFaultError
from hil_sim.lockstep_runner import LockstepOptions
from hil_sim.report import summary_line
from hil_sim.scenario import ScenarioError, load_scenario
from hil_sim.vehicle_frames import check_vehicle_scenario


def add_subparser(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "closed-loop",
        help="spawn 'aebd run --clock bus' and run one scenario against it",
        description="Spawn aebd (python -m aebd run --clock bus) on socketcan vcan0 where it "
        "works, else on udp_multicast on this host (hop_limit=0, a fresh group), run the "
        "scenario in lockstep, write the report and figure, stop aebd with SIGTERM.",
    )
    p.add_argument("--scenario", required=True, metavar="NAME_OR_FILE")
    p.add_argument(
        "--aebd-config",
        type=Path,
        metavar="FILE",
        help='aebd configuration (e.g. [algorithm] pressure_profile = "step")',
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("hil_sim_out"),
        metavar="DIR",
        help="where the report, figure and aebd log go (default hil_sim_out)",
    )
    add_vehicle_argument(p)
    p.add_argument(
        "--mcap",
        type=Path,
        metavar="FILE.mcap",
        help="one MCAP file of the run: aebd's telemetry channels and raw frames (aebd run "
        "--record-mcap) and the plant's truth (the 'view' extra; docs/see-it.md)",
    )
    p.add_argument(
        "--telemetry",
        metavar="[HOST:]PORT",
        help="live: aebd serves its telemetry on PORT (aebd run --telemetry), the simulator "
        "the plant's truth on PORT + 1 (the 'view' extra)",
    )
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="run aebd on its monotonic clock and the simulator at 500 Hz real "
        "time instead of lockstep",
    )
    add_timing_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
        cfg = read_aebd_config(args.aebd_config)
        vehicle, vehicle_arg = load_vehicle(args.vehicle)
        if vehicle is not None:
            check_vehicle_scenario(scenario, vehicle, ProfileCodec(vehicle))
    except (ScenarioError, ClosedLoopError, VehicleArgError, VehicleFaultError) as e:
        err(str(e))
        return EXIT_USAGE
    missing = view_missing(args)
    if missing:
        err(missing)
        return EXIT_USAGE
    telemetry = _telemetry(args.telemetry) if args.telemetry is not None else None
    if telemetry is False:
        return EXIT_USAGE
    opts = LockstepOptions(args.timeout, args.retries, args.startup_timeout)
    try:
        res = run_closed_loop(
            scenario,
            args.out,
            cfg,
            options=opts,
            plot=not args.no_plot,
            mode="realtime" if args.realtime else "lockstep",
            vehicle=vehicle,
            vehicle_arg=vehicle_arg,
            mcap=args.mcap,
            telemetry=telemetry,
        )
    except ClosedLoopError as e:
        err(str(e))
        return EXIT_FAIL
    except OSError as e:
        err(f"cannot write to {args.out}: {e.strerror or e}")
        return EXIT_FAIL
    finally:
        if telemetry:
            telemetry[1].close()
    print(f"bus: {res.bus.describe()} ({res.bus_reason})")
    if res.result is None:
        err("no result")
        return EXIT_FAIL
    rep = res.result.report
    print(summary_line(rep))
    code = expectations_code(rep)
    if rep["error"]:
        err(rep["error"])
        print(f"aebd log: {res.daemon_log}")
        tail = res.daemon_tail
        if tail:
            print(tail)
    if res.daemon_problem:
        err(res.daemon_problem)
        code = EXIT_FAIL
    print_outputs(res.report_path, res.plot_path)
    if res.mcap_path is not None:
        print(f"mcap: {res.mcap_path}")
    return code


def _telemetry(endpoint: str) -> Any:
    """(aebd's endpoint, the truth feed on the next port), or False (said in one line)."""
    from aebd.telemetry.sinks import TelemetryError, parse_endpoint
    from hil_sim.live_truth import TruthFeed

    try:
        host, port = parse_endpoint(endpoint)
        if port == 0 or port == 65535:
            raise TelemetryError(f"--telemetry {endpoint}: give a port below 65535 (not 0)")
        feed = TruthFeed(f"{host}:{port + 1}")
    except TelemetryError as e:
        err(str(e))
        return False
    print(f"telemetry: aebd on ws://{host}:{port}, truth on ws://{host}:{port + 1}", flush=True)
    return f"{host}:{port}", feed
