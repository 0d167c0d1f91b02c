"""Scenarios as data: TOML files validated into a frozen :class:`Scenario`.

A bad file raises :class:`ScenarioError` whose text is one line naming the key and the
reason (``hil_sim`` prints it and exits 2). Built-in scenarios are package data in
``hil_sim/scenarios/*.toml``; see ``docs/simulator.md`` for the schema.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from aebd.codec import INPUT_MESSAGES, message_name, signal_names
from aebd.icd import AebState
from aebd.physics.params import ParameterError, TyreParams, VehicleParams
from hil_sim.models.abs import AbsParams
from hil_sim.models.driver import DriverParams
from hil_sim.models.hydraulics import HydraulicsParams
from hil_sim.models.lead import LeadParams, LeadSegment
from hil_sim.models.suspension import SuspensionParams
from hil_sim.models.vehicle import PlantParams
from hil_sim.sensors.faults import FAULT_KINDS, FaultSpec
from hil_sim.sensors.radar import RadarParams
from hil_sim.toml_fields import (
    ScenarioError,
    check_keys,
    read_bool,
    read_events,
    read_num,
    read_opt_num,
    read_speed,
    read_str,
    read_table,
)
from hil_sim.traffic import traffic_extra_problem
from hil_sim.traffic.spec import TrafficSpec, parse_traffic

#: aebd's bound on ``estimator.latency_s`` (s)
MAX_DECLARED_LATENCY_S = 0.2

__all__ = [
    "TICK_S",
    "CutIn",
    "Expectations",
    "Scenario",
    "ScenarioError",
    "builtin_names",
    "load_scenario",
    "parse_scenario",
]

TICK_S = 0.002
#: The sensor messages a fault may target, and their fields (the codec's message classes).
MESSAGE_FIELDS: dict[str, tuple[str, ...]] = {
    message_name(cls): tuple(signal_names(cls)) for cls in INPUT_MESSAGES
}
STATE_NAMES = tuple(s.name for s in AebState)


@dataclass(frozen=True, slots=True)
class CutIn:
    time_s: float
    gap_m: float


@dataclass(frozen=True, slots=True)
class Expectations:
    collision: bool | None = None
    max_state: str | None = None  # highest of STANDBY < PARTIAL_* < FULL (by enum value)
    states_seen: tuple[str, ...] = ()
    states_not_seen: tuple[str, ...] = ()
    no_braking: bool | None = None
    fault_flags_seen: int | None = None  # every bit must be seen in some AEB_STATUS
    min_gap_m: float | None = None


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str
    description: str
    duration_s: float
    ego_speed_mps: float
    lead_speed_mps: float
    gap_m: float
    lead: LeadParams
    plant: PlantParams
    hydraulics: HydraulicsParams
    driver: DriverParams
    radar: RadarParams
    road_grade_pct: float = 0.0
    lead_present: bool = True
    cut_in: CutIn | None = None
    faults: tuple[FaultSpec, ...] = ()
    expect: Expectations = field(default_factory=Expectations)
    aebd_config: tuple[tuple[str, str, object], ...] = ()  # (section, key, value) for aebd
    source: str = ""
    traffic: TrafficSpec | None = None  # SUMO traffic instead of the scripted lead

    def aebd_config_doc(self) -> dict[str, dict[str, object]]:
        """The scenario's settings for the controller (e.g. the radar period), as TOML tables."""
        doc: dict[str, dict[str, object]] = {}
        for section, key, value in self.aebd_config:
            doc.setdefault(section, {})[key] = value
        return doc

    def radar_declaration(self) -> dict[str, float]:
        """The simulated ICD radar as aebd's ``[estimator]`` describes one (aebd's own
        defaults assume a real radar): its latency and its one-sigma noise (all 0: exact,
        the estimator bypassed). Its bias, dropouts and
        rate are not declarable (the estimator assumes none; the rate is ``[aebd.inputs]``).
        A latency beyond aebd's bound (0.2 s) is declared as the bound."""
        r = self.radar
        return {
            "latency_s": min(r.latency_s, MAX_DECLARED_LATENCY_S),
            "gap_std_m": r.noise_gap_m,
            "rel_speed_std_mps": r.noise_rel_speed_mps,
            "rel_accel_std_mps2": r.noise_rel_accel_mps2,
        }

    @property
    def n_ticks(self) -> int:
        return round(self.duration_s / TICK_S)


