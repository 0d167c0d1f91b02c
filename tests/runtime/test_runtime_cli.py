"""The ``aebd`` command line: subcommand registry and usage errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

import aebd.cli as cli


def test_a_listed_subcommand_module_that_does_not_exist_is_skipped(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert "replay" in cli.SUBCOMMANDS  # the slot for aebd/cli/replay.py
    monkeypatch.setattr(cli, "SUBCOMMANDS", ("run", "check_config", "not_written_yet"))
    parser = cli.build_parser()
    assert parser.parse_args(["check-config", "x.toml"]).command == "check-config"


def test_a_broken_subcommand_module_is_not_hidden(monkeypatch: pytest.MonkeyPatch) -> None:
    # a missing *dependency* inside an existing module must surface, not be skipped
    def broken(name: str) -> object:
        raise ModuleNotFoundError("No module named 'some_dependency'", name="some_dependency")

    monkeypatch.setattr(cli.importlib, "import_module", broken)
    with pytest.raises(ModuleNotFoundError, match="some_dependency"):
        cli.build_parser()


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
