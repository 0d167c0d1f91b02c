"""Traffic scenarios in process on both profiles (the ICD bus and the Toyota's tracks), and
built-in traffic scenarios varied by their TOML document (radius, positions)."""

from __future__ import annotations

import copy
from typing import Any

from hil_sim.scenario import Scenario, parse_scenario, read_scenario_doc
from hil_sim.session import RunResult
from tests.closed_loop.harness import run_in_process, run_vehicle_in_process

TOYOTA = "toyota_rav4_2017"
PROFILES = ("icd", TOYOTA)


def traffic_doc(name: str) -> dict[str, Any]:
    doc, _stem, _label = read_scenario_doc(f"traffic/{name}")
    return copy.deepcopy(doc)


def scenario_of(doc: dict[str, Any]) -> Scenario:
    return parse_scenario(doc, str(doc.get("name", "traffic")))


def run_on(scenario: Scenario, profile: str) -> RunResult:
    if profile == "icd":
        return run_in_process(scenario)
    return run_vehicle_in_process(scenario, profile)
