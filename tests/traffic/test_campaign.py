"""Traffic hours as a campaign: the shipped campaign expands into 20 runs of 30 min, each its
own traffic (the run's seed); one short run through the campaign's worker (aebd in
process) gives the traffic columns: distance, activations per 1,000 km and unprompted,
injected emergencies, the activations' places for the map."""

from __future__ import annotations

import dataclasses
import json

import pytest

from hil_sim.campaign.docs import with_overrides
from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import load_campaign
from hil_sim.campaign.worker import execute_run
from tests.traffic.sumo_required import needs_sumo

pytestmark = [needs_sumo, pytest.mark.slow]  # closed loop with aebd in process


CAMPAIGNS = ["traffic_highway", "traffic_highway_toyota"]


@pytest.mark.parametrize("name", CAMPAIGNS)
def test_the_shipped_campaign_is_twenty_seeds_of_half_an_hour(name: str) -> None:
    spec = load_campaign(name)
    runs = expand(spec)
    assert len(runs) == 20
    assert {r.vehicle for r in runs} == {None if name == "traffic_highway" else "toyota_rav4_2017"}
    seeds = {r.scenario_doc["traffic"]["seed"] for r in runs}
    assert len(seeds) == 20 and seeds == {r.seed for r in runs}
    hours = sum(r.scenario().duration_s for r in runs) / 3600.0
    assert hours == pytest.approx(10.0)


def test_both_profiles_drive_the_same_traffic() -> None:
    """The Toyota campaign is the ICD one on the car: the same seeds, the same scenarios."""
    icd, car = (expand(load_campaign(n)) for n in CAMPAIGNS)
    assert [r.scenario_doc for r in icd] == [r.scenario_doc for r in car]
    assert {r.run_id for r in icd}.isdisjoint(r.run_id for r in car)


@pytest.mark.parametrize("name", CAMPAIGNS)
def test_a_short_traffic_run_through_the_worker_has_the_traffic_columns(name: str) -> None:
    spec = load_campaign(name)
    run = expand(spec)[0]
    short = with_overrides(
        run.scenario_doc,
        {
            "duration_s": 40.0,
            "traffic.emergency_every_s": 0.0,
            "traffic.vehicles": 20,
            "traffic.events": [
                {"kind": "cut_in", "time_s": 10.0, "gap_m": 20.0, "rel_speed_kph": -30.0}
            ],
        },
    )
    run = dataclasses.replace(run, scenario_doc=short)
    out = execute_run(run, "aebd", spec.criteria, 600.0, "none")
    row = out.row
    assert row["status"] == "ok", row.get("traceback")
    assert row["vehicle"] == (spec.vehicle or "icd")
    assert row["traffic_distance_km"] > 0.5
    assert row["emergencies"] == 1 and row["emergencies_avoided"] == 1
    assert row["emergencies_braked"] == 1  # the cut-in 20 m ahead at 30 km/h less
    assert json.loads(row["emergencies_json"]) == [10.0]
    for kind in ("fcw", "partial", "full"):
        assert row[f"n_{kind}_unprompted"] <= row[f"n_{kind}"]
        assert row[f"n_{kind}_unprompted_calm"] <= row[f"n_{kind}_unprompted"]
        assert row[f"{kind}_per_1000km"] == pytest.approx(
            1000.0 * row[f"n_{kind}"] / row["traffic_distance_km"], rel=1e-3
        )
    acts = json.loads(row["activations_json"])
    assert len(acts) == row["n_fcw"] + row["n_partial"] + row["n_full"]
    assert "c_no_full_unprompted" in row
