"""The ``aebd`` command line: one module per subcommand, each with ``add_subparser``.

Adding a subcommand is a module with ``add_subparser(subparsers)`` (which registers its
parser and sets ``func(args) -> int``), imported here and listed in :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from types import ModuleType

from aebd import native
from aebd.cli import check_config, monitor, replay, run, vehicles

#: The subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[ModuleType, ...] = (run, check_config, replay, vehicles, monitor)


class _Version(argparse.Action):
    """``--version``: the version, the build (compiled or pure Python) and where it is."""

    def __init__(self, option_strings: list[str], dest: str, help: str | None = None) -> None:
        super().__init__(option_strings, argparse.SUPPRESS, nargs=0, help=help)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        print(native.describe())  # one line, not wrapped as argparse's "version" action would
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aebd",
        description="Autonomous emergency braking daemon (TTC* partial and full braking).",
    )
    parser.add_argument(
        "--version", action=_Version, help="show the version, the build and where it is installed"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.add_subparser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``aebd`` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:  # argparse: --help, --version, usage errors (exit 2)
        return int(exc.code) if isinstance(exc.code, int) else 2
    func = getattr(args, "func", None)
    if func is None:
        parser.print_usage(sys.stderr)
        print("aebd: error: a command is required", file=sys.stderr)
        return 2
    try:
        return int(func(args))
    except KeyboardInterrupt:
        return 130
