"""One frozen dataclass per ICD message, with fields named with their units.

``MESSAGE`` is the DBC message name; the DBC signal of each field is listed in
``SIGNALS`` (field name -> DBC signal name). CRC and COUNTER are not fields: the encoder
fills them and the decoder checks them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True, slots=True)
class RadarLead:
    MESSAGE: ClassVar[str] = "RADAR_LEAD"
    SIGNALS: ClassVar[dict[str, str]] = {
        "lead_valid": "LEAD_VALID",
        "gap_m": "LEAD_DIST",
        "rel_speed_mps": "LEAD_REL_VEL",
        "rel_accel_mps2": "LEAD_REL_ACC",
    }
    lead_valid: bool
    gap_m: float
    rel_speed_mps: float
    rel_accel_mps2: float


@dataclass(frozen=True, slots=True)
class WheelSpeeds:
    MESSAGE: ClassVar[str] = "WHEEL_SPEEDS"
    SIGNALS: ClassVar[dict[str, str]] = {
        "fl_radps": "WHEEL_SPEED_FL",
        "fr_radps": "WHEEL_SPEED_FR",
        "rl_radps": "WHEEL_SPEED_RL",
        "rr_radps": "WHEEL_SPEED_RR",
    }
    fl_radps: float
    fr_radps: float
    rl_radps: float
    rr_radps: float


@dataclass(frozen=True, slots=True)
class EgoMotion:
    MESSAGE: ClassVar[str] = "EGO_MOTION"
    SIGNALS: ClassVar[dict[str, str]] = {
        "speed_mps": "EGO_SPEED",
        "accel_mps2": "EGO_ACCEL",
        "brake_pressure_mpa": "BRAKE_PRESSURE",
        "road_grade_pct": "ROAD_GRADE",
    }
    speed_mps: float
    accel_mps2: float
    brake_pressure_mpa: float
    road_grade_pct: float


@dataclass(frozen=True, slots=True)
class Powertrain:
    MESSAGE: ClassVar[str] = "POWERTRAIN"
    SIGNALS: ClassVar[dict[str, str]] = {
        "drive_torque_nm": "DRIVE_TORQUE",
        "accel_pedal_pct": "ACCEL_PEDAL",
    }
    drive_torque_nm: float
    accel_pedal_pct: float


@dataclass(frozen=True, slots=True)
class DriverInput:
    MESSAGE: ClassVar[str] = "DRIVER_INPUT"
    SIGNALS: ClassVar[dict[str, str]] = {
        "brake_pedal": "BRAKE_PEDAL",
        "aeb_switch_on": "AEB_SWITCH",
    }
    brake_pedal: bool
    aeb_switch_on: bool


@dataclass(frozen=True, slots=True)
class AebBrakeCmd:
    MESSAGE: ClassVar[str] = "AEB_BRAKE_CMD"
    SIGNALS: ClassVar[dict[str, str]] = {
        "pressure_req_mpa": "BRAKE_PRESSURE_REQ",
        "brake_req_active": "BRAKE_REQ_ACTIVE",
        "mode": "AEB_MODE",
    }
    pressure_req_mpa: float
    brake_req_active: bool
    mode: int  # aebd.core.types.AebMode


@dataclass(frozen=True, slots=True)
class AebStatus:
    MESSAGE: ClassVar[str] = "AEB_STATUS"
    SIGNALS: ClassVar[dict[str, str]] = {
        "state": "AEB_STATE",
        "ttc_star_s": "TTC_STAR",
        "fcw": "FCW",
        "fault_flags": "FAULT_FLAGS",
        "cycle_overruns": "CYCLE_OVERRUNS",
    }
    state: int  # aebd.core.types.AebState
    ttc_star_s: float  # 25.5 means no collision predicted or at least 25.5 s
    fcw: bool
    fault_flags: int
    cycle_overruns: int  # modulo 256


@dataclass(frozen=True, slots=True)
class SimClock:
    MESSAGE: ClassVar[str] = "SIM_CLOCK"
    SIGNALS: ClassVar[dict[str, str]] = {"tick": "SIM_TICK", "period_us": "SIM_PERIOD_US"}
    tick: int
    period_us: int


Message = (
    RadarLead
    | WheelSpeeds
    | EgoMotion
    | Powertrain
    | DriverInput
    | AebBrakeCmd
    | AebStatus
    | SimClock
)

ALL_MESSAGES: tuple[type[Message], ...] = (
    RadarLead,
    WheelSpeeds,
    EgoMotion,
    Powertrain,
    DriverInput,
    AebBrakeCmd,
    AebStatus,
    SimClock,
)
