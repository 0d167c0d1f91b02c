"""Helpers shared by the subcommands: bus options (the ICD's, from aebd.runtime.bus), outputs,
error lines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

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
