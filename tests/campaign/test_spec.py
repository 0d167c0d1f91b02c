"""Campaign files: validation (one line, key and reason), expansion, seeds, overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_sim.campaign.docs import set_key
from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import CampaignError, load_campaign
from hil_sim.campaign.standards import STANDARDS, r152_max_impact_kph
from tests.campaign.conftest import TINY, run_campaign_cli, write_campaign


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ('scenarios = ["paper_full"]\nsampels = 3\n', "sampels: unknown key"),
        ("seed = 1\n", "scenarios: give base scenarios, a standard, or both"),
        ('standard = "euro_ncap_xyz"\n', "standard: 'euro_ncap_xyz' is not one of"),
        ('standard = "un_r152"\ncells = ["CCRs"]\n', "cells: 'CCRs' is not a grid or cell"),
        ('scenarios = ["no_such_scenario"]\n', "scenarios: no_such_scenario: unknown scenario"),
        (
            'vehicle = "no_such_car"\nscenarios = ["paper_full"]\n',
            "vehicle: no_such_car: no such vehicle profile",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "road..friction"\nvalues = [1]\n',
            "axis[0].key: road..friction: not a key path",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "road.friction"\ndist = "gamma"\n',
            "axis[0].dist: 'gamma' is not one of",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "road.friction"\ndist = "uniform"\n'
            "low = 1.0\nhigh = 0.5\n",
            "axis[0].high: 0.5 out of range",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "road.friction"\nvalues = [0.5, 7.0]\n',
            "road.friction: 7.0 out of range",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "lead.segmnts[0].accel_mps2"\n'
            "values = [-3.0]\n",
            "lead.segmnts: unknown key",
        ),
        (
            'scenarios = ["paper_full"]\n[[criterion]]\nmetric = "collision"\nop = "=<"\n'
            "value = false\n",
            "criterion[0].op: '=<' is not one of",
        ),
        (
            'scenarios = ["paper_full"]\n[[axis]]\nkey = "road.friction"\nvalues = [0.5]\n'
            '[report]\nheatmaps = [["road.friction", "ego.speed_kph"]]\n',
            "report.heatmaps[0]: must be a pair of axis keys",
        ),
    ],
)
def test_a_bad_campaign_is_one_line_with_key_and_reason(
    tmp_path: Path, body: str, needle: str
) -> None:
    path = write_campaign(tmp_path, body)
    with pytest.raises(CampaignError) as info:
        expand(load_campaign(str(path)))
    text = str(info.value)
    assert needle in text
    assert "\n" not in text
    assert text.startswith(str(path))


def test_the_command_line_says_it_in_one_line_without_a_traceback(tmp_path: Path) -> None:
    bad_axis = write_campaign(
        tmp_path,
        'scenarios = ["paper_full"]\n[[axis]]\nkey = "radar.dropout_prob"\nvalues = [2.0]\n',
        "bad_axis",
    )
    bad_ctl = write_campaign(
        tmp_path, 'scenarios = ["paper_full"]\n[aebd.algorithm]\nttc_brak_s = 4.0\n', "bad_ctl"
    )
    for path, needle in ((bad_axis, "dropout_prob"), (bad_ctl, "algorithm.ttc_brak_s")):
        proc = run_campaign_cli(path, tmp_path / "out", "--no-report", timeout_s=120)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr


def test_expansion_is_reproducible_and_seeds_do_not_depend_on_order(tmp_path: Path) -> None:
    path = write_campaign(tmp_path, TINY)
    a = expand(load_campaign(str(path)))
    b = expand(load_campaign(str(path)))
    assert [(r.run_id, r.seed, r.params) for r in a] == [(r.run_id, r.seed, r.params) for r in b]
    assert len(a) == 4 and len({r.run_id for r in a}) == 4
    assert len({r.seed for r in a}) == 4
    # The radar's own seed is the run's seed, so the noise differs from draw to draw.
    assert all(r.scenario_doc["radar"]["seed"] == r.seed for r in a)
    # Another base scenario in front changes no run of the first one.
    more = write_campaign(
        tmp_path,
        TINY.replace('["stationary_target"]', '["paper_full", "stationary_target"]'),
        "more",
    )
    c = {r.run_id: r.params for r in expand(load_campaign(str(more)))}
    assert all(c[r.run_id] == r.params for r in a)
    # Another campaign seed gives other draws.
    other = write_campaign(tmp_path, TINY.replace("seed = 11", "seed = 12"), "other")
    assert [r.params for r in expand(load_campaign(str(other)))] != [r.params for r in a]


def test_overrides_replace_the_other_unit_and_create_tables() -> None:
    doc: dict[str, object] = {"ego": {"speed_mps": 10.0}}
    set_key(doc, "ego.speed_kph", 50.0)
    set_key(doc, "lead.segments[1].accel_mps2", -4.0)
    set_key(doc, "aebd.algorithm.ttc_brake_s", 4.5)
    assert doc == {
        "ego": {"speed_kph": 50.0},
        "lead": {"segments": [{}, {"accel_mps2": -4.0}]},
        "aebd": {"algorithm": {"ttc_brake_s": 4.5}},
    }


def test_the_shipped_campaigns_expand() -> None:
    sizes = {
        n: len(expand(load_campaign(n)))
        for n in ("euro_ncap_ccr", "un_r152", "calibration_ttc", "monte_carlo")
    }
    ncap = len(STANDARDS["euro_ncap_ccr"]().cells)
    assert ncap == 9 + 11 + 4  # CCRs 10-50, CCRm 30-80 (5 km/h steps), CCRb 2 x 2
    assert sizes == {
        "euro_ncap_ccr": ncap,
        "un_r152": 13,
        "calibration_ttc": 9 * (ncap + 2),
        "monte_carlo": 1000,
    }


def test_standard_rules_score_by_the_bands() -> None:
    std = STANDARDS["euro_ncap_ccr"]()
    ccrs50 = next(c for c in std.cells if c.label == "CCRs 50 km/h")
    assert ccrs50.judge({"impact_speed_kph": 0.0}).score == 1.0
    assert ccrs50.judge({"impact_speed_kph": 20.0}).score == 0.5
    assert ccrs50.judge({"impact_speed_kph": 45.0}).score == 0.0
    # CCRb is scored as CCRs at 50 km/h, by the VUT's own speed at impact (Vimpact), which a
    # braking target makes higher than the closing speed.
    ccrb = next(c for c in std.cells if c.label == "CCRb 12 m -6 m/s2")
    assert ccrb.judge({"impact_vut_speed_kph": 4.9, "impact_speed_kph": 1.0}).score == 1.0
    assert ccrb.judge({"impact_vut_speed_kph": 20.0, "impact_speed_kph": 4.0}).score == 0.5
    assert ccrb.judge({"impact_vut_speed_kph": 40.0}).score == 0.0
    # R152 5.2.1.4 (M1, the stricter mass column): 15 km/h at 45 km/h, 0 at 42 km/h. The
    # earlier table (from memory) had 10 and 0: 11 km/h at 45 km/h now passes.
    r152 = STANDARDS["un_r152"]()
    st45 = next(c for c in r152.cells if c.label == "R152 stationary 45 km/h")
    assert st45.judge({"impact_speed_kph": 14.0, "warning_lead_s": 1.0}).passed
    assert st45.judge({"impact_speed_kph": 11.0, "warning_lead_s": 1.0}).passed
    assert not st45.judge({"impact_speed_kph": 16.0, "warning_lead_s": 1.0}).passed
    assert not st45.judge({"impact_speed_kph": 0.0, "warning_lead_s": 0.5}).passed
    assert not st45.judge({"impact_speed_kph": 0.0, "warning_lead_s": None}).passed
    st42 = next(c for c in r152.cells if c.label == "R152 stationary 42 km/h")
    assert not st42.judge({"impact_speed_kph": 1.0, "warning_lead_s": 1.0}).passed


def test_r152_table_takes_the_next_higher_listed_speed() -> None:
    assert r152_max_impact_kph(53.0, moving=False) == 30.0  # the footnote's own example
    assert r152_max_impact_kph(41.0, moving=False) == 0.0  # 42 km/h: 10 / 0, the stricter
    assert r152_max_impact_kph(40.0, moving=True) == 0.0
    assert r152_max_impact_kph(45.0, moving=True) is None  # no moving-target requirement
    assert r152_max_impact_kph(61.0, moving=False) is None


def test_standard_score_weights_by_the_protocols_points() -> None:
    std = STANDARDS["euro_ncap_ccr"]()
    rows = [{"grid": c.grid, "cell": c.label, "score": 1.0} for c in std.cells]
    assert std.score(rows) == (1.0, {"CCRs": 1.0, "CCRm": 1.0, "CCRb": 1.0})
    # CCRs 15 km/h has 2 of CCRs' 14 points (SA v10.4.1 3.3.2): failing it costs 2/14.
    for r in rows:
        if r["cell"] == "CCRs 15 km/h":
            r["score"] = 0.0
    total, per_grid = std.score(rows)
    assert per_grid["CCRs"] == 12.0 / 14.0
    assert abs(total - (12.0 / 14.0 + 2.0) / 3.0) < 1e-12
    assert not std.verified and all(c.verified for c in std.cells if c.grid == "CCRb")
    assert STANDARDS["un_r152"]().verified
