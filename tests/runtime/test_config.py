"""TOML configuration: defaults, rejection with key + value + reason, check-config CLI."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import fields, replace
from pathlib import Path

import pytest

from aebd.config import AebdConfig, ConfigError, load_config, parse_config, with_bus_overrides
from aebd.core.activation import ActivationParams
from aebd.core.params import AlgorithmParams
from aebd.core.plausibility import PlausibilityParams
from aebd.physics.params import TyreParams, VehicleParams
from aebd.runtime.inputs import ICD_RADAR_DEFAULTS

ROOT = Path(__file__).resolve().parents[2]
ETC = ROOT / "etc" / "aebd.toml"


def errors_of(doc: dict[str, object]) -> list[str]:
    with pytest.raises(ConfigError) as info:
        parse_config(doc, source="t.toml")
    return info.value.errors


def test_empty_document_is_the_defaults() -> None:
    cfg = parse_config({})
    assert cfg.controller == AebdConfig().controller
    assert cfg.runtime == AebdConfig().runtime
    assert cfg.bus.interface is None and cfg.bus.clock == "monotonic"


def test_shipped_config_is_valid_lists_every_key_and_equals_the_defaults() -> None:
    cfg = load_config(ETC)
    # the core's defaults but for the ICD radar the daemon assumes, which the file lists
    # (tests/core/test_estimator_config.py)
    real = replace(AebdConfig().controller.estimator, **ICD_RADAR_DEFAULTS)
    assert cfg.controller == replace(AebdConfig().controller, estimator=real)
    assert cfg.plausibility == PlausibilityParams()
    # the installed file differs from the built-in defaults on purpose in two keys only
    assert cfg.runtime == replace(AebdConfig().runtime, mlock=True, gc_freeze=True)
    assert (cfg.bus.interface, cfg.bus.channel) == ("socketcan", "can0")
    import tomllib

    doc = tomllib.loads(ETC.read_text())
    for section, cls in (
        ("vehicle", VehicleParams),
        ("tyre", TyreParams),
        ("algorithm", AlgorithmParams),
        ("plausibility", PlausibilityParams),
        ("activation", ActivationParams),
    ):
        missing = {f.name for f in fields(cls)} - set(doc[section])
        assert not missing, f"etc/aebd.toml [{section}] lacks {sorted(missing)}"


def test_core_fields_map_by_name() -> None:
    cfg = parse_config(
        {
            "vehicle": {"mass_kg": 1500},
            "algorithm": {
                "stop_aware_ttc": True,
                "pressure_profile": "step",
                "ego_solver_steps": 20,
            },
        }
    )
    assert cfg.controller.vehicle.mass_kg == 1500.0
    assert isinstance(cfg.controller.vehicle.mass_kg, float)
    assert cfg.controller.algorithm.stop_aware_ttc is True
    assert cfg.controller.algorithm.pressure_profile == "step"
    assert cfg.controller.algorithm.ego_solver_steps == 20


@pytest.mark.parametrize(
    ("doc", "key", "value", "reason"),
    [
        ({"vehicle": {"mass": 1.0}}, "vehicle.mass", "1.0", "unknown key"),
        ({"nonsense": {}}, "nonsense", "{...}", "unknown section"),
        ({"vehicle": {"mass_kg": "heavy"}}, "vehicle.mass_kg", "'heavy'", "must be a number"),
        ({"vehicle": {"mass_kg": -5.0}}, "vehicle.mass_kg", "-5.0", "must be > 0"),
        ({"vehicle": {"mass_kg": True}}, "vehicle.mass_kg", "True", "must be a number"),
        ({"algorithm": {"ttc_emerg_s": 6.0}}, "algorithm.ttc_emerg_s", "6.0", "ttc_brake_s"),
        (
            {"algorithm": {"ego_solver_steps": 2.5}},
            "algorithm.ego_solver_steps",
            "2.5",
            "must be an integer",
        ),
        (
            {"algorithm": {"pressure_profile": "wavy"}},
            "algorithm.pressure_profile",
            "'wavy'",
            "'cubic' or 'step'",
        ),
        (
            {"algorithm": {"stop_aware_ttc": "yes"}},
            "algorithm.stop_aware_ttc",
            "'yes'",
            "true or false",
        ),
        ({"bus": {"clock": "sundial"}}, "bus.clock", "'sundial'", "'monotonic' or 'bus'"),
        ({"bus": {"interface": 3}}, "bus.interface", "3", "must be a string"),
        ({"bus": {"bus_args": {"port": [1]}}}, "bus.bus_args.port", "[1]", "string, number"),
        ({"bus": {"bus_args": 5}}, "bus.bus_args", "5", "must be a table"),
        ({"inputs": {"radar_period_s": 0.0}}, "inputs.radar_period_s", "0.0", "> 0"),
        ({"runtime": {"status_period_cycles": 11}}, "runtime.status_period_cycles", "11", "20 ms"),
        ({"runtime": {"realtime_priority": 100}}, "runtime.realtime_priority", "100", "1..99"),
        ({"runtime": {"log_level": "chatty"}}, "runtime.log_level", "'chatty'", "debug"),
        ({"plausibility": {"debounce_cycles": 0}}, "plausibility.debounce_cycles", "0", "[1, 50]"),
        ({"vehicle": 3}, "vehicle", "3", "must be a table"),
    ],
)
def test_bad_values_are_rejected_with_key_value_and_reason(
    doc: dict[str, object], key: str, value: str, reason: str
) -> None:
    errors = errors_of(doc)
    assert len(errors) == 1, errors
    line = errors[0]
    assert line.startswith(f"t.toml: {key} = {value}"), line
    assert reason in line
    assert "\n" not in line


def test_all_problems_are_reported_at_once() -> None:
    errors = errors_of(
        {"bus": {"foo": 1, "clock": "x"}, "tyre": {"p_ex1": 3.0}, "runtime": {"mlock": 1}}
    )
    assert len(errors) == 4, errors


def test_cli_overrides_the_bus_section() -> None:
    cfg = parse_config(
        {"bus": {"interface": "socketcan", "channel": "can0", "bus_args": {"a": 1, "b": 2}}}
    )
    over = with_bus_overrides(cfg, channel="vcan0", bus_args={"b": 3}, clock="bus")
    assert over.bus.interface == "socketcan" and over.bus.channel == "vcan0"
    assert dict(over.bus.bus_args) == {"a": 1, "b": 3} and over.bus.clock == "bus"


def test_unreadable_and_broken_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[bus\n")
    with pytest.raises(ConfigError, match="TOML syntax error") as info:
        load_config(bad)
    assert len(info.value.errors) == 1


def _aebd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "aebd", *args], capture_output=True, text=True, timeout=60
    )


def test_check_config_cli_ok_and_errors(tmp_path: Path) -> None:
    ok = _aebd("check-config", str(ETC))
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("OK ") and "interface=socketcan" in ok.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text('[vehicle]\nmass_kg = "heavy"\n[algorithm]\nttc_brake_s = -1.0\n[wat]\nx = 1\n')
    res = _aebd("check-config", str(bad))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 3, res.stderr
    assert all(line.startswith(f"{bad}: ") for line in lines)
    assert "Traceback" not in res.stderr
    broken = tmp_path / "broken.toml"
    broken.write_bytes(b"\xff\xfe[")
    res = _aebd("check-config", str(broken))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.stderr


def test_run_with_a_bad_config_exits_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[runtime]\nspin_margin_us = -4\n")
    res = _aebd("run", "--config", str(bad), "--interface", "virtual", "--channel", "x")
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "runtime.spin_margin_us = -4" in res.stderr and "Traceback" not in res.stderr


def test_version_and_no_command() -> None:
    res = _aebd("--version")
    assert res.returncode == 0 and res.stdout.startswith("aebd ")
    res = _aebd()
    assert res.returncode == 2 and "command is required" in res.stderr


def test_the_paper_profile_fills_in_its_keys_under_the_file() -> None:
    paper = parse_config({"algorithm": {"profile": "paper"}})
    assert paper.profile == "paper"
    assert paper.controller.estimator.mode == "off"
    # a key the file sets wins over its profile; the others keep the profile's value
    mine = parse_config(
        {"algorithm": {"profile": "paper", "ttc_brake_s": 4.5}, "estimator": {"mode": "auto"}}
    )
    assert mine.controller.estimator.mode == "auto"
    assert mine.controller.algorithm.ttc_brake_s == 4.5
    # the profile's estimator keys count as given (a car's input stage keeps them)
    assert "mode" in paper.estimator_keys
    assert parse_config({"algorithm": {"profile": "default"}}).controller == AebdConfig().controller


def test_an_unknown_profile_is_one_line() -> None:
    assert errors_of({"algorithm": {"profile": "fast"}}) == [
        "t.toml: algorithm.profile = 'fast': unknown profile (known: default, paper)"
    ]
    assert errors_of({"algorithm": {"profile": 5}}) == [
        "t.toml: algorithm.profile = 5: unknown profile (known: default, paper)"
    ]
