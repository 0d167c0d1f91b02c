"""The ``aebd`` command line: subcommand registry and usage errors."""

from __future__ import annotations

import subprocess
import sys

import aebd.cli as cli


def test_every_subcommand_is_registered() -> None:
    parser = cli.build_parser()
    for command in ("run", "check-config", "replay"):
        assert (
            parser.parse_args([command, "x"] if command != "run" else [command]).command == command
        )
    assert [m.__name__ for m in cli.SUBCOMMANDS] == [
        "aebd.cli.run",
        "aebd.cli.check_config",
        "aebd.cli.replay",
        "aebd.cli.vehicles",
        "aebd.cli.monitor",
    ]


def test_main_returns_codes_instead_of_exiting() -> None:
    assert cli.main(["--version"]) == 0
    assert cli.main(["run", "--clock", "sundial"]) == 2
    assert cli.main([]) == 2


def test_bad_bus_arg_is_one_line_exit_2() -> None:
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "aebd",
            "run",
            "--interface",
            "virtual",
            "--channel",
            "x",
            "--bus-arg",
            "nonsense",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad --bus-arg 'nonsense'" in lines[0], res.stderr
