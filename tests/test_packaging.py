"""What each program needs (pyproject.toml): the daemon runs without the simulator's extra;
hil_sim started without it says so in one line instead of a traceback."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from hil_sim.cli import SIM_EXTRA_MODULES

ROOT = Path(__file__).resolve().parents[1]

# Run in a child with some modules made unimportable, as if not installed
# (``sys.modules[name] = None``: ``import`` raises ModuleNotFoundError, find_spec says None).
_WITHOUT = """
import sys
for _m in filter(None, sys.argv[1].split(",")):
    sys.modules[_m] = None
"""

_IMPORT_ALL_OF_AEBD = """
import importlib, pkgutil
import aebd
names = [m.name for m in pkgutil.walk_packages(aebd.__path__, "aebd.")]
for name in names:
    if not name.endswith("__main__"):
        importlib.import_module(name)
from aebd.cli import main
sys.exit(main(["check-config", sys.argv[2]]))
"""

_HIL_SIM = """
import runpy
sys.argv = ["hil_sim", *sys.argv[2:]]
runpy.run_module("hil_sim", run_name="__main__", alter_sys=True)
"""


def _without(modules: list[str], code: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _WITHOUT + code, ",".join(modules), *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _requirements() -> list[Requirement]:
    try:
        return [Requirement(r) for r in importlib.metadata.requires("aebd") or []]
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("aebd is not installed: no metadata to check")


def _extra(name: str) -> set[str]:
    return {
        r.name.lower()
        for r in _requirements()
        if r.marker is not None and r.marker.evaluate({"extra": name})
    }


def test_the_sim_extra_is_what_hil_sim_checks_for() -> None:
    sim = _extra("sim")
    base = {r.name.lower() for r in _requirements() if r.marker is None}
    assert sim == set(SIM_EXTRA_MODULES)  # distribution and module names coincide here
    assert not sim & base
    assert {"python-can", "cantools"} <= base
    assert "multicast" in next(r for r in _requirements() if r.name == "python-can").extras
    assert "aebd" in _extra("test")  # aebd[sim]: the tests run the simulator


def test_the_daemon_runs_without_the_sim_extra() -> None:
    res = _without(list(SIM_EXTRA_MODULES), _IMPORT_ALL_OF_AEBD, str(ROOT / "etc" / "aebd.toml"))
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.startswith("OK ")


def test_the_sim_extra_check_blocks_for_real() -> None:
    # the harness itself: with scipy made unimportable, hil_sim's report module cannot load
    res = _without(["scipy"], "import hil_sim.report")
    assert res.returncode != 0 and "ModuleNotFoundError" in res.stderr


@pytest.mark.parametrize("missing", [list(SIM_EXTRA_MODULES), ["tqdm"]])
def test_hil_sim_without_its_extra_says_so_in_one_line(missing: list[str]) -> None:
    res = _without(missing, _HIL_SIM, "list")
    assert res.returncode == 1, res.stderr
    assert res.stdout == ""
    assert res.stderr.splitlines() == [
        f"hil_sim needs the simulator extra (no {', '.join(missing)}): pip install 'aebd[sim]'"
    ]


def test_hil_sim_with_its_extra_runs() -> None:
    res = _without([], _HIL_SIM, "list")
    assert res.returncode == 0, res.stderr
    assert "paper_full" in res.stdout


def test_the_fresh_clone_check_runs_the_readme_commands_and_ci_the_second() -> None:
    """tools/fresh_clone.sh runs what the README promises: its first sh block, two commands
    (the main job, then the tests); .ci/run runs the second."""
    listed = subprocess.run(
        ["bash", str(ROOT / "tools" / "fresh_clone.sh"), "--list"],
        capture_output=True, text=True, check=True, stdin=subprocess.DEVNULL,
    ).stdout.splitlines()  # fmt: skip
    assert listed == ["bash tools/main-job.sh", "bash tools/test.sh"], listed
    ci = (ROOT / ".ci" / "run").read_text()
    assert f"exec {listed[1]}" in ci, ci
    for cmd in listed:
        assert (ROOT / cmd.split()[1]).is_file(), cmd
