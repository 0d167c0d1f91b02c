"""The controller's state between two control cycles (a frozen, slotted dataclass)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from aebd.core.lead import EMPTY_HISTORY, LeadHistory
from aebd.core.lead_estimator import NO_ESTIMATE, LeadEstimate
from aebd.core.params import ControllerParams
from aebd.core.profiles import Cubic
from aebd.core.recovery import RecoveryPlan
from aebd.core.types import Inputs
from aebd.icd import AebMode, AebState


@dataclass(frozen=True, slots=True, init=False)
class ControllerState:
    """Everything :func:`aebd.core.step` remembers from one cycle to the next.

    - ``ttc_s``/``ttc_time_s`` and ``ttc_prev_s``/``ttc_prev_time_s``: TTC* at the last two
      radar samples (times on the caller's clock; ``nan`` when there is none), for the slope
      of the TTC profile.
    - ``pressure_1_mpa``, ``pressure_2_mpa``: the desired actual pressure of the last and the
      last-but-one cycle (for the extrapolated start values of Eq. 11-12).
    - ``plan``: the recovery plan in force (PARTIAL_RECOVERY), else None.
    - ``ramp``/``ramp_t0_s``: the release cubic in force (PARTIAL_RELEASE, or the ramp-out of
      a braking interrupted by INHIBITED/FAULT), else None.
    - ``fcw``/``fcw_since_s``: the warning and the time it was raised.
    - ``estimate``: the lead-state estimator's memory (``NO_ESTIMATE`` while it is bypassed
      or in a fault; with no lead, only the ego's odometry and accelerometer low-pass).
    - ``command_1_mpa``, ``command_2_mpa``: the pressure command of the last and the
      last-but-one cycle (a filtered-path plan starts from their extrapolation).
    - ``drive_torque_1_nm``, ``drive_torque_rate_nmps``: the drive torque of the last cycle
      (``nan`` before the first) and its rate, low-passed (the filtered path's drive-torque
      feed-forward, docs/algorithm.md 10.4).
    - ``lead_inputs``: the inputs with the lead the estimator made of them, as this cycle
      used them (None while it is bypassed or there is no lead): for traces.
    - ``prev_now_s``: the time of the last-but-one cycle (``nan`` before the second), so
      that the extrapolations of Eq. 11-12 from the last two cycles' values use the
      cycles' own times, not the 2 ms grid (the event-triggered loop, issue 28).
    - ``fcw_cond_since_s``: since when TTC* and the warning's test have held without a
      break (``nan``: not now), for ``activation.fcw_confirm_s``.
    """

    state: AebState
    reason: str
    mode: AebMode
    last_now_s: float
    ttc_s: float
    ttc_time_s: float
    ttc_prev_s: float
    ttc_prev_time_s: float
    lead_history: LeadHistory
    pressure_1_mpa: float
    pressure_2_mpa: float
    plan: RecoveryPlan | None
    ramp: Cubic | None
    ramp_t0_s: float
    fcw: bool
    fcw_since_s: float
    estimate: LeadEstimate = NO_ESTIMATE
    command_1_mpa: float = 0.0
    command_2_mpa: float = 0.0
    drive_torque_1_nm: float = math.nan
    drive_torque_rate_nmps: float = 0.0
    lead_inputs: Inputs | None = None
    prev_now_s: float = math.nan
    fcw_cond_since_s: float = math.nan

    def __init__(
        self,
        state: AebState,
        reason: str,
        mode: AebMode,
        last_now_s: float,
        ttc_s: float,
        ttc_time_s: float,
        ttc_prev_s: float,
        ttc_prev_time_s: float,
        lead_history: LeadHistory,
        pressure_1_mpa: float,
        pressure_2_mpa: float,
        plan: RecoveryPlan | None,
        ramp: Cubic | None,
        ramp_t0_s: float,
        fcw: bool,
        fcw_since_s: float,
        estimate: LeadEstimate = NO_ESTIMATE,
        command_1_mpa: float = 0.0,
        command_2_mpa: float = 0.0,
        drive_torque_1_nm: float = math.nan,
        drive_torque_rate_nmps: float = 0.0,
        lead_inputs: Inputs | None = None,
        prev_now_s: float = math.nan,
        fcw_cond_since_s: float = math.nan,
    ) -> None:
        object.__setattr__(self, "state", state)
        object.__setattr__(self, "reason", reason)
        object.__setattr__(self, "mode", mode)
        object.__setattr__(self, "last_now_s", last_now_s)
        object.__setattr__(self, "ttc_s", ttc_s)
        object.__setattr__(self, "ttc_time_s", ttc_time_s)
        object.__setattr__(self, "ttc_prev_s", ttc_prev_s)
        object.__setattr__(self, "ttc_prev_time_s", ttc_prev_time_s)
        object.__setattr__(self, "lead_history", lead_history)
        object.__setattr__(self, "pressure_1_mpa", pressure_1_mpa)
        object.__setattr__(self, "pressure_2_mpa", pressure_2_mpa)
        object.__setattr__(self, "plan", plan)
        object.__setattr__(self, "ramp", ramp)
        object.__setattr__(self, "ramp_t0_s", ramp_t0_s)
        object.__setattr__(self, "fcw", fcw)
        object.__setattr__(self, "fcw_since_s", fcw_since_s)
        object.__setattr__(self, "estimate", estimate)
        object.__setattr__(self, "command_1_mpa", command_1_mpa)
        object.__setattr__(self, "command_2_mpa", command_2_mpa)
        object.__setattr__(self, "drive_torque_1_nm", drive_torque_1_nm)
        object.__setattr__(self, "drive_torque_rate_nmps", drive_torque_rate_nmps)
        object.__setattr__(self, "lead_inputs", lead_inputs)
        object.__setattr__(self, "prev_now_s", prev_now_s)
        object.__setattr__(self, "fcw_cond_since_s", fcw_cond_since_s)


def initial_state(params: ControllerParams) -> ControllerState:
    """STANDBY, no history, no braking (``params`` is taken for future use and symmetry)."""
    del params
    nan = math.nan
    return ControllerState(
        state=AebState.STANDBY,
        reason="init",
        mode=AebMode.NONE,
        last_now_s=nan,
        ttc_s=math.inf,
        ttc_time_s=nan,
        ttc_prev_s=math.inf,
        ttc_prev_time_s=nan,
        lead_history=EMPTY_HISTORY,
        pressure_1_mpa=0.0,
        pressure_2_mpa=0.0,
        plan=None,
        ramp=None,
        ramp_t0_s=nan,
        fcw=False,
        fcw_since_s=nan,
    )
