"""``aebd monitor``: a terminal dashboard of a running daemon (docs/see-it.md).

Reads the telemetry stream of ``aebd run --telemetry`` (``--telemetry [ws://]HOST:PORT``,
the default ``127.0.0.1:8765``), or, on the ICD bus, the bus itself (``--interface`` and
``--channel``: AEB_STATUS, AEB_BRAKE_CMD and the inputs). Needs no display; sends nothing.
Exit 0 on ``q``, 2 when the extra is missing, the arguments are bad or the source cannot
be opened (one line).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from aebd.runtime.bus import BusArgError, BusOpenError, add_bus_arguments, parse_bus_args
from aebd.telemetry.extra import missing_view

EXIT_OK = 0
EXIT_USAGE = 2


def add_subparser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "monitor",
        help="terminal dashboard of a running daemon (telemetry stream or the ICD bus)",
        description="Show state, TTC* (sparkline), the lead, the command, fault flags, the "
        "last events and per-message rates of a running aebd: from its telemetry stream "
        "(aebd run --telemetry) or, with --interface/--channel, from the ICD bus itself. "
        "Keys: q quit, p pause, c clear events. Needs the 'view' extra.",
    )
    p.add_argument(
        "--telemetry",
        metavar="[ws://]HOST:PORT",
        help="the daemon's telemetry server (default 127.0.0.1:8765 unless a bus is given)",
    )
    add_bus_arguments(p)
    p.set_defaults(func=_run)


def _error(text: str) -> int:
    print(f"aebd monitor: error: {text}", file=sys.stderr)
    return EXIT_USAGE


def _url(text: str) -> str:
    from aebd.telemetry.sinks import parse_endpoint

    if text.startswith(("ws://", "wss://")):
        return text
    host, port = parse_endpoint(text)
    return f"ws://{host}:{port}"


def _run(args: argparse.Namespace) -> int:
    missing = missing_view("monitor", "aebd monitor")
    if missing:
        return _error(missing)
    from aebd.telemetry.monitor_app import run_app
    from aebd.telemetry.monitor_model import MonitorModel

    if args.interface and args.telemetry is None:
        source, db = _bus(args)
    else:
        source, db = _telemetry(args.telemetry or "127.0.0.1:8765"), None
    if isinstance(source, str):
        return _error(source)
    run_app(MonitorModel(db), source)
    return EXIT_OK


def _telemetry(endpoint: str) -> Any:
    from aebd.telemetry.client import ClientError, TelemetryClient
    from aebd.telemetry.monitor_sources import TOPICS, telemetry_source
    from aebd.telemetry.sinks import TelemetryError

    try:
        return telemetry_source(TelemetryClient(_url(endpoint), TOPICS))
    except (ClientError, TelemetryError) as exc:
        return str(exc)


def _bus(args: argparse.Namespace) -> tuple[Any, Any]:
    from aebd.codec import CodecError, load_database
    from aebd.runtime.bus import open_bus
    from aebd.telemetry.monitor_sources import bus_source

    if not args.channel:
        return "no CAN channel given: use --channel with --interface", None
    try:
        db = load_database()
        bus = open_bus(args.interface, args.channel, parse_bus_args(args.bus_arg), None)
    except (BusArgError, BusOpenError, CodecError) as exc:
        return str(exc), None
    return bus_source(bus, f"{args.interface} {args.channel}"), db
