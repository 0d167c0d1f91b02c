"""Parameters of the controller: Table 1's vehicle, the tyre curve and the algorithm constants.

Every parameter set is a frozen dataclass validated on construction; an invalid value raises
:class:`ParameterError` naming the field, the value and the reason. Defaults are the paper's
values where the paper gives one; the others are documented in ``docs/algorithm.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Literal


class ParameterError(ValueError):
    """An invalid parameter value; ``field`` names it (``section.name``)."""

    def __init__(self, field_name: str, value: object, reason: str) -> None:
        super().__init__(f"{field_name} = {value!r}: {reason}")
        self.field = field_name
        self.value = value
        self.reason = reason


def _require(section: str, name: str, value: float, ok: bool, reason: str) -> None:
    if not ok:
        raise ParameterError(f"{section}.{name}", value, reason)


def _finite_fields(section: str, obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, bool):
            continue
        if isinstance(value, int | float) and not math.isfinite(value):
            raise ParameterError(f"{section}.{f.name}", value, "must be a finite number")


def _positive(section: str, obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        _require(section, name, value, value > 0.0, "must be > 0")


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """The following (ego) vehicle: Table 1 plus the E-class geometry chosen in the docs."""

    mass_kg: float = 1830.0
    wheel_inertia_kgm2: float = 0.9
    rolling_radius_m: float = 0.353
    brake_gain_nm_per_mpa: float = 250.0  # per wheel, Eq. 9
    frontal_area_m2: float = 2.8
    air_density_kgpm3: float = 1.206
    drag_coefficient: float = 0.3
    gravity_mps2: float = 9.81
    wheelbase_m: float = 2.874  # Mercedes E-class (W212)
    cg_to_front_axle_m: float = 1.351  # 53 % of the static load on the front axle
    cg_height_m: float = 0.55
    rolling_resistance_coeff: float = 0.012  # f_r at low speed
    rolling_resistance_speed_coeff_spm: float = 0.0  # f_r = c0 + c1 * v

    def __post_init__(self) -> None:
        s = "vehicle"
        _finite_fields(s, self)
        _positive(
            s,
            self,
            (
                "mass_kg",
                "wheel_inertia_kgm2",
                "rolling_radius_m",
                "brake_gain_nm_per_mpa",
                "frontal_area_m2",
                "air_density_kgpm3",
                "gravity_mps2",
                "wheelbase_m",
                "cg_height_m",
            ),
        )
        _require(
            s,
            "drag_coefficient",
            self.drag_coefficient,
            self.drag_coefficient >= 0.0,
            "must be >= 0",
        )
        _require(
            s,
            "cg_to_front_axle_m",
            self.cg_to_front_axle_m,
            0.0 < self.cg_to_front_axle_m < self.wheelbase_m,
            "must lie strictly between the axles (0 < a < wheelbase_m)",
        )
        _require(
            s,
            "rolling_resistance_coeff",
            self.rolling_resistance_coeff,
            0.0 <= self.rolling_resistance_coeff < 0.1,
            "must be in [0, 0.1)",
        )
        _require(
            s,
            "rolling_resistance_speed_coeff_spm",
            self.rolling_resistance_speed_coeff_spm,
            self.rolling_resistance_speed_coeff_spm >= 0.0,
            "must be >= 0",
        )


@dataclass(frozen=True, slots=True)
class TyreParams:
    """Pacejka magic-formula longitudinal curve with load dependence (MF 5.2 style subset).

    ``dfz = (Fz - nominal_load_n) / nominal_load_n``; peak ``D = mu * (p_dx1 + p_dx2 dfz) * Fz``;
    ``C = p_cx1``; slip stiffness ``K = Fz (p_kx1 + p_kx2 dfz) exp(p_kx3 dfz)`` (N per unit
    slip); ``B = K / (C D)``; ``E = p_ex1`` (<= 1).
    """

    road_friction: float = 1.0
    nominal_load_n: float = 4500.0
    p_cx1: float = 1.6
    p_dx1: float = 1.0
    p_dx2: float = -0.08
    p_ex1: float = 0.8
    p_kx1: float = 21.0
    p_kx2: float = 13.0
    p_kx3: float = -0.4

    def __post_init__(self) -> None:
        s = "tyre"
        _finite_fields(s, self)
        _positive(s, self, ("road_friction", "nominal_load_n", "p_cx1", "p_dx1", "p_kx1"))
        _require(s, "road_friction", self.road_friction, self.road_friction <= 2.0, "must be <= 2")
        _require(s, "p_cx1", self.p_cx1, self.p_cx1 < 2.0, "must be < 2 (a longitudinal curve)")
        _require(s, "p_ex1", self.p_ex1, self.p_ex1 <= 1.0, "must be <= 1")


PressureProfile = Literal["cubic", "step"]


@dataclass(frozen=True, slots=True)
class AlgorithmParams:
    """Constants of the braking algorithm (section 2 of the paper)."""

    ttc_brake_s: float = 5.0
    ttc_emerg_s: float = 2.0
    ttc_fcw_s: float = 6.0  # forward collision warning; not in the paper
    fcw_min_on_s: float = 1.0
    control_period_s: float = 0.002
    recovery_time_s: float = 0.5
    release_time_s: float = 2.0
    hydraulic_time_constant_s: float = 0.06
    full_brake_pressure_mpa: float = 12.0
    max_pressure_mpa: float = 25.0
    lead_history_s: float = 0.2  # window of the second-order lead-acceleration fit
    lead_accel_min_mps2: float = -12.0  # clamp of the extrapolated lead acceleration
    lead_accel_max_mps2: float = 5.0
    ttc_max_s: float = 25.5  # TTC* reported as at least this means "no collision predicted"
    stop_aware_ttc: bool = False
    bounded_lead_fit: bool = True  # False: the paper's literal extrapolation (docs/algorithm.md)
    pressure_profile: PressureProfile = "cubic"  # "step": the paper's stiff baseline
    accel_pedal_override_pct: float = 90.0  # kick-down that inhibits AEB
    ego_solver_steps: int = 24  # fixed RK4 steps over the recovery window (even: Simpson)

    def __post_init__(self) -> None:
        s = "algorithm"
        _finite_fields(s, self)
        _positive(
            s,
            self,
            (
                "ttc_brake_s",
                "ttc_emerg_s",
                "control_period_s",
                "recovery_time_s",
                "release_time_s",
                "full_brake_pressure_mpa",
                "max_pressure_mpa",
                "lead_history_s",
                "ttc_max_s",
            ),
        )
        _require(
            s,
            "ttc_emerg_s",
            self.ttc_emerg_s,
            self.ttc_emerg_s < self.ttc_brake_s,
            "must be < ttc_brake_s",
        )
        _require(
            s,
            "ttc_fcw_s",
            self.ttc_fcw_s,
            self.ttc_fcw_s > self.ttc_brake_s,
            "must be > ttc_brake_s (the warning comes before any braking)",
        )
        _require(s, "fcw_min_on_s", self.fcw_min_on_s, self.fcw_min_on_s >= 0.0, "must be >= 0")
        _require(
            s,
            "hydraulic_time_constant_s",
            self.hydraulic_time_constant_s,
            self.hydraulic_time_constant_s >= 0.0,
            "must be >= 0",
        )
        _require(
            s,
            "recovery_time_s",
            self.recovery_time_s,
            self.recovery_time_s >= 2.0 * self.control_period_s,
            "must be at least two control periods",
        )
        _require(
            s,
            "release_time_s",
            self.release_time_s,
            self.release_time_s >= 2.0 * self.control_period_s,
            "must be at least two control periods",
        )
        _require(
            s,
            "full_brake_pressure_mpa",
            self.full_brake_pressure_mpa,
            self.full_brake_pressure_mpa <= self.max_pressure_mpa,
            "must be <= max_pressure_mpa",
        )
        _require(
            s,
            "max_pressure_mpa",
            self.max_pressure_mpa,
            self.max_pressure_mpa <= 25.0,
            "must be <= 25 (the AEB_BRAKE_CMD range)",
        )
        _require(
            s,
            "lead_accel_min_mps2",
            self.lead_accel_min_mps2,
            self.lead_accel_min_mps2 < 0.0 < self.lead_accel_max_mps2,
            "must be < 0 < lead_accel_max_mps2",
        )
        _require(
            s,
            "accel_pedal_override_pct",
            self.accel_pedal_override_pct,
            0.0 < self.accel_pedal_override_pct <= 100.0,
            "must be in (0, 100]",
        )
        _require(
            s,
            "ego_solver_steps",
            self.ego_solver_steps,
            isinstance(self.ego_solver_steps, int) and 4 <= self.ego_solver_steps <= 10000,
            "must be an integer in [4, 10000]",
        )
        if self.pressure_profile not in ("cubic", "step"):
            raise ParameterError(
                f"{s}.pressure_profile", self.pressure_profile, "must be 'cubic' or 'step'"
            )


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Everything :func:`aebd.core.step` needs, read once and never mutated."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    tyre: TyreParams = field(default_factory=TyreParams)
    algorithm: AlgorithmParams = field(default_factory=AlgorithmParams)
