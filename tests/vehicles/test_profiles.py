"""Vehicle profiles: the shipped ones load and fit their DBCs; every bad key is its own line."""

from __future__ import annotations

import copy
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest

from aebd.cli import main
from aebd.codec.database import default_dbc_path
from aebd.physics.params import VehicleParams
from aebd.vehicles import ProfileError, list_profiles, load_profile, parse_profile
from aebd.vehicles.check import check_profile_against_dbcs
from aebd.vehicles.load import PROFILES_DIR

SHIPPED = ("hyundai_kona_ev_2019", "icd", "toyota_rav4_2017")


def _doc(name: str) -> dict[str, Any]:
    return tomllib.loads((PROFILES_DIR / f"{name}.toml").read_text())


def _errors(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(ProfileError) as info:
        parse_profile(doc, source="P", base_dir=PROFILES_DIR)
    assert all(line.startswith("P: ") for line in info.value.errors)
    return [line[3:] for line in info.value.errors]


def test_shipped_profiles_are_listed() -> None:
    assert tuple(list_profiles()) == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_profile_loads_and_fits_its_dbcs(name: str) -> None:
    profile = load_profile(name)
    assert profile.name == name
    assert check_profile_against_dbcs(profile) == []
    assert profile.transmit_default == (name == "icd")


def test_the_shipped_channels_and_dbcs() -> None:
    rav4 = load_profile("toyota_rav4_2017")
    assert {r: (c.default_channel, c.dbc_path.name) for r, c in rav4.channels.items()} == {
        "powertrain": ("can0", "toyota_new_mc_pt_generated.dbc"),
        "radar": ("can1", "toyota_adas.dbc"),
    }
    assert rav4.radar_tracks is not None
    assert rav4.radar_tracks.message_names() == tuple(f"TRACK_A_{i}" for i in range(16))
    assert rav4.messages["TRACK_A_15"].channel == "radar"
    kona = load_profile("hyundai_kona_ev_2019")
    assert [c.dbc_path.name for c in kona.channels.values()] == ["hyundai_can_generated.dbc"]
    assert kona.inputs["lead_gap_m"].message == "SCC11"


def test_vehicle_data_the_cars_and_the_papers() -> None:
    paper = VehicleParams()
    icd = load_profile("icd")
    assert icd.params == paper and icd.car_params == ()
    kona = load_profile("hyundai_kona_ev_2019")
    assert kona.params.mass_kg == 1821.0 and "mass_kg" in kona.car_params
    assert kona.params.rolling_radius_m == paper.rolling_radius_m
    assert kona.params.brake_gain_nm_per_mpa == paper.brake_gain_nm_per_mpa


def test_icd_profile_maps_every_icd_signal_one_to_one() -> None:
    from aebd.icd import PERIODS_S, SIGNAL_RANGES

    icd = load_profile("icd")
    used = {s for i in icd.inputs.values() for s in i.signals}
    out = icd.outputs["brake"]
    used |= {out.signal, out.mode_signal or "", *out.active}
    assert icd.status is not None
    used |= set(icd.status.signals.values())
    assert used == set(SIGNAL_RANGES) - {"SIM_TICK", "SIM_PERIOD_US"}
    assert {n: m.period_s for n, m in icd.messages.items()} == PERIODS_S
    assert {m.protection for m in icd.messages.values()} == {"icd"}


def test_optional_inputs_get_their_defaults() -> None:
    icd = load_profile("icd")
    assert icd.inputs["yaw_rate_radps"].constant == 0.0
    rav4 = load_profile("toyota_rav4_2017")
    assert rav4.inputs["aeb_switch_on"].constant == 1.0
    assert "lead_gap_m" not in rav4.inputs  # from the radar tracks


BAD_CASES: list[tuple[str, Any, str]] = [
    ("extra section", lambda d: d.update(bogus=1), "bogus = 1: unknown section"),
    (
        "vehicle key",
        lambda d: d["vehicle"].update(colour="red"),
        "vehicle.colour = 'red': unknown key",
    ),
    ("vehicle name", lambda d: d["vehicle"].pop("name"), "vehicle.name: missing (a string)"),
    (
        "params key",
        lambda d: d["vehicle"].update(params={"mass": 1}),
        "vehicle.params.mass = 1: unknown key",
    ),
    (
        "params value",
        lambda d: d["vehicle"].update(params={"mass_kg": -1.0}),
        "vehicle.mass_kg = -1.0: must be > 0",
    ),
    (
        "params type",
        lambda d: d["vehicle"].update(params={"mass_kg": "x"}),
        "vehicle.params.mass_kg = 'x': must be a number",
    ),
    (
        "transmit type",
        lambda d: d["vehicle"].update(transmit_default="yes"),
        "vehicle.transmit_default = 'yes': must be true or false",
    ),
    (
        "channel dbc",
        lambda d: d["channels"]["bus"].update(dbc="nope.dbc"),
        "channels.bus.dbc = 'nope.dbc': no such file",
    ),
    (
        "channel role",
        lambda d: d.update(channels={"Bus": d["channels"]["bus"]}),
        "channels.Bus: role must be lower case",
    ),
    (
        "channel key",
        lambda d: d["channels"]["bus"].update(bitrate=500),
        "channels.bus.bitrate = 500: unknown key",
    ),
    (
        "no channel name",
        lambda d: d["channels"]["bus"].pop("default_channel"),
        "channels.bus.default_channel: missing",
    ),
    (
        "scheme",
        lambda d: d["messages"]["RADAR_LEAD"].update(protection="bmw"),
        "messages.RADAR_LEAD.protection = 'bmw': must be one of none, icd",
    ),
    (
        "period",
        lambda d: d["messages"]["RADAR_LEAD"].update(period_s=0),
        "messages.RADAR_LEAD.period_s = 0: must be > 0",
    ),
    (
        "long period",
        lambda d: d["messages"]["RADAR_LEAD"].update(period_s=60),
        "messages.RADAR_LEAD.period_s = 60: must be <= 10 s",
    ),
    (
        "message key",
        lambda d: d["messages"]["RADAR_LEAD"].update(id=288),
        "messages.RADAR_LEAD.id = 288: unknown key",
    ),
    (
        "unknown input",
        lambda d: d["inputs"].update(lead_colour={"constant": 1}),
        "inputs.lead_colour: unknown input",
    ),
    (
        "missing input",
        lambda d: d["inputs"].pop("ego_speed_mps"),
        "inputs.ego_speed_mps: missing (the controller needs it",
    ),
    (
        "undeclared message",
        lambda d: d["inputs"]["ego_speed_mps"].update(message="SPEED"),
        "inputs.ego_speed_mps.message = 'SPEED': not declared in [messages]",
    ),
    (
        "unknown unit",
        lambda d: d["inputs"]["ego_speed_mps"].update(unit="furlong/fortnight"),
        "inputs.ego_speed_mps.unit = 'furlong/fortnight': unknown unit",
    ),
    (
        "wrong dimension",
        lambda d: d["inputs"]["ego_speed_mps"].update(unit="bar"),
        "inputs.ego_speed_mps.unit = 'bar': is a pressure, the input needs a speed (m/s)",
    ),
    (
        "missing unit",
        lambda d: d["inputs"]["ego_speed_mps"].pop("unit"),
        "inputs.ego_speed_mps.unit: missing",
    ),
    (
        "signal and signals",
        lambda d: d["inputs"]["ego_speed_mps"].update(signals=["A"]),
        "inputs.ego_speed_mps: give exactly one of signal",
    ),
    (
        "zero scale",
        lambda d: d["inputs"]["ego_speed_mps"].update(scale=0),
        "inputs.ego_speed_mps.scale = 0: must not be 0",
    ),
    (
        "invert float",
        lambda d: d["inputs"]["ego_speed_mps"].update(invert=True),
        "inputs.ego_speed_mps.invert = true: only for true/false inputs",
    ),
    (
        "constant and message",
        lambda d: d["inputs"]["ego_speed_mps"].update(constant=1.0),
        "inputs.ego_speed_mps: constant excludes message, signal, unit",
    ),
    (
        "bool constant",
        lambda d: d["inputs"].update(brake_pedal={"constant": 2}),
        "inputs.brake_pedal.constant = 2: must be true or false",
    ),
    (
        "output kind",
        lambda d: d["outputs"]["brake"].update(kind="torque"),
        "outputs.brake.kind = 'torque': must be one of pressure, force_n, decel_mps2",
    ),
    (
        "output unit",
        lambda d: d["outputs"]["brake"].update(unit="N"),
        "outputs.brake.unit = 'N': is a force, the input needs a pressure",
    ),
    (
        "output limit",
        lambda d: d["outputs"]["brake"].update(limit=-1),
        "outputs.brake.limit = -1: must be > 0",
    ),
    (
        "output direction",
        lambda d: d["outputs"]["brake"].update(direction="up"),
        "outputs.brake.direction = 'up': must be one of positive, negative",
    ),
    (
        "output constant",
        lambda d: d["outputs"]["brake"].update(constant={"X": "y"}),
        "outputs.brake.constant.X = 'y': must be a number or true/false",
    ),
    (
        "output mirror",
        lambda d: d["outputs"]["brake"].update(mirror="X"),
        "outputs.brake.mirror = 'X': must be a list of signal names",
    ),
    ("no outputs", lambda d: d.update(outputs={}), "outputs: missing (at least one"),
    (
        "status field",
        lambda d: d["status"]["signals"].update(speed="X"),
        "status.signals.speed = 'X': unknown key",
    ),
    ("status missing", lambda d: d["status"]["signals"].pop("fcw"), "status.signals.fcw: missing"),
    ("not a table", lambda d: d.update(inputs=3), "inputs = 3: must be a table ([inputs])"),
]


@pytest.mark.parametrize(("label", "mutate", "expected"), BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_each_bad_key_is_its_own_line(label: str, mutate: Any, expected: str) -> None:
    doc = copy.deepcopy(_doc("icd"))
    mutate(doc)
    errors = _errors(doc)
    assert any(e.startswith(expected) for e in errors), errors
    assert len(errors) == 1 or label in ("no outputs", "not a table"), errors


def test_all_bad_keys_at_once_each_reported() -> None:
    doc = copy.deepcopy(_doc("icd"))
    skip = ("params", "channel role", "long period")  # same keys as other cases
    cases = [c for c in BAD_CASES[:14] if not c[0].startswith(skip)]
    for _label, mutate, _expected in cases:
        mutate(doc)
    errors = _errors(doc)
    assert len(errors) == len(cases), errors
    for _label, _mutate, expected in cases:
        assert any(e.startswith(expected) for e in errors), (expected, errors)


def test_radar_track_errors() -> None:
    doc = copy.deepcopy(_doc("toyota_rav4_2017"))
    doc["radar_tracks"]["pattern"] = "TRACK_A"
    doc["radar_tracks"]["count"] = 100
    doc["radar_tracks"]["fields"]["gap_m"]["unit"] = "s"
    del doc["radar_tracks"]["fields"]["valid"]
    doc["inputs"]["lead_gap_m"] = {"constant": 1.0}
    errors = _errors(doc)
    assert errors == [
        "radar_tracks.pattern = 'TRACK_A': must contain {index}",
        "radar_tracks.count = 100: must be an integer 0..64",
        "radar_tracks.fields.gap_m.unit = 's': is a time, the input needs a length (m)",
        "radar_tracks.fields.valid: missing (signal and unit)",
        "inputs.lead_gap_m: the lead comes from [radar_tracks] in this profile",
    ], errors


@pytest.mark.parametrize(
    ("field", "scale", "expected"),
    [
        ("lateral_m", 0, "radar_tracks.fields.lateral_m.scale = 0: must not be 0"),
        ("lateral_m", "left", "radar_tracks.fields.lateral_m.scale = 'left': must be a number"),
        ("rel_speed_mps", True, "radar_tracks.fields.rel_speed_mps.scale = True: must be a number"),
        (
            "valid",
            -1.0,
            "radar_tracks.fields.valid.scale = -1: only for fields with a unit (a flag is 0/1)",
        ),
    ],
)
def test_radar_track_field_scale_errors(field: str, scale: object, expected: str) -> None:
    doc = copy.deepcopy(_doc("toyota_rav4_2017"))
    doc["radar_tracks"]["fields"][field]["scale"] = scale
    assert _errors(doc) == [expected]


def test_radar_track_field_scale_is_read() -> None:
    profile = load_profile("toyota_rav4_2017")
    assert profile.radar_tracks is not None
    scales = {k: ref.scale for k, ref in profile.radar_tracks.fields.items()}
    assert scales == {
        "gap_m": 1.0,
        "lateral_m": -1.0,  # LAT_DIST is positive right
        "rel_speed_mps": 1.0,
        "valid": 1.0,
        "new_track": 1.0,
    }


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ProfileError, match="no such vehicle profile"):
        load_profile("mustang_1965")
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\n")
    with pytest.raises(ProfileError, match="TOML syntax error"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(tmp_path / "missing.toml")
    bad.write_bytes(b"\xff\xfe")
    with pytest.raises(ProfileError, match="not UTF-8"):
        load_profile(bad)


def test_a_users_profile_file_with_its_own_dbc(tmp_path: Path) -> None:
    repo_dbc = default_dbc_path().parent / "opendbc" / "hyundai_can_generated.dbc"
    shutil.copy(repo_dbc, tmp_path / "my_car.dbc")
    text = (PROFILES_DIR / "hyundai_kona_ev_2019.toml").read_text()
    text = text.replace('"opendbc/hyundai_can_generated.dbc"', '"my_car.dbc"')
    text = text.replace('name = "hyundai_kona_ev_2019"', 'name = "my_kia"')
    path = tmp_path / "my_kia.toml"
    path.write_text(text)
    profile = load_profile(str(path))
    assert profile.name == "my_kia"
    assert profile.channels["powertrain"].dbc_path == tmp_path / "my_car.dbc"
    assert check_profile_against_dbcs(profile) == []
    assert main(["check-config", "--vehicle", str(path)]) == 0


def _checked(doc: dict[str, Any]) -> list[str]:
    profile = parse_profile(doc, source="P", base_dir=PROFILES_DIR)
    return [p[3:] for p in check_profile_against_dbcs(profile)]


def test_dbc_check_problems_one_line_each() -> None:
    doc = copy.deepcopy(_doc("hyundai_kona_ev_2019"))
    doc["messages"]["NOPE11"] = {"protection": "none", "period_s": 0.02}
    doc["messages"]["EMS11"] = {"protection": "hyundai", "period_s": 0.01}
    doc["inputs"]["ego_accel_mps2"]["signal"] = "LONG_ACCELERATION"
    doc["inputs"]["lead_rel_speed_mps"]["unit"] = "km/h"
    doc["inputs"]["brake_pressure_mpa"]["scale"] = 0.001
    doc["outputs"]["brake"]["limit"] = 15.0
    doc["outputs"]["brake"]["active"]["AEB_CmdAct"] = 2
    doc["outputs"]["fca"]["mirror"] = ["NO_SUCH"]
    problems = _checked(doc)
    assert problems == [
        "messages.NOPE11: not in hyundai_can_generated.dbc (channel powertrain)",
        "messages.EMS11.protection = 'hyundai': EMS11: no Hyundai scheme known for it "
        "(known: CLU11, EMS16, ESP12, FCA11, LKAS11, SCC11, SCC12, TCS13, WHL_SPD11)",
        "inputs.lead_rel_speed_mps (SCC11.ACC_ObjRelSpd): the profile reads it as 'km/h', "
        "the DBC says 'm/s'",
        "inputs.ego_accel_mps2: signal ESP12.LONG_ACCELERATION is not in the DBC",
        "inputs.brake_pressure_mpa: ESP12.CYL_PRES covers 0..0.04095 MPa, the controller "
        "needs 0..20",
        "outputs.brake: SCC12.aReqValue covers -10.23..10.24 m/s^2, the command needs "
        "-15..0 (limit 15)",
        "outputs.brake.active.AEB_CmdAct = 2: not encodable in its bits (0..1, step 1)",
        "outputs.fca.mirror: signal FCA11.NO_SUCH is not in the DBC",
    ], problems


def test_check_config_vehicle_exit_codes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["check-config", "--vehicle", "toyota_rav4_2017"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("OK vehicle toyota_rav4_2017")
    warnings = err.splitlines()
    assert len(warnings) == 3 and all(
        "PCS_HUD" in w and w.startswith("warning: ") for w in warnings
    )
    text = (PROFILES_DIR / "icd.toml").read_text().replace('"LEAD_DIST"', '"LEAD_DISTANCE"')
    text = text.replace('dbc = "aeb.dbc"', f'dbc = "{default_dbc_path()}"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["check-config", "--vehicle", str(bad)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == [
        f"{bad}: inputs.lead_gap_m: signal RADAR_LEAD.LEAD_DISTANCE is not in the DBC"
    ]
    assert main(["check-config", "--vehicle", "nope"]) == 2
    assert main(["check-config"]) == 2
    assert "give a FILE, --vehicle" in capsys.readouterr().err


def test_aebd_vehicles_lists_name_description_channels(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["vehicles"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("hyundai_kona_ev_2019: Hyundai Kona EV 2019")
    assert "  powertrain: can0 (hyundai_can_generated.dbc)" in out
    assert any(line.startswith("icd: ") and "(transmits by default)" in line for line in out)
    i = next(i for i, line in enumerate(out) if line.startswith("toyota_rav4_2017: "))
    assert out[i + 1 : i + 3] == [
        "  powertrain: can0 (toyota_new_mc_pt_generated.dbc)",
        "  radar: can1 (toyota_adas.dbc)",
    ]


def test_check_config_vehicle_with_an_unparseable_dbc(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "garbage.dbc").write_text("this is not a DBC\n")
    text = (PROFILES_DIR / "icd.toml").read_text().replace('"aeb.dbc"', '"garbage.dbc"')
    path = tmp_path / "garbage.toml"
    path.write_text(text)
    assert main(["check-config", "--vehicle", str(path)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"{path}: {tmp_path / 'garbage.dbc'}: cannot parse DBC: ")


def test_check_config_shows_the_estimator_as_the_car_sets_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A car fills in its own [estimator] defaults for what the configuration leaves out
    (docs/algorithm.md 10.5): check-config --vehicle says what the car will run."""
    assert main(["check-config", "--vehicle", "toyota_rav4_2017"]) == 0
    line = capsys.readouterr().out.splitlines()[-1]
    assert line.startswith("  estimator on this car: on, accel_reported=false")
    assert "ego_accel_filter_s=0.1 partial_max_jerk_mps3=0 partial_max_decel_mps2=0" in line
    cfg = tmp_path / "aebd.toml"
    cfg.write_text("[estimator]\npartial_max_jerk_mps3 = 2.5\n")
    assert main(["check-config", str(cfg), "--vehicle", "hyundai_kona_ev_2019"]) == 0
    assert "partial_max_jerk_mps3=2.5 partial_max_decel_mps2=0" in capsys.readouterr().out
    cfg.write_text('[estimator]\nmode = "off"\n')
    assert main(["check-config", str(cfg), "--vehicle", "toyota_rav4_2017"]) == 0
    assert "estimator on this car: bypassed" in capsys.readouterr().out
