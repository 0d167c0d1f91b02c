"""R152's start of emergency braking, read strictly: the first brake request that asks for at
least 5.0 m/s² (5.2.1.2); the warning must lead it by 0.8 s (5.2.1.1)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest

from aebd.physics.params import VehicleParams
from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import load_campaign
from hil_sim.campaign.worker import (
    R152_EMERGENCY_DEMAND_MPS2,
    brake_demand,
    derived_metrics,
    execute_run,
)


def _result(pressures_mpa: list[float]) -> Any:
    trace = SimpleNamespace(
        pressure_cmd_mpa=pressures_mpa, t_s=[0.002 * k for k in range(len(pressures_mpa))]
    )
    plant = SimpleNamespace(vehicle=VehicleParams())
    return SimpleNamespace(sim=SimpleNamespace(scenario=SimpleNamespace(plant=plant), trace=trace))


def test_the_first_request_of_5_mps2_through_the_brake_gain() -> None:
    veh = VehicleParams()
    per_mpa = veh.brake_torque_nm_per_mpa / (veh.mass_kg * veh.rolling_radius_m)
    at_5 = R152_EMERGENCY_DEMAND_MPS2 / per_mpa  # the pressure that asks for 5.0 m/s²
    start, peak = brake_demand(_result([0.0, 0.5 * at_5, 0.999 * at_5, at_5, 2.0 * at_5]))
    assert start == pytest.approx(0.006)  # the fourth tick, not the first brake request
    assert peak == pytest.approx(round(2.0 * R152_EMERGENCY_DEMAND_MPS2, 3))
    start, peak = brake_demand(_result([0.0, 0.9 * at_5, 0.0]))
    assert start is None and peak == pytest.approx(round(0.9 * R152_EMERGENCY_DEMAND_MPS2, 3))


def _rep(**kw: Any) -> dict[str, Any]:
    rep: dict[str, Any] = {"impact_speed_mps": 0.0, "collision": False, "first_fcw_s": 1.0}
    rep.update({"first_full_s": None, "first_brake_request_s": 2.0})
    rep.update(kw)
    return rep


def test_the_warning_leads_the_emergency_demand_else_full_braking() -> None:
    spec = load_campaign("un_r152")
    run = expand(spec)[0]
    m = derived_metrics(run, _rep(first_full_s=3.0), emergency_s=1.5)
    assert m["warning_lead_s"] == 0.5  # R152's way: a 5 m/s² request 0.5 s after the warning
    assert m["warning_lead_full_s"] == 2.0  # on FULL braking it looked like 2 s
    m = derived_metrics(run, _rep(first_full_s=3.0), emergency_s=None)
    assert m["warning_lead_s"] == m["warning_lead_full_s"] == 2.0
    m = derived_metrics(run, _rep(), emergency_s=None)  # no FULL: the first brake request
    assert m["warning_lead_s"] == 1.0


@pytest.mark.slow
def test_an_r152_cell_reports_its_demand_and_judges_the_strict_lead() -> None:
    spec = load_campaign("un_r152")
    run = next(r for r in expand(spec) if r.cell == "R152 stationary 45 km/h")
    row = execute_run(run, spec.controller, spec.criteria, spec.time_limit_s, "none").row
    assert row["status"] == "ok"
    peak = row["peak_brake_demand_mps2"]
    assert peak > 0.0
    # Consistent with each other, whichever way the controller brakes.
    assert (row["emergency_demand_start_s"] is None) == (peak < R152_EMERGENCY_DEMAND_MPS2)
    start = row["emergency_demand_start_s"]
    if start is None:
        start = row["first_full_s"]
    if start is None:
        start = row["first_brake_request_s"]
    assert row["warning_lead_s"] == pytest.approx(start - row["first_fcw_s"], abs=1e-4)
    assert row["rule_pass"] == (
        row["warning_lead_s"] >= 0.8 and row["impact_speed_kph"] <= 15.0 + 1e-9
    )
