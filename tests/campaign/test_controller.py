"""The controller plugin: found by name, same commands as the harness, no aebd.core in
hil_sim's campaign modules until a campaign runs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hil_sim.campaign.controller import ControllerLookupError, available, load_controller
from hil_sim.campaign.runs import RunSpec
from hil_sim.campaign.worker import execute_run, run_in_process
from hil_sim.scenario import load_scenario
from hil_sim.spawn import controller_config
from tests.campaign.conftest import ROOT
from tests.closed_loop.harness import run_in_process as harness_run
from tests.closed_loop.harness import run_vehicle_in_process as harness_vehicle_run
from tests.test_layering import CONTROLLER, _loaded_at_run_time, _modules


def test_the_entry_point_finds_aebd() -> None:
    from aebd.runtime.inprocess import attach

    assert "aebd" in available()
    assert load_controller("aebd") is attach
    assert load_controller("aebd.runtime.inprocess:attach") is attach


def test_an_unknown_controller_says_what_is_installed() -> None:
    with pytest.raises(ControllerLookupError, match=r"'nope'.*installed: .*aebd"):
        load_controller("nope")
    with pytest.raises(ControllerLookupError, match="cannot load"):
        load_controller("no.such.module:attach")


def test_the_campaign_modules_load_no_controller_at_import() -> None:
    modules = [m for m in _modules("hil_sim") if "campaign" in m]
    assert "hil_sim.campaign.engine" in modules and "hil_sim.cli.campaign_cmd" in modules
    results = _loaded_at_run_time(modules, CONTROLLER)
    assert len(results) == len(modules)
    assert [r for r in results if r.get("loaded") or r.get("error")] == []


def test_the_controller_is_loaded_only_when_a_run_starts() -> None:
    """Through the plugin (at run time) aebd.core is loaded, as it must be: the check can fail."""
    probe = (
        "import sys, json\n"
        "from hil_sim.campaign.controller import load_controller\n"
        "before = any(m.startswith('aebd.core') for m in sys.modules)\n"
        "load_controller('aebd')\n"
        "after = any(m.startswith('aebd.core') for m in sys.modules)\n"
        "print(json.dumps([before, after]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        check=True,
    )
    assert json.loads(out.stdout) == [False, True]


def _run_spec(
    name: str, controller_doc: dict[str, object] | None = None, vehicle: str | None = None
) -> RunSpec:
    from hil_sim.campaign.docs import scenario_doc

    label, doc = scenario_doc(name)
    return RunSpec(
        0,
        "x" * 16,
        "",
        label,
        -1,
        None,
        (),
        (),
        1,
        0,
        doc,
        controller_doc or controller_config(load_scenario(name), {}, vehicle is None),
        vehicle,
    )


def test_the_plugin_gives_the_harness_commands_bit_for_bit() -> None:
    ours = run_in_process(_run_spec("paper_partial"), "aebd")
    ref = harness_run("paper_partial")
    assert ours.log.cmd_hex == ref.log.cmd_hex
    assert ours.report["brake_cmd_sha256"] == ref.report["brake_cmd_sha256"]


def test_on_a_car_profile_the_plugin_gives_the_harness_commands_bit_for_bit() -> None:
    """The profile-aware plugin: the car's stages on its two channels, as the harness (and
    ``aebd run --vehicle``) builds them; the row says which car."""
    ours = run_in_process(_run_spec("paper_partial", vehicle="toyota_rav4_2017"), "aebd")
    ref = harness_vehicle_run("paper_partial", "toyota_rav4_2017")
    assert ours.report["state_sequence"] == ref.report["state_sequence"]
    assert any("PARTIAL" in state for _, state in ours.report["state_sequence"])
    assert ours.log.cmd_hex == ref.log.cmd_hex and ours.log.cmd_hex
    icd = run_in_process(_run_spec("paper_partial"), "aebd")
    assert icd.log.cmd_hex != ours.log.cmd_hex  # the car's own command frames, not the ICD's
    row = execute_run(
        _run_spec("paper_partial", vehicle="toyota_rav4_2017"), "aebd", (), 60.0, "none"
    ).row
    assert row["status"] == "ok" and row["vehicle"] == "toyota_rav4_2017"


def test_the_plugin_refuses_a_wrong_set_of_channels_in_one_line() -> None:
    from aebd.runtime.inprocess import attach
    from hil_sim.pairbus import PairBus

    a, b = PairBus.pair("x")
    try:
        with pytest.raises(ValueError, match=r"needs one bus per channel role") as info:
            attach(b, {}, vehicle="toyota_rav4_2017")
        assert "\n" not in str(info.value)
        with pytest.raises(ValueError, match="no such vehicle profile"):
            attach(b, {}, vehicle="no_such_car")
    finally:
        a.shutdown()
        b.shutdown()


def test_a_run_that_raises_is_a_row_with_its_traceback() -> None:
    out = execute_run(_run_spec("paper_full"), "tests.campaign.faulty:attach", (), 60.0, "failed")
    row = out.row
    assert row["status"] == "error" and not row["passed"]
    assert "faulty controller: tick 100" in row["error"]
    assert "faulty_pump" in row["traceback"]


def test_a_run_over_its_time_limit_is_a_timeout_row() -> None:
    out = execute_run(_run_spec("paper_full"), "aebd", (), 0.001, "none")
    assert out.row["status"] == "timeout"
    assert "time limit of 0.001 s" in out.row["error"]
    assert "RunTimeLimitError" in out.row["traceback"]