# --- sections ------------------------------------------------------------------------------


def _lead(
    data: dict[str, Any], present_default: bool = True
) -> tuple[float, float, bool, LeadParams, CutIn | None]:
    t = read_table(data, "lead")
    p = "lead."
    check_keys(
        t, p, {"speed_kph", "speed_mps", "gap_m", "present", "jerk_mps3", "segments", "cut_in"}
    )
    present = read_bool(t, "present", p, present_default)
    speed = read_speed(t, "speed", p, 0.0 if not present else None)
    gap = read_num(t, "gap_m", p, 1000.0 if not present else None, lo=0.1, hi=1000.0)
    jerk = read_num(t, "jerk_mps3", p, 10.0, lo=0.1, hi=1000.0)
    segs_raw = t.get("segments", [])
    if not isinstance(segs_raw, list):
        raise ScenarioError(f"{p}segments: must be an array of tables ([[lead.segments]])")
    segs: list[LeadSegment] = []
    for i, s in enumerate(segs_raw):
        q = f"{p}segments[{i}]."
        if not isinstance(s, dict):
            raise ScenarioError(f"{p}segments[{i}]: must be a table")
        check_keys(s, q, {"start_s", "accel_mps2", "until_speed_kph", "until_speed_mps"})
        until: float | None = None
        if "until_speed_kph" in s or "until_speed_mps" in s:
            until = read_speed(s, "until_speed", q)
        segs.append(
            LeadSegment(
                read_num(s, "start_s", q, lo=0.0),
                read_num(s, "accel_mps2", q, lo=-15.0, hi=10.0),
                until,
            )
        )
    if [s.start_s for s in segs] != sorted(s.start_s for s in segs):
        raise ScenarioError(f"{p}segments: must be in time order of start_s")
    cut: CutIn | None = None
    if "cut_in" in t:
        c = read_table(t, "cut_in", p)
        check_keys(c, f"{p}cut_in.", {"time_s", "gap_m"})
        cut = CutIn(
            read_num(c, "time_s", f"{p}cut_in.", lo=0.0),
            read_num(c, "gap_m", f"{p}cut_in.", lo=0.1, hi=400.0),
        )
    return speed, gap, present, LeadParams(tuple(segs), jerk), cut


def _plant(data: dict[str, Any]) -> tuple[PlantParams, float]:
    road = read_table(data, "road")
    check_keys(road, "road.", {"friction", "grade_pct"})
    veh_t = read_table(data, "vehicle")
    vehicle_fields = set(VehicleParams.__dataclass_fields__)
    check_keys(veh_t, "vehicle.", vehicle_fields | {"driven_axle", "substeps", "slip_floor_mps"})
    tyre_t = read_table(data, "tyre")
    tyre_fields = set(TyreParams.__dataclass_fields__) - {"road_friction"}
    check_keys(tyre_t, "tyre.", tyre_fields)
    abs_params = _flags_and_numbers(data, "abs", AbsParams)
    suspension_params = _flags_and_numbers(data, "suspension", SuspensionParams)
    try:
        vehicle = VehicleParams(
            **{k: read_num(veh_t, k, "vehicle.") for k in veh_t if k in vehicle_fields}
        )
        tyre = TyreParams(
            road_friction=read_num(road, "friction", "road.", 1.0, lo=0.05, hi=2.0),
            **{k: read_num(tyre_t, k, "tyre.") for k in tyre_t},
        )
        plant = PlantParams(
            vehicle,
            tyre,
            abs_params,
            suspension_params,
            driven_axle=read_str(veh_t, "driven_axle", "vehicle.", "rear"),  # type: ignore[arg-type]
            slip_floor_mps=read_num(veh_t, "slip_floor_mps", "vehicle.", 0.5),
            substeps=int(read_num(veh_t, "substeps", "vehicle.", 1, lo=1, hi=100)),
        )
    except ParameterError as err:
        raise ScenarioError(f"{err.field}: {err.reason}") from None
    except ValueError as err:
        raise ScenarioError(f"vehicle.{err}") from None
    return plant, read_num(road, "grade_pct", "road.", 0.0, lo=-30.0, hi=30.0)


