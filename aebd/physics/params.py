"""Parameters of the physical vehicle that both the controller and the simulator need:
Table 1's vehicle and the Pacejka tyre curve (and the validation error they share).

Every parameter set is a frozen dataclass validated on construction; an invalid value raises
:class:`ParameterError` naming the field, the value and the reason. Defaults are the paper's
values where the paper gives one; the others are documented in ``docs/algorithm.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


class ParameterError(ValueError):
    """An invalid parameter value; ``field`` names it (``section.name``)."""

    def __init__(self, field_name: str, value: object, reason: str) -> None:
        super().__init__(f"{field_name} = {value!r}: {reason}")
        self.field = field_name
        self.value = value
        self.reason = reason


def require(section: str, name: str, value: float, ok: bool, reason: str) -> None:
    if not ok:
        raise ParameterError(f"{section}.{name}", value, reason)


def finite_fields(section: str, obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, bool):
            continue
        if isinstance(value, int | float) and not math.isfinite(value):
            raise ParameterError(f"{section}.{f.name}", value, "must be a finite number")


def positive(section: str, obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        require(section, name, value, value > 0.0, "must be > 0")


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

    @property
    def brake_torque_nm_per_mpa(self) -> float:
        """The four wheels' brake torque per MPa of pressure, ``4 G`` (Eq. 9 summed): the
        gain between the paper's pressure P and a wheel torque, force ``4 G P / r`` or
        deceleration ``4 G P / (m r)``."""
        return 4.0 * self.brake_gain_nm_per_mpa

    def __post_init__(self) -> None:
        s = "vehicle"
        finite_fields(s, self)
        positive(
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
        require(
            s,
            "drag_coefficient",
            self.drag_coefficient,
            self.drag_coefficient >= 0.0,
            "must be >= 0",
        )
        require(
            s,
            "cg_to_front_axle_m",
            self.cg_to_front_axle_m,
            0.0 < self.cg_to_front_axle_m < self.wheelbase_m,
            "must lie strictly between the axles (0 < a < wheelbase_m)",
        )
        require(
            s,
            "rolling_resistance_coeff",
            self.rolling_resistance_coeff,
            0.0 <= self.rolling_resistance_coeff < 0.1,
            "must be in [0, 0.1)",
        )
        require(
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
        finite_fields(s, self)
        positive(s, self, ("road_friction", "nominal_load_n", "p_cx1", "p_dx1", "p_kx1"))
        require(s, "road_friction", self.road_friction, self.road_friction <= 2.0, "must be <= 2")
        require(s, "p_cx1", self.p_cx1, self.p_cx1 < 2.0, "must be < 2 (a longitudinal curve)")
        require(s, "p_ex1", self.p_ex1, self.p_ex1 <= 1.0, "must be <= 1")
