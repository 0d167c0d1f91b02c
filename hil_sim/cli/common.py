"""Helpers shared by the subcommands: bus options (the ICD's, from aebd.runtime.bus), outputs,
error lines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from aebd.codec import CodecError
from aebd.vehicles import ProfileError, VehicleProfile, load_profile
from aebd.vehicles.codec import ProfileCodec

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_EXPECT = 0, 1, 2, 3


def err(text: str) -> None:
    print(f"hil_sim: {text}", file=sys.stderr)


def add_timing_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--timeout",
        type=float,
        default=0.02,
        metavar="S",
        help="lockstep: wait this long for an answer before re-sending SIM_CLOCK (default 0.02)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=25,
        metavar="N",
        help="lockstep: SIM_CLOCK re-sends per tick before giving up (default 10)",
    )
    p.add_argument(
        "--startup-timeout",
        type=float,
        default=15.0,
        metavar="S",
        help="wait this long for the controller's first answer (default 15)",
    )


def expectations_code(report: dict[str, Any]) -> int:
    if report.get("error"):
        return EXIT_FAIL
    return EXIT_OK if report.get("expectations_met") else EXIT_EXPECT


def print_outputs(report_path: Path | None, plot_path: Path | None) -> None:
    if report_path is not None:
        print(f"report: {report_path}")
    if plot_path is not None:
        print(f"figure: {plot_path}")


class VehicleArgError(ValueError):
    """A ``--vehicle`` that cannot be used; one line."""


def add_vehicle_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vehicle",
        metavar="NAME|FILE",
        help="a vehicle profile (see 'aebd vehicles'): send that car's frames on its "
        "channels; default: the ICD bus (profile icd)",
    )


def load_vehicle(arg: str | None) -> tuple[VehicleProfile | None, str | None]:
    """(profile, what to hand aebd's --vehicle) of ``--vehicle``; (None, None) for the ICD
    bus (no option, or ``icd``). :class:`VehicleArgError` with one line otherwise."""
    if arg is None or arg == "icd":
        return None, None
    try:
        profile = load_profile(arg)
        ProfileCodec(profile)  # its DBCs load and its schemes fit
    except ProfileError as e:
        lines = str(e).splitlines() or [arg]
        more = f" (and {len(lines) - 1} more: aebd check-config --vehicle {arg})"
        raise VehicleArgError(lines[0] + (more if len(lines) > 1 else "")) from None
    except (CodecError, ValueError) as e:
        raise VehicleArgError(f"{arg}: {' '.join(str(e).split())}") from None
    if profile.name == "icd":
        return None, None
    as_file = Path(arg)
    return profile, str(as_file.resolve()) if as_file.suffix == ".toml" else arg


def view_missing(args: argparse.Namespace) -> str | None:
    """One line if ``--mcap`` or ``--telemetry`` is asked for and the `view` extra's library
    for it is not installed."""
    from aebd.telemetry.extra import missing_view

    for option, feature, given in (
        ("--mcap", "mcap", args.mcap),
        ("--telemetry", "telemetry", args.telemetry),
    ):
        missing = missing_view(feature, option) if given is not None else None
        if missing:
            return missing
    return None
