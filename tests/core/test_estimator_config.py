"""The ``[estimator]`` section: shipped with every key at the daemon's default, validated one
line per bad key (through aebd.config, like every core parameter)."""

from __future__ import annotations

import tomllib
from dataclasses import fields, replace
from pathlib import Path

import pytest

from aebd.codec import load_database
from aebd.config import AebdConfig, ConfigError, load_config, parse_config
from aebd.core.params import LeadEstimatorParams
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.inputs import EXACT_ICD_RADAR, ICD_RADAR_DEFAULTS

ETC = Path(__file__).resolve().parents[2] / "etc" / "aebd.toml"


def test_shipped_file_lists_every_estimator_key_at_its_default() -> None:
    """The installed file says what the daemon assumes without one: the core's defaults,
    and on the ICD bus a real radar (``ICD_RADAR_DEFAULTS``: the estimator on)."""
    doc = tomllib.loads(ETC.read_text())
    assert {f.name for f in fields(LeadEstimatorParams)} == set(doc["estimator"])
    shipped = load_config(ETC)
    assert shipped.controller.estimator == replace(LeadEstimatorParams(), **ICD_RADAR_DEFAULTS)
    assert not LeadEstimatorParams().active  # the core's own: an exact radar

    def icd(config: AebdConfig) -> LeadEstimatorParams:
        return ControlCycle(config, load_database()).params.estimator

    assert icd(shipped) == icd(AebdConfig()) == shipped.controller.estimator
    assert icd(AebdConfig()).active


def test_an_icd_radar_is_real_unless_declared() -> None:
    """Each key left out takes the real radar's value; all four 0 declares an exact radar
    (the simulator's), which bypasses the estimator."""

    def icd(doc: dict[str, object]) -> LeadEstimatorParams:
        return ControlCycle(parse_config(doc), load_database()).params.estimator

    part = icd({"estimator": {"gap_std_m": 0.2}})
    assert part.gap_std_m == 0.2 and part.latency_s == ICD_RADAR_DEFAULTS["latency_s"]
    exact = {"estimator": dict(EXACT_ICD_RADAR)}
    assert not icd(exact).active
    # the seed's profile: mode = "off", whatever the radar
    assert not icd({"algorithm": {"profile": "paper"}}).active


def test_keys_map_by_name() -> None:
    cfg = parse_config(
        {"estimator": {"latency_s": 0.05, "gap_std_m": 0.1, "accel_reported": False}}
    )
    est = cfg.controller.estimator
    assert (est.latency_s, est.gap_std_m, est.accel_reported) == (0.05, 0.1, False)
    assert est.active


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"latency_s": 0.5}, "estimator.latency_s = 0.5: must be in [0, 0.2]"),
        ({"mode": "kalman"}, "estimator.mode = 'kalman': must be 'auto', 'filter' or 'off'"),
        ({"gap_std_m": -0.1}, "estimator.gap_std_m = -0.1: must be in [0, 10]"),
        ({"jerk_psd_m2ps5": 0.0}, "estimator.jerk_psd_m2ps5 = 0.0: must be > 0"),
        ({"latency": 0.02}, "estimator.latency = 0.02: unknown key"),
        ({"accel_reported": 1}, "estimator.accel_reported = 1: must be true or false"),
    ],
)
def test_a_bad_key_is_one_line(table: dict[str, object], needle: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({"estimator": table}, source="t.toml")
    assert len(info.value.errors) == 1
    assert needle in info.value.errors[0], info.value.errors


def test_a_bad_estimator_cli_is_one_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text("[estimator]\nlatency_s = -1.0\n")
    out = subprocess.run(
        [sys.executable, "-m", "aebd", "check-config", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 2
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "estimator.latency_s" in lines[0], out.stderr
