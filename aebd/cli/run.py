"""``aebd run``: the daemon (docs/icd.md, "Command line")."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from aebd.runtime.bus import BusArgError, add_bus_arguments, parse_bus_args
from aebd.runtime.daemon import EXIT_USAGE, RunOptions, run_daemon
from aebd.runtime.logsetup import setup_logging


def add_subparser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "run",
        help="run the AEB controller on a CAN bus",
        description="Run the AEB controller. Command-line bus options override the "
        "configuration file's [bus] section. Exit 0 on SIGTERM/SIGINT, 1 if the bus "
        "cannot be opened, 2 on a configuration or usage error.",
    )
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML configuration (default: built-in defaults)",
    )
    p.add_argument("--dbc", type=Path, metavar="FILE", help="DBC file (default: dbc/aeb.dbc)")
    add_bus_arguments(p)
    p.add_argument(
        "--clock",
        choices=("monotonic", "bus"),
        help="monotonic: 500 Hz real time; bus: one cycle per SIM_CLOCK (lockstep)",
    )
    p.add_argument(
        "--log",
        type=Path,
        metavar="FILE",
        help="record every received and sent frame (.log candump, .asc, .blf, .mf4 ASAM MDF4)",
    )
    p.add_argument(
        "--vehicle",
        metavar="NAME|FILE",
        help="vehicle profile of the car's buses (default: the ICD bus); `aebd vehicles` "
        "lists the shipped ones",
    )
    p.add_argument(
        "--channel-map",
        action="append",
        default=[],
        metavar="ROLE=CHANNEL",
        help="the channel of a profile's channel role (repeatable; default: the profile's)",
    )
    p.add_argument(
        "--transmit",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="send the brake command and status (the ICD bus's default; a real car's "
        "profile sends nothing without --transmit); --no-transmit: shadow mode, listen "
        "only: run the whole loop, send nothing, record with --log what would have been sent",
    )
    p.add_argument(
        "--telemetry",
        metavar="[HOST:]PORT",
        help="serve live telemetry over the Foxglove WebSocket protocol (Foxglove, "
        "PlotJuggler, aebd monitor; read only; host 127.0.0.1 unless given; the 'view' "
        "extra; docs/see-it.md)",
    )
    p.add_argument(
        "--record-mcap",
        type=Path,
        metavar="FILE.mcap",
        help="record the telemetry channels and the raw CAN frames to an MCAP file",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    log = setup_logging()
    try:
        bus_args = parse_bus_args(args.bus_arg)
    except BusArgError as err:
        log.error("%s", err)
        return EXIT_USAGE
    opts = RunOptions(
        config_path=args.config,
        dbc_path=args.dbc,
        interface=args.interface,
        channel=args.channel,
        bus_args=bus_args,
        clock=args.clock,
        log_path=args.log,
        transmit=args.transmit,
        vehicle=args.vehicle,
        channel_map=tuple(args.channel_map),
        telemetry=args.telemetry,
        record_mcap=args.record_mcap,
    )
    return run_daemon(opts)