_P = TypeVar("_P", AbsParams, SuspensionParams)


def _flags_and_numbers(data: dict[str, Any], section: str, cls: type[_P]) -> _P:
    """A parameter table of booleans (``enabled``) and numbers; defaults for what is absent."""
    t = read_table(data, section)
    p = f"{section}."
    names = set(cls.__dataclass_fields__)
    check_keys(t, p, names)
    kwargs: dict[str, Any] = {
        k: read_bool(t, k, p) if k == "enabled" else read_num(t, k, p) for k in t
    }
    try:
        return cls(**kwargs)
    except ValueError as err:
        raise ScenarioError(f"{p}{err}") from None


def _hydraulics(data: dict[str, Any]) -> HydraulicsParams:
    t = read_table(data, "hydraulics")
    p = "hydraulics."
    check_keys(t, p, {"time_constant_s", "max_pressure_mpa", "delay_s", "rate_limit_mpa_per_s"})
    return HydraulicsParams(
        time_constant_s=read_num(t, "time_constant_s", p, 0.06, lo=0.0, hi=2.0),
        max_pressure_mpa=read_num(t, "max_pressure_mpa", p, 25.0, lo=0.1, hi=25.0),
        delay_ticks=round(read_num(t, "delay_s", p, 0.0, lo=0.0, hi=1.0) / TICK_S),
        rate_limit_mpa_per_s=read_num(t, "rate_limit_mpa_per_s", p, math.inf, lo=0.1),
    )


def _driver(data: dict[str, Any], set_speed_mps: float) -> DriverParams:
    t = read_table(data, "driver")
    p = "driver."
    check_keys(
        t,
        p,
        {
            "release_delay_s",
            "release_ramp_s",
            "keep_pushing",
            "kp_per_s",
            "ki_per_s2",
            "max_drive_torque_nm",
            "max_power_w",
            "accel_events",
            "brake_events",
            "aeb_switch_events",
            "aeb_switch",
        },
    )
    switch = tuple((te, v > 0.5) for te, v in read_events(t, "aeb_switch_events", p))
    return DriverParams(
        set_speed_mps=set_speed_mps,
        kp_per_s=read_num(t, "kp_per_s", p, 0.8, lo=0.0),
        ki_per_s2=read_num(t, "ki_per_s2", p, 0.2, lo=0.0),
        max_drive_torque_nm=read_num(t, "max_drive_torque_nm", p, 4000.0, lo=1.0, hi=5000.0),
        max_power_w=read_num(t, "max_power_w", p, 150000.0, lo=1000.0, hi=1e6),
        release_delay_s=read_num(t, "release_delay_s", p, 0.0, lo=0.0),
        release_ramp_s=read_num(t, "release_ramp_s", p, 0.3, lo=0.0, hi=10.0),
        keep_pushing=read_bool(t, "keep_pushing", p, False),
        accel_events=read_events(t, "accel_events", p),
        brake_events=read_events(t, "brake_events", p),
        aeb_switch_events=switch,
        aeb_switch_initial=read_bool(t, "aeb_switch", p, True),
    )


