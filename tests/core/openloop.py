"""A crude open-loop ego/lead kinematics for the paper's two scenarios (tests only).

The ego: ``a = -(4 G P_act) / (m r) - D_a(v) / m``, with ``P_act`` the commanded pressure
through the first-order hydraulic lag, applied from the next cycle on; no tyre limit other
than a cap at 1 g. The lead follows a scripted piecewise-constant acceleration.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from aebd.core import ControllerParams, Inputs, Outputs, initial_state, step
from aebd.physics import drag_force_n

KMH = 1.0 / 3.6


@dataclass(frozen=True)
class LeadPhase:
    """Decelerate at ``decel_mps2`` from ``start_s`` until ``target_speed_mps``."""

    start_s: float
    decel_mps2: float
    target_speed_mps: float
    ramp_s: float = 0.0  # the deceleration builds up linearly over this time


@dataclass
class Trace:
    t_s: list[float]
    outputs: list[Outputs]
    ego_speed_mps: list[float]
    lead_speed_mps: list[float]
    gap_m: list[float]
    ego_accel_mps2: list[float]


def run(
    params: ControllerParams,
    ego_speed_mps: float,
    gap_m: float,
    phases: tuple[LeadPhase, ...],
    duration_s: float,
    on_tick: Callable[[int, Outputs], None] | None = None,
    quantize: bool = False,
) -> Trace:
    """Run open loop; ``quantize`` rounds the sensor values to the ICD resolutions."""
    veh = params.vehicle
    alg = params.algorithm
    dt = alg.control_period_s
    g_total = 4.0 * veh.brake_gain_nm_per_mpa / (veh.mass_kg * veh.rolling_radius_m)
    v_e = ego_speed_mps
    v_l = ego_speed_mps
    gap = gap_m
    p_act = 0.0
    p_cmd = 0.0
    state = initial_state(params)
    trace = Trace([], [], [], [], [], [])
    n = round(duration_s / dt)
    for k in range(n):
        t = k * dt
        a_l = 0.0
        for ph in phases:
            if t >= ph.start_s and v_l > ph.target_speed_mps:
                build = 1.0 if ph.ramp_s <= 0.0 else min((t - ph.start_s) / ph.ramp_s, 1.0)
                a_l = -ph.decel_mps2 * build
        a_e = -g_total * p_act - drag_force_n(v_e, veh) / veh.mass_kg
        a_e = max(a_e, -veh.gravity_mps2)
        if v_e <= 0.0:
            a_e = 0.0
        inputs = Inputs(
            lead_valid=True,
            gap_m=gap,
            rel_speed_mps=v_l - v_e,
            rel_accel_mps2=a_l - a_e,
            lead_sample_time_s=t,
            ego_speed_mps=v_e,
            ego_accel_mps2=a_e,
            brake_pressure_mpa=p_act,
            road_grade_pct=0.0,
            wheel_speeds_radps=(v_e / veh.rolling_radius_m,) * 4,
            drive_torque_nm=0.0,
            accel_pedal_pct=0.0,
            brake_pedal=False,
            aeb_switch_on=True,
        )
        if quantize:
            inputs = _quantized(inputs)
        state, out = step(params, state, inputs, t)
        if on_tick is not None:
            on_tick(k, out)
        trace.t_s.append(t)
        trace.outputs.append(out)
        trace.ego_speed_mps.append(v_e)
        trace.lead_speed_mps.append(v_l)
        trace.gap_m.append(gap)
        trace.ego_accel_mps2.append(a_e)
        # Plant: the command of this cycle acts from the next one (bus delay), lagged.
        tau_h = alg.hydraulic_time_constant_s
        p_act += (p_cmd - p_act) * (1.0 - math.exp(-dt / tau_h)) if tau_h > 0 else p_cmd - p_act
        p_cmd = out.pressure_req_mpa if out.brake_req_active else 0.0
        gap += (v_l - v_e) * dt + 0.5 * (a_l - a_e) * dt * dt
        v_e = max(v_e + a_e * dt, 0.0)
        v_l = max(v_l + a_l * dt, 0.0)
    return trace


def _q(x: float, res: float) -> float:
    return round(x / res) * res


def _quantized(i: Inputs) -> Inputs:
    """The ICD resolutions: gap 0.02 m, speeds 0.01 m/s, accelerations 0.01 m/s^2."""
    return replace(
        i,
        gap_m=_q(i.gap_m, 0.02),
        rel_speed_mps=_q(i.rel_speed_mps, 0.01),
        rel_accel_mps2=_q(i.rel_accel_mps2, 0.01),
        ego_speed_mps=_q(i.ego_speed_mps, 0.01),
        ego_accel_mps2=_q(i.ego_accel_mps2, 0.01),
        brake_pressure_mpa=_q(i.brake_pressure_mpa, 0.01),
    )


PARTIAL = (
    LeadPhase(1.0, 2.55, 90.0 * KMH),
    LeadPhase(5.5, 2.25, 80.0 * KMH),
)
#: The same with the lead's deceleration building up at 10 m/s^3 (as hil_sim's lead model).
PARTIAL_JERK = (
    LeadPhase(1.0, 2.55, 90.0 * KMH, 2.55 / 10.0),
    LeadPhase(5.5, 2.25, 80.0 * KMH, 2.25 / 10.0),
)
#: hil_sim's paper_full: -8 m/s^2 reached at 40 m/s^3, braking to a stop.
FULL_JERK = (LeadPhase(0.5, 8.0, 0.0, 0.2),)
#: "Sudden braking": the lead's brakes build up in two stages, 2 m/s^2 for 0.1 s then
#: 8 m/s^2 (a pure 8 m/s^2 step is recovered by partial braking alone, see docs).
FULL = (LeadPhase(0.3, 2.0, 50.0 * KMH), LeadPhase(0.4, 8.0, 50.0 * KMH))


def segments(trace: Trace) -> list[tuple[float, str]]:
    """(start time, state name) of each run of equal states."""
    out: list[tuple[float, str]] = []
    for t, o in zip(trace.t_s, trace.outputs, strict=True):
        name = o.state.name
        if not out or out[-1][1] != name:
            out.append((t, name))
    return out
