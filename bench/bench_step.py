"""Benchmark of aebd.core.step: median and p99 on cycles without and with a replan.

The inputs keep TTC* in the partial-braking band most of the time (a plan every 250 cycles),
with slowly varying values, and alternate with stretches of free driving, so that STANDBY,
PARTIAL_RECOVERY and PARTIAL_RELEASE cycles all occur. Every call is timed with
perf_counter_ns; a cycle counts as a replan when it created a new recovery plan.

    .venv/bin/python bench/bench_step.py [--cycles N] [--no-gc]

Targets (docs): p99 <= 50 us without a replan, <= 300 us with one, on an idle core.
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import time

from aebd import native
from aebd.core import ControllerParams, Inputs, initial_state, step


def _percentile(sorted_us: list[float], q: float) -> float:
    if not sorted_us:
        return math.nan
    return sorted_us[min(round(q * (len(sorted_us) - 1)), len(sorted_us) - 1)]


def _inputs(k: int, dt: float) -> Inputs:
    t = k * dt
    phase = t % 8.0
    wobble = 0.05 * math.sin(2.0 * math.pi * 1.3 * t)
    if phase < 6.0:  # closing on a braking lead: TTC* about 3.2 s
        gap, rel_v, rel_a = 30.0 + wobble, -3.0 + wobble, -4.0 + wobble
    else:  # free driving: nothing ahead
        gap, rel_v, rel_a = 80.0, 1.0, 0.0
    ego_v = 30.0 - 0.5 * wobble
    return Inputs(
        lead_valid=True,
        gap_m=gap,
        rel_speed_mps=rel_v,
        rel_accel_mps2=rel_a,
        lead_sample_time_s=t,
        ego_speed_mps=ego_v,
        ego_accel_mps2=-1.0 + wobble,
        brake_pressure_mpa=1.0,
        road_grade_pct=0.0,
        wheel_speeds_radps=(ego_v / 0.353,) * 4,
        drive_torque_nm=0.0,
        accel_pedal_pct=0.0,
        brake_pedal=False,
        aeb_switch_on=True,
    )


def run(cycles: int) -> tuple[list[float], list[float]]:
    params = ControllerParams()
    dt = params.algorithm.control_period_s
    state = initial_state(params)
    plain_us: list[float] = []
    replan_us: list[float] = []
    inputs = [_inputs(k, dt) for k in range(cycles)]
    clock = time.perf_counter_ns
    for k in range(cycles):
        before = state.plan
        t0 = clock()
        state, _ = step(params, state, inputs[k], k * dt)
        elapsed_us = (clock() - t0) / 1000.0
        if state.plan is not None and state.plan is not before:
            replan_us.append(elapsed_us)
        else:
            plain_us.append(elapsed_us)
    return plain_us, replan_us


def repeat_one_replan(repeats: int) -> list[float]:
    """Time the same replan cycle ``repeats`` times (its intrinsic cost, less scheduler noise)."""
    params = ControllerParams()
    dt = params.algorithm.control_period_s
    state = initial_state(params)
    k = 0
    while True:  # run up to the cycle just before the second plan starts
        nxt, _ = step(params, state, _inputs(k, dt), k * dt)
        if nxt.plan is not None and state.plan is not None and nxt.plan is not state.plan:
            break
        state = nxt
        k += 1
    inputs = _inputs(k, dt)
    clock = time.perf_counter_ns
    out: list[float] = []
    for _ in range(repeats):
        t0 = clock()
        step(params, state, inputs, k * dt)
        out.append((clock() - t0) / 1000.0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description="Time aebd.core.step")
    parser.add_argument("--cycles", type=int, default=50000)
    parser.add_argument("--no-gc", action="store_true", help="disable the cyclic GC while timing")
    args = parser.parse_args()
    print(native.describe())
    if args.no_gc:
        gc.disable()
    plain, replan = run(args.cycles)
    for name, xs in (("no replan", plain), ("replan", replan)):
        xs.sort()
        med = statistics.median(xs) if xs else math.nan
        p99 = _percentile(xs, 0.99)
        top = xs[-1] if xs else math.nan
        print(f"{name:10s} n={len(xs):6d} median={med:7.1f} us  p99={p99:7.1f} us", end="")
        print(f"  max={top:8.1f} us")
    same = sorted(repeat_one_replan(500))
    print(
        f"same replan x500 min={same[0]:7.1f} us  median={statistics.median(same):7.1f} us  "
        f"p99={_percentile(same, 0.99):7.1f} us"
    )


if __name__ == "__main__":
    main()