def _radar(data: dict[str, Any]) -> RadarParams:
    t = read_table(data, "radar")
    p = "radar."
    names = set(RadarParams.__dataclass_fields__)
    check_keys(t, p, names)
    kwargs: dict[str, Any] = {}
    for k in t:
        if k == "seed":
            if isinstance(t[k], bool) or not isinstance(t[k], int):
                raise ScenarioError(f"{p}seed: must be an integer")
            kwargs[k] = t[k]
        else:
            kwargs[k] = read_num(t, k, p)
    try:
        return RadarParams(**kwargs)
    except ValueError as err:
        raise ScenarioError(f"{p}{err}") from None


def _faults(data: dict[str, Any]) -> tuple[FaultSpec, ...]:
    raw = data.get("faults", [])
    if not isinstance(raw, list):
        raise ScenarioError("faults: must be an array of tables ([[faults]])")
    out: list[FaultSpec] = []
    for i, f in enumerate(raw):
        p = f"faults[{i}]."
        if not isinstance(f, dict):
            raise ScenarioError(f"faults[{i}]: must be a table")
        check_keys(f, p, {"kind", "message", "start_s", "end_s", "field", "value"})
        kind = read_str(f, "kind", p)
        if kind not in FAULT_KINDS:
            raise ScenarioError(f"{p}kind: {kind!r} is not one of {', '.join(FAULT_KINDS)}")
        msg = read_str(f, "message", p)
        if msg not in MESSAGE_FIELDS:
            raise ScenarioError(
                f"{p}message: {msg!r} is not a sensor message ({', '.join(MESSAGE_FIELDS)})"
            )
        start = read_num(f, "start_s", p, lo=0.0)
        end = read_num(f, "end_s", p, lo=start)
        fld: str | None = None
        value: float | None = None
        if kind == "value":
            fld = read_str(f, "field", p)
            if fld not in MESSAGE_FIELDS[msg]:
                raise ScenarioError(
                    f"{p}field: {fld!r} is not a field of {msg} ({', '.join(MESSAGE_FIELDS[msg])})"
                )
            value = read_num(f, "value", p)
        elif "field" in f or "value" in f:
            raise ScenarioError(f"{p}field: only a 'value' fault takes field and value")
        out.append(FaultSpec(kind, msg, start, end, fld, value))  # type: ignore[arg-type]
    return tuple(out)


def _state_list(t: dict[str, Any], key: str) -> tuple[str, ...]:
    raw = t.get(key, [])
    if not isinstance(raw, list) or not all(isinstance(s, str) for s in raw):
        raise ScenarioError(f"expect.{key}: must be a list of state names")
    for s in raw:
        if s not in STATE_NAMES:
            raise ScenarioError(f"expect.{key}: {s!r} is not one of {', '.join(STATE_NAMES)}")
    return tuple(raw)


def _expect(data: dict[str, Any]) -> Expectations:
    t = read_table(data, "expect")
    p = "expect."
    check_keys(
        t,
        p,
        {
            "collision",
            "max_state",
            "states_seen",
            "states_not_seen",
            "no_braking",
            "fault_flags_seen",
            "min_gap_m",
        },
    )
    max_state = read_str(t, "max_state", p) if "max_state" in t else None
    if max_state is not None and max_state not in STATE_NAMES[:4]:
        raise ScenarioError(
            f"expect.max_state: {max_state!r} is not one of {', '.join(STATE_NAMES[:4])}"
        )
    flags = t.get("fault_flags_seen")
    if flags is not None and (
        isinstance(flags, bool) or not isinstance(flags, int) or not 0 < flags <= 255
    ):
        raise ScenarioError(
            f"expect.fault_flags_seen: must be an integer bit mask 1..255, got {flags!r}"
        )
    return Expectations(
        collision=read_bool(t, "collision", p) if "collision" in t else None,
        max_state=max_state,
        states_seen=_state_list(t, "states_seen"),
        states_not_seen=_state_list(t, "states_not_seen"),
        no_braking=read_bool(t, "no_braking", p) if "no_braking" in t else None,
        fault_flags_seen=flags,
        min_gap_m=read_opt_num(t, "min_gap_m", p, lo=0.0),
    )


