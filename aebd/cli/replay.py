"""``aebd replay FILE [--out FILE] [--compare] [--config FILE] [--dbc FILE] [--clock MODE]``.

Feeds the logged input frames through the control cycle with the log's time as the clock
(see :mod:`aebd.replay.engine`), writes the replayed frames with ``--out`` and, with
``--compare``, checks the replayed AEB_BRAKE_CMD / AEB_STATUS against the logged ones.

Exit status: 0 replayed (and, with ``--compare``, identical), 1 the outputs diverge, 2 a bad
or unreadable log, bad arguments, or nothing to compare.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from aebd.codec import CodecError, load_database
from aebd.config import AebdConfig, ConfigError, load_config
from aebd.logs import LogError
from aebd.replay.engine import CLOCK_MODES, ClockMode
from aebd.replay.runner import replay_file
from aebd.vehicles import ProfileError, load_profile
from aebd.vehicles.channels import ChannelMapError, parse_channel_map

EXIT_OK = 0
EXIT_DIVERGED = 1
EXIT_BAD = 2

_PROG = "aebd replay"

DESCRIPTION = (
    "Feed the logged input frames through the control cycle with the log's time as the "
    "clock, as fast as possible; write the replayed frames with --out; with --compare, "
    "check the replayed AEB_BRAKE_CMD/AEB_STATUS against the logged ones, bit for bit."
)
EPILOG = (
    "exit status: 0 replayed (and identical), 1 the outputs diverge, 2 bad or unreadable "
    "log, bad arguments, or nothing to compare. See docs/logs.md."
)


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``replay`` on an ``argparse`` subparsers object (cantools style)."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "replay",
        help="replay a CAN log through the controller offline (deterministic)",
        description=DESCRIPTION,
        epilog=EPILOG,
    )
    _arguments(parser)
    parser.set_defaults(func=run, handler=run)
    return parser


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file", type=Path, help="log to replay (.log candump -L, .log.gz, .asc, .blf, .mf4)"
    )
    parser.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="write the fed inputs and the replayed outputs to this log",
    )
    parser.add_argument(
        "--trace",
        type=Path,
        metavar="FILE.csv",
        help="write one CSV row per control cycle (state, mode, TTC*, lead, ego speed, "
        "command, fault flags, FCW; docs/logs.md)",
    )
    parser.add_argument(
        "--mcap",
        type=Path,
        metavar="FILE.mcap",
        help="write the telemetry channels (cycle at 50 Hz and every state change, events, "
        "tracks, rates) and the raw CAN frames to an MCAP file (Foxglove, PlotJuggler; "
        "the 'view' extra; docs/see-it.md)",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="compare replayed AEB_BRAKE_CMD/AEB_STATUS with the logged ones",
    )
    parser.add_argument("--config", type=Path, metavar="FILE", help="aebd TOML configuration")
    parser.add_argument("--dbc", type=Path, metavar="FILE", help="DBC (default: the project's)")
    parser.add_argument(
        "--vehicle",
        metavar="NAME|FILE",
        default="icd",
        help="vehicle profile of the log's buses (default icd: the project's bus); "
        "`aebd vehicles` lists the shipped ones",
    )
    parser.add_argument(
        "--channel-map",
        action="append",
        default=[],
        metavar="ROLE=NAME",
        help="the log channel of a profile's channel role (repeatable; default: the "
        "profile's channel names)",
    )
    parser.add_argument(
        "--clock",
        choices=("auto", *CLOCK_MODES),
        default="auto",
        help="auto (default): lockstep if the log has SIM_CLOCK, else at "
        "each logged AEB_BRAKE_CMD, else every control period",
    )
    parser.add_argument(
        "--ignore-e2e",
        action="store_true",
        help="with --compare: leave CRC and COUNTER out (a log that does not start with "
        "the daemon, e.g. recording started late)",
    )
    parser.add_argument(
        "--max-reported",
        type=int,
        default=5,
        metavar="N",
        help="bad lines reported one by one (the rest are counted)",
    )


def _error(text: str) -> int:
    print(f"{_PROG}: error: {text}", file=sys.stderr)
    return EXIT_BAD


def run(args: argparse.Namespace) -> int:
    """The handler: replay ``args.file``; returns the exit status."""
    try:
        config = load_config(args.config) if args.config is not None else AebdConfig()
    except ConfigError as exc:
        return _error("; ".join(exc.errors))
    try:
        db = load_database(args.dbc)
    except CodecError as exc:
        return _error(str(exc))
    try:
        vehicle = load_profile(args.vehicle)
        channel_map = parse_channel_map(args.channel_map, vehicle)
    except ProfileError as exc:
        return _error("; ".join(exc.errors))
    except ChannelMapError as exc:
        return _error(str(exc))
    for option, target in (("--out", args.out), ("--trace", args.trace), ("--mcap", args.mcap)):
        if target is not None and target.resolve() == args.file.resolve():
            return _error(f"{option} {target} is the log being replayed")
    clock: ClockMode | None = None if args.clock == "auto" else args.clock
    try:
        outcome = replay_file(
            args.file,
            config,
            db,
            clock=clock,
            out=args.out,
            compare=args.compare,
            max_reported=args.max_reported,
            ignore_e2e=args.ignore_e2e,
            trace=args.trace,
            vehicle=vehicle,
            channel_map=channel_map,
            mcap=args.mcap,
        )
    except LogError as exc:
        return _error(str(exc))
    for line in outcome.report_lines():
        print(line)
    if outcome.stopped_early and not outcome.frames_read:
        return EXIT_BAD
    if not args.compare:
        return EXIT_OK
    cmp = outcome.comparison
    assert cmp is not None
    for line in cmp.summary_lines():
        print(line)
    if cmp.frames_compared == 0:
        if outcome.stats.outputs_logged == 0:
            return _error(f"{args.file}: no AEB_BRAKE_CMD/AEB_STATUS in the log to compare with")
        return _error(
            f"{args.file}: {outcome.stats.outputs_logged} logged outputs but none paired with "
            f"a replayed cycle ({outcome.stats.cycles} cycles on the {outcome.stats.clock} "
            "clock): try another --clock"
        )
    if cmp.first is not None:
        print(f"DIVERGED: {cmp.first.describe()}")
        return EXIT_DIVERGED
    how = "identical but for CRC and COUNTER" if args.ignore_e2e else "identical bit for bit"
    print(f"MATCH: {cmp.frames_compared} output frames {how}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """``python -m aebd.cli.replay``: the subcommand on its own."""
    parser = argparse.ArgumentParser(prog=_PROG, description=DESCRIPTION, epilog=EPILOG)
    _arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
