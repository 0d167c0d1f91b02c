"""The HTML report's traffic section from rows alone (no SUMO): rates per 1,000 km summed
over the runs of a network, and a map with each activation where it happened."""

from __future__ import annotations

import json
from typing import Any

from hil_sim.campaign.traffic_section import traffic_section
from tests.traffic.harness import traffic_doc


def _row(km: float, acts: list[list[Any]], **more: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "status": "ok",
        "scenario_json": json.dumps(traffic_doc("highway_traffic")),
        "traffic_distance_km": km,
        "traffic_hours": km / 100.0,
        "activations_json": json.dumps(acts),
        "min_ttc_true_s": 4.5,
        "emergencies": 2,
        "emergencies_avoided": 2,
        "emergencies_braked": 2,
        "collision": False,
    }
    for kind in ("fcw", "partial", "full"):
        row[f"n_{kind}"] = sum(1 for a in acts if a[0] == kind)
        row[f"n_{kind}_unprompted"] = sum(1 for a in acts if a[0] == kind and not a[4])
    row.update(more)
    return row


def test_rates_are_summed_over_the_runs_and_the_map_is_drawn() -> None:
    rows = [
        _row(40.0, [["partial", 10.0, 5.0, 2.0, True], ["fcw", 9.5, 4.0, 2.0, False]]),
        _row(60.0, [["full", 30.0, 100.0, -20.0, True]], min_ttc_true_s=2.0),
        {"status": "error"},
    ]
    figures: list[tuple[bytes, str]] = []

    def img(png: bytes, alt: str) -> str:
        figures.append((png, alt))
        return f"<img alt='{alt}'>"

    page = traffic_section(rows, img)
    cells = page.split("<tr>")[2]
    # 100 km in all: 1 FCW (unprompted), 1 partial (prompted), 1 FULL (prompted)
    assert "<td>2</td><td>1.00</td><td>100</td>" in cells
    assert "<td>10</td><td>10</td><td>10</td><td>0</td><td>10</td><td>0</td>" in cells
    assert "<td>2.00</td>" in cells and "<td>4 of 4</td>" in cells
    assert len(figures) == 1 and figures[0][0].startswith(b"\x89PNG")


def test_no_traffic_rows_no_section() -> None:
    assert traffic_section([{"status": "ok", "min_gap_m": 3.0}], lambda p, a: "") == ""