def _aebd(data: dict[str, Any]) -> tuple[tuple[str, str, object], ...]:
    t = read_table(data, "aebd")
    out: list[tuple[str, str, object]] = []
    for section, table in t.items():
        if not isinstance(table, dict):
            raise ScenarioError(f"aebd.{section}: must be a table of the aebd configuration")
        for key, value in table.items():
            if not isinstance(value, bool | int | float | str):
                raise ScenarioError(f"aebd.{section}.{key}: must be a number, bool or string")
            out.append((section, key, value))
    return tuple(out)


def parse_scenario(data: dict[str, Any], name: str, source: str = "") -> Scenario:
    """Validate a decoded TOML document into a :class:`Scenario` (``ScenarioError`` if bad)."""
    check_keys(
        data,
        "",
        {
            "name",
            "description",
            "duration_s",
            "ego",
            "lead",
            "road",
            "vehicle",
            "tyre",
            "abs",
            "suspension",
            "hydraulics",
            "driver",
            "radar",
            "faults",
            "expect",
            "aebd",
            "traffic",
        },
    )
    traffic = parse_traffic(data)
    if traffic is not None and (problem := traffic_extra_problem()) is not None:
        raise ScenarioError(f"traffic: {problem}")
    ego = read_table(data, "ego")
    check_keys(ego, "ego.", {"speed_kph", "speed_mps"})
    ego_speed = read_speed(ego, "speed", "ego.")
    # a traffic scenario's lead is SUMO's: no scripted one unless it asks for it
    lead_speed, gap, present, lead, cut = _lead(data, traffic is None)
    plant, grade = _plant(data)
    try:
        return Scenario(
            name=read_str(data, "name", "", name),
            description=read_str(data, "description", "", ""),
            duration_s=read_num(
                data, "duration_s", "", lo=TICK_S, hi=600.0 if traffic is None else 7200.0
            ),
            ego_speed_mps=ego_speed,
            lead_speed_mps=lead_speed,
            gap_m=gap,
            lead=lead,
            plant=plant,
            hydraulics=_hydraulics(data),
            driver=_driver(data, ego_speed),
            radar=_radar(data),
            road_grade_pct=grade,
            lead_present=present,
            cut_in=cut,
            faults=_faults(data),
            expect=_expect(data),
            aebd_config=_aebd(data),
            source=source,
            traffic=traffic,
        )
    except ScenarioError:
        raise
    except ValueError as err:
        raise ScenarioError(str(err)) from None


def builtin_names() -> list[str]:
    root = resources.files("hil_sim") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def read_scenario_doc(name_or_file: str) -> tuple[dict[str, Any], str, str]:
    """(TOML document, name stem, label for messages) of a built-in scenario by name or a
    TOML file by path; ``ScenarioError`` if it cannot be read or is not TOML."""
    path = Path(name_or_file)
    if name_or_file.endswith(".toml") or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{name_or_file}: no such scenario file")
        text = path.read_text(encoding="utf-8", errors="replace")
        label, stem = str(path), path.stem
    else:
        res = resources.files("hil_sim") / "scenarios" / f"{name_or_file}.toml"
        if not res.is_file():
            raise ScenarioError(
                f"{name_or_file}: unknown scenario (known: {', '.join(builtin_names())})"
            )
        text = res.read_text(encoding="utf-8")
        label, stem = f"{name_or_file}.toml", name_or_file
    try:
        return tomllib.loads(text), stem, label
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{label}: not valid TOML: {err}") from None


def load_scenario(name_or_file: str) -> Scenario:
    """A built-in scenario by name, or a TOML file by path; ``ScenarioError`` if bad."""
    data, stem, label = read_scenario_doc(name_or_file)
    try:
        return parse_scenario(data, stem, label)
    except ScenarioError as err:
        raise ScenarioError(f"{label}: {err}") from None
