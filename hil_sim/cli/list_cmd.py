"""``hil_sim list``: the built-in scenarios."""

from __future__ import annotations

import argparse
from typing import Any

from hil_sim.cli.common import EXIT_FAIL, EXIT_OK, err
from hil_sim.scenario import ScenarioError, builtin_names, load_scenario


def add_subparser(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    code = EXIT_OK
    for name in builtin_names():
        try:
            sc = load_scenario(name)
        except ScenarioError as e:
            err(str(e))
            code = EXIT_FAIL
            continue
        print(f"{name:28s} {sc.duration_s:5.1f} s  {sc.description}")
    return code
