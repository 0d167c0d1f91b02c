"""``hil_sim`` command line: one module per subcommand, each with ``add_subparser``.

Exit codes: 0 the run completed and its expectations were met; 1 the run failed (bus could
not be opened, the controller stopped answering, the daemon did not exit cleanly); 2 usage
or scenario error (one line naming the key and the reason); 3 expectations not met.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from collections.abc import Sequence

#: What only the simulator needs (the ``sim`` extra of pyproject.toml): an ``aebd`` install
#: for an ECU has the daemon without these.
SIM_EXTRA_MODULES: tuple[str, ...] = ("scipy", "matplotlib", "tqdm")


def missing_sim_extra() -> list[str]:
    """The modules of the ``sim`` extra that cannot be imported here."""
    return [m for m in SIM_EXTRA_MODULES if importlib.util.find_spec(m) is None]


def build_parser() -> argparse.ArgumentParser:
    from hil_sim.cli import (  # the extra
        campaign_cmd,
        closed_loop_cmd,
        list_cmd,
        naturalistic_cmd,
        run_cmd,
        sweep_cmd,
    )

    parser = argparse.ArgumentParser(
        prog="hil_sim", description="Hardware-in-the-loop simulator for aebd (talks CAN only)."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in (run_cmd, closed_loop_cmd, sweep_cmd, list_cmd, campaign_cmd, naturalistic_cmd):
        module.add_subparser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    missing = missing_sim_extra()
    if missing:
        print(
            f"hil_sim needs the simulator extra (no {', '.join(missing)}): pip install 'aebd[sim]'",
            file=sys.stderr,
        )
        return 1
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        code: int = args.func(args)
    except KeyboardInterrupt:
        print("hil_sim: interrupted", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `hil_sim list | head`
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    return code
