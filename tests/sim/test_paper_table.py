"""The paper table of ``hil_sim sweep``: one configuration, or two side by side."""

from __future__ import annotations

from hil_sim.tables import paper_table


def _rep(scenario: str, first_pressure: float | None, abs_on: bool = True) -> dict[str, object]:
    return {
        "scenario": scenario,
        "abs_enabled": abs_on,
        "partial_first_pressure_s": first_pressure,
        "first_partial_s": 0.54,
    }


def test_two_configurations_get_two_pairs_of_columns() -> None:
    default = [_rep("paper_full", 0.004), _rep("paper_full_abs_off", 0.006, abs_on=False)]
    seed = [_rep("paper_full", None), _rep("paper_full_abs_off", None, abs_on=False)]
    one = paper_table(default, markdown=True)
    assert one.splitlines()[0].startswith("| scenario | figure | paper | ABS on | ABS off |")
    two = paper_table(default, markdown=True, profile_reports=seed)
    head = two.splitlines()[0]
    assert "| default, ABS on | default, ABS off | paper, ABS on | paper, ABS off |" in head
    row = next(r for r in two.splitlines() if "partial start to first pressure" in r)
    assert row.split(" | ")[3:7] == ["0.004", "0.006", "-", "-"]
