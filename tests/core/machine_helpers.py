"""Inputs and drivers for the state-machine tests (timers counted in ticks of 2 ms)."""

from __future__ import annotations

import math
from dataclasses import replace

from aebd.core import ControllerParams, ControllerState, Inputs, Outputs, initial_state, step
from aebd.core.activation import ActivationParams

#: The seed's zones: TTC* alone starts them (the activation gate has its own tests,
#: tests/core/test_activation.py and test_activation_machine.py).
PARAMS = replace(ControllerParams(), activation=ActivationParams(enabled=False))
DT = PARAMS.algorithm.control_period_s
GAP = 50.0
EGO_V = 30.0


def mk(
    rel_v: float = -5.0,
    *,
    gap: float = GAP,
    rel_a: float = 0.0,
    lead_valid: bool = True,
    brake: bool = False,
    accel_pct: float = 0.0,
    switch: bool = True,
    flags: int = 0,
) -> Inputs:
    return Inputs(
        lead_valid=lead_valid,
        gap_m=gap,
        rel_speed_mps=rel_v,
        rel_accel_mps2=rel_a,
        lead_sample_time_s=math.nan,  # filled with the tick time by run()
        ego_speed_mps=EGO_V,
        ego_accel_mps2=0.0,
        brake_pressure_mpa=0.0,
        road_grade_pct=0.0,
        wheel_speeds_radps=(EGO_V / 0.353,) * 4,
        drive_torque_nm=0.0,
        accel_pedal_pct=accel_pct,
        brake_pedal=brake,
        aeb_switch_on=switch,
        fault_flags=flags,
    )


# TTC* bands with gap 50 m and no relative acceleration.
CLEAR = mk(-5.0)  # 10 s
FCW_BAND = mk(-9.0)  # 5.56 s: warning only
BRAKE = mk(-11.0)  # 4.55 s: partial braking
EMERG = mk(-30.0)  # 1.67 s: full braking
OPENING = mk(1.0)  # inf, relative speed > 0
NO_LEAD = mk(-11.0, lead_valid=False)


class Runner:
    """Feeds inputs one tick at a time: tick k runs at now_s = k * DT."""

    def __init__(self, params: ControllerParams = PARAMS) -> None:
        self.params = params
        self.state: ControllerState = initial_state(params)
        self.k = 0
        self.outputs: list[Outputs] = []

    @property
    def now_s(self) -> float:
        return self.k * DT

    def tick(self, inputs: Inputs) -> Outputs:
        t = self.now_s
        if inputs.lead_valid and math.isnan(inputs.lead_sample_time_s):
            inputs = replace(inputs, lead_sample_time_s=t)
        self.state, out = step(self.params, self.state, inputs, t)
        self.outputs.append(out)
        self.k += 1
        return out

    def run(self, inputs: Inputs, ticks: int) -> Outputs:
        out = self.outputs[-1] if self.outputs else None
        for _ in range(ticks):
            out = self.tick(inputs)
        assert out is not None
        return out
