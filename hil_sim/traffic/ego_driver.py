"""The ego's driver in traffic: follows its lead (IDM), lets AEB work, can be distracted.

- **Following.** The Intelligent Driver Model (Treiber 2000) on the true lead: desired
  acceleration ``a (1 - (v / v0)^4 - (s* / s)^2)``, ``s* = s0 + v T + v dv / (2 sqrt(a b))``,
  toward the scenario's set speed ``v0``. The pedal gives the drive torque for it (the
  resistances fed forward, as the cruise driver does); below ``COAST_MPS2`` the driver
  brakes, at most ``DRIVER_MAX_DECEL_MPS2`` (a brake pedal aebd sees: driver braking).
- **AEB.** While aebd requests braking, and ``RESUME_S`` after, the driver is off both
  pedals (the cruise driver's lift-off); then follows again.
- **Distracted** (an injected emergency): no reaction to the lead from the event until aebd
  has braked (``DISTRACTED_S`` at most); the pedal is held where it was.
- ``ego_driver = "cruise"``: the scenario's own cruise driver (:mod:`hil_sim.models.driver`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aebd.physics.params import VehicleParams
from hil_sim.models.driver import (
    DriverInputs,
    DriverParams,
    DriverState,
    _feedforward_nm,
    torque_limit_nm,
)

IDM_ACCEL_MPS2 = 1.5
IDM_DECEL_MPS2 = 2.0
IDM_HEADWAY_S = 1.4
IDM_JAM_GAP_M = 2.5
COAST_MPS2 = -0.8
DRIVER_MAX_DECEL_MPS2 = 4.0
RESUME_S = 2.0
DISTRACTED_S = 10.0


@dataclass(frozen=True, slots=True)
class LeadSeen:
    present: bool
    gap_m: float
    speed_mps: float


def idm_accel_mps2(v_mps: float, v0_mps: float, lead: LeadSeen) -> float:
    free = 1.0 - (v_mps / max(v0_mps, 0.1)) ** 4
    if not lead.present:
        return IDM_ACCEL_MPS2 * free
    dv = v_mps - lead.speed_mps
    s_star = IDM_JAM_GAP_M + max(
        0.0, v_mps * IDM_HEADWAY_S + v_mps * dv / (2.0 * math.sqrt(IDM_ACCEL_MPS2 * IDM_DECEL_MPS2))
    )
    s = max(lead.gap_m, 0.1)
    return IDM_ACCEL_MPS2 * (free - (s_star / s) ** 2)


class FollowingDriver:
    """Stateful only in when aebd last braked and whether the driver is distracted (and a
    memo of the resistances' feed-forward by speed to 0.1 m/s and grade: every tick asks,
    and the shared cache would hash the whole VehicleParams each time)."""

    def __init__(self, params: DriverParams, vehicle: VehicleParams) -> None:
        self.params = params
        self.vehicle = vehicle
        self.last_request_s = -math.inf
        self.distracted_until_s = -math.inf
        self._gain = vehicle.mass_kg * vehicle.rolling_radius_m
        self._brake_per_mpa = 4.0 * vehicle.brake_torque_nm_per_mpa
        self._feedforward: dict[tuple[float, float], float] = {}

    def _feedforward_nm(self, speed_mps: float, grade_pct: float) -> float:
        key = (round(speed_mps, 1), grade_pct)
        torque = self._feedforward.get(key)
        if torque is None:
            if len(self._feedforward) > 4096:
                self._feedforward.clear()
            torque = self._feedforward[key] = _feedforward_nm(key[0], self.vehicle, grade_pct)
        return torque

    def distract(self, t_s: float) -> None:
        """From ``t_s`` until aebd brakes, ``DISTRACTED_S`` at most."""
        self.distracted_until_s = t_s + DISTRACTED_S

    def step(self, state: DriverState, inputs: DriverInputs, lead: LeadSeen) -> DriverState:
        t = inputs.t_s
        v = inputs.speed_mps
        limit = torque_limit_nm(v, self.params, self.vehicle)
        if inputs.brake_request_active:
            self.last_request_s = t
            self.distracted_until_s = -math.inf
        if t - self.last_request_s < RESUME_S:
            return self._state(state, 0.0, limit, 0.0)
        if t < self.distracted_until_s:
            return self._state(state, min(state.drive_torque_nm, limit), limit, 0.0)
        a = idm_accel_mps2(v, self.params.set_speed_mps, lead)
        gain = self._gain
        torque = self._feedforward_nm(v, inputs.road_grade_pct) + gain * a
        brake_mpa = 0.0
        if torque < 0.0:
            torque = 0.0
            if a < COAST_MPS2:
                decel = min(-a, DRIVER_MAX_DECEL_MPS2)
                brake_mpa = decel * gain / self._brake_per_mpa
        return self._state(state, min(torque, limit), limit, brake_mpa)

    def _state(
        self, state: DriverState, torque_nm: float, limit_nm: float, brake_mpa: float
    ) -> DriverState:
        return DriverState(
            state.integral_m,
            state.first_request_s,
            torque_nm,
            100.0 * torque_nm / limit_nm,
            brake_mpa > 0.0,
            brake_mpa,
            state.aeb_switch_on,
            state.lift_off_torque_nm,
        )
