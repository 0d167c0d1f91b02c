"""Print docs/vehicles.md's closed-loop table: every built-in scenario on the ICD bus and on
each shipped car profile, in process (the harness of tests/closed_loop/test_vehicles.py).

Each cell: the state sequence (S STANDBY, R PARTIAL_RECOVERY, L PARTIAL_RELEASE, F FULL,
X FAULT, I INHIBITED), the smallest gap, the first brake request, the largest command; n/a
where the car cannot carry the scenario (its one-line refusal). Run from the repository root:
``PYTHONPATH=. .venv/bin/python tools/vehicle_table.py [SCENARIO ...]`` (minutes).
"""

from __future__ import annotations

import sys
from typing import Any

from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.faults_vehicle import VehicleFaultError
from hil_sim.scenario import builtin_names, load_scenario
from hil_sim.vehicle_frames import check_vehicle_scenario
from tests.closed_loop.harness import run_in_process, run_vehicle_in_process

CARS = ("toyota_rav4_2017", "hyundai_kona_ev_2019")
LETTER = {
    "STANDBY": "S",
    "PARTIAL_RECOVERY": "R",
    "PARTIAL_RELEASE": "L",
    "FULL": "F",
    "FAULT": "X",
    "INHIBITED": "I",
}


def cell(report: dict[str, Any]) -> str:
    seq = "".join(LETTER.get(s, "?") for _t, s in report["state_sequence"])
    first = report["first_brake_request_s"]
    first_s = "-" if first is None else f"{first:.2f} s"
    return (
        f"{seq}, {report['min_gap_m']:.1f} m, {first_s}, {report['peak_pressure_cmd_mpa']:.1f} MPa"
    )


def car_cell(scenario: str, car: str) -> str:
    profile = load_profile(car)
    try:
        check_vehicle_scenario(load_scenario(scenario), profile, ProfileCodec(profile))
    except VehicleFaultError:
        return "n/a"
    return cell(run_vehicle_in_process(scenario, car).report)


def main(argv: list[str]) -> int:
    names = argv or list(builtin_names())
    print("| scenario | ICD | " + " | ".join(CARS) + " |")
    print("|---|---|" + "---|" * len(CARS))
    for sc in names:
        cells = [cell(run_in_process(sc).report)] + [car_cell(sc, car) for car in CARS]
        print(f"| {sc} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
