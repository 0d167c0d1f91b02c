"""Plausibility of the decoded inputs (FAULT_FLAGS bit 6): pure, no clock, no I/O.

Checks, only on messages that are currently fresh (a stale message is its own fault bit):

* every value finite; ICD ranges that a DBC may cover more widely: gap >= 0 while the lead
  is valid, ego speed, wheel speeds, measured brake pressure >= 0, accelerator pedal 0..100 %;
* ego speed against the mean wheel speed times the rolling radius: they may differ by at
  most ``speed_margin_mps + speed_margin_ratio * ego_speed`` -- checked only while the car
  is neither braking hard (measured pressure >= ``hard_brake_pressure_mpa`` or deceleration
  >= ``hard_decel_mps2``: wheels legitimately slip, up to locking, under full braking) nor
  accelerating hard (>= ``hard_accel_mps2``: wheel spin).

The verdict is debounced (:class:`PlausibilityFilter`): an implausibility that holds over
``debounce_cycles`` control periods (from the first cycle that sees it to one
``debounce_cycles - 1`` periods later, less half a period for the clock's rounding) sets
the bit; a plausibility that holds as long clears it. On the 2 ms grid that is
``debounce_cycles`` consecutive cycles, as it always was; on the event-triggered loop's
irregular cycles (issue 28: up to 4,000 a second under a flood of radar samples) it is the
same time, not fewer milliseconds. With the defaults (5 periods of 2 ms) the bit follows
the data within 10 ms, well inside the ICD's 100 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Final

from aebd.core.types import Inputs
from aebd.icd import FaultFlags
from aebd.physics.numeric import finite
from aebd.physics.params import ParameterError

_STALE_RADAR: Final = int(FaultFlags.RADAR_STALE)
_STALE_WHEELS: Final = int(FaultFlags.WHEEL_SPEEDS_STALE)
_STALE_EGO: Final = int(FaultFlags.EGO_MOTION_STALE)
_STALE_PT: Final = int(FaultFlags.POWERTRAIN_STALE)  # the bits this check reads


@dataclass(frozen=True, slots=True)
class PlausibilityParams:
    """Margins of the plausibility checks (``[plausibility]`` in the configuration)."""

    speed_margin_mps: float = 1.5
    speed_margin_ratio: float = 0.10
    hard_brake_pressure_mpa: float = 2.0
    hard_decel_mps2: float = 3.0
    hard_accel_mps2: float = 3.0
    debounce_cycles: int = 5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(f"plausibility.{f.name}", value, "must be finite and >= 0")
        if not 1 <= self.debounce_cycles <= 50:
            raise ParameterError(
                "plausibility.debounce_cycles",
                self.debounce_cycles,
                "must be in [1, 50] (50 cycles = 100 ms at 2 ms)",
            )


def implausibility(
    inputs: Inputs, stale_flags: int, rolling_radius_m: float, p: PlausibilityParams
) -> str | None:
    """The first failed check as a short reason (``"ego_speed_vs_wheels"``), or ``None``."""
    ego_fresh = not stale_flags & _STALE_EGO
    wheels_fresh = not stale_flags & _STALE_WHEELS
    if not stale_flags & _STALE_RADAR:
        if not (
            finite(inputs.gap_m) and finite(inputs.rel_speed_mps) and finite(inputs.rel_accel_mps2)
        ):
            return "radar_not_finite"
        if inputs.lead_valid and inputs.gap_m < 0.0:
            return "negative_gap"
    if ego_fresh:
        v = inputs.ego_speed_mps
        if not (
            finite(v)
            and finite(inputs.ego_accel_mps2)
            and finite(inputs.brake_pressure_mpa)
            and finite(inputs.road_grade_pct)
        ):
            return "ego_not_finite"
        if v < 0.0:
            return "negative_ego_speed"
        if inputs.brake_pressure_mpa < 0.0:
            return "negative_brake_pressure"
    if wheels_fresh:
        for w in inputs.wheel_speeds_radps:
            if not finite(w):
                return "wheel_speed_not_finite"
            if w < 0.0:
                return "negative_wheel_speed"
    if not stale_flags & _STALE_PT:
        pedal = inputs.accel_pedal_pct
        if not (finite(pedal) and finite(inputs.drive_torque_nm)):
            return "powertrain_not_finite"
        if not 0.0 <= pedal <= 100.0:
            return "accel_pedal_out_of_range"
    if ego_fresh and wheels_fresh:
        a = inputs.ego_accel_mps2
        hard = (
            inputs.brake_pressure_mpa >= p.hard_brake_pressure_mpa
            or a <= -p.hard_decel_mps2
            or a >= p.hard_accel_mps2
        )
        if not hard:
            ws = inputs.wheel_speeds_radps
            wheel_mps = 0.25 * (ws[0] + ws[1] + ws[2] + ws[3]) * rolling_radius_m
            v = inputs.ego_speed_mps
            if abs(v - wheel_mps) > p.speed_margin_mps + p.speed_margin_ratio * v:
                return "ego_speed_vs_wheels"
    return None


class PlausibilityFilter:
    """Debounce of :func:`implausibility` in time: see the module docstring. Deterministic:
    the time is the cycle's ``now_s``."""

    __slots__ = ("_hold_s", "_since_s", "active", "reason")

    def __init__(self, params: PlausibilityParams, control_period_s: float = 0.002) -> None:
        # the n-th cycle of the grid, half a period of tolerance for the clock's rounding
        self._hold_s = (params.debounce_cycles - 1 - 0.5) * control_period_s
        self._since_s = math.nan  # first cycle whose verdict differs from the bit (nan: none)
        self.active = False
        self.reason: str | None = None  # last implausibility seen (kept while active)

    def update(self, reason: str | None, now_s: float) -> bool:
        """Feed one cycle's verdict at ``now_s``; return whether bit 6 is set for it."""
        if (reason is not None) != self.active:
            since = self._since_s
            if since != since or now_s < since:  # the first such cycle (or time went back)
                self._since_s = since = now_s
            if now_s - since >= self._hold_s:
                self.active = not self.active
                self._since_s = math.nan
        else:
            self._since_s = math.nan
        if reason is not None:
            self.reason = reason
        return self.active
