"""The ``traffic`` extra: what pyproject.toml lists is what hil_sim checks for, and without
it hil_sim says so in one line (run in a child with the modules made unimportable)."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys

import pytest
from packaging.requirements import Requirement

from hil_sim.traffic import TRAFFIC_EXTRA_MODULES

_WITHOUT = """
import sys
for _m in filter(None, sys.argv[1].split(",")):
    sys.modules[_m] = None
from hil_sim.traffic import traffic_extra_problem
print(traffic_extra_problem())
"""


def test_the_traffic_extra_is_what_hil_sim_checks_for() -> None:
    try:
        reqs = [Requirement(r) for r in importlib.metadata.requires("aebd") or []]
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("aebd is not installed: no metadata to check")
    traffic = {
        r.name.lower()
        for r in reqs
        if r.marker is not None and r.marker.evaluate({"extra": "traffic"})
    }
    assert traffic == set(TRAFFIC_EXTRA_MODULES.values())


@pytest.mark.parametrize("missing", [["libsumo"], ["sumo", "libsumo"]])
def test_without_the_extra_one_line_names_what_is_missing(missing: list[str]) -> None:
    res = subprocess.run(
        [sys.executable, "-c", _WITHOUT, ",".join(missing)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    dists = ", ".join(TRAFFIC_EXTRA_MODULES[m] for m in TRAFFIC_EXTRA_MODULES if m in missing)
    assert res.stdout.splitlines() == [
        f"SUMO traffic needs the traffic extra (no {dists}): pip install 'aebd[traffic]'"
    ]


_LOAD = """
import sys
for _m in ("sumo", "libsumo"):
    sys.modules[_m] = None
from hil_sim.scenario import ScenarioError, load_scenario
try:
    load_scenario("traffic/cut_out")
except ScenarioError as e:
    print(e)
"""


def test_a_traffic_scenario_without_the_extra_is_refused_in_one_line() -> None:
    res = subprocess.run(
        [sys.executable, "-c", _LOAD], capture_output=True, text=True, timeout=60, check=False
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == [
        "traffic/cut_out.toml: traffic: SUMO traffic needs the traffic extra "
        "(no eclipse-sumo, libsumo): pip install 'aebd[traffic]'"
    ]
