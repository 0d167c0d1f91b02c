"""Benchmark of aebd.core.step: median and p99 on cycles without and with a replan.

Runs the paper's partial-braking situation open loop (a lead decelerating ahead of a
110 km/h ego) so that both kinds of cycle occur, times every call with perf_counter_ns, and
classifies a cycle as a replan when a new recovery plan was created during it.

    .venv/bin/python bench/bench_step.py [--cycles N] [--repeats R]
"""

from __future__ import annotations

import argparse
import statistics
import time

from aebd.core import ControllerParams, Inputs, initial_state, step


def _percentile(sorted_us: list[float], q: float) -> float:
    if not sorted_us:
        return float("nan")
    i = min(round(q * (len(sorted_us) - 1)), len(sorted_us) - 1)
    return sorted_us[i]


def run(cycles: int) -> tuple[list[float], list[float]]:
    params = ControllerParams()
    dt = params.algorithm.control_period_s
    state = initial_state(params)
    plain_us: list[float] = []
    replan_us: list[float] = []
    v_e, v_l, gap = 30.56, 30.56, 40.0
    p_act = 0.0
    for k in range(cycles):
        t = k * dt
        cycle_t = t % 6.0
        a_l = -3.0 if 0.5 <= cycle_t < 2.5 else (1.5 if cycle_t >= 4.0 and v_l < 30.0 else 0.0)
        a_e = -2.2 * p_act - 0.25
        inputs = Inputs(
            True,
            gap,
            v_l - v_e,
            a_l - a_e,
            t,
            v_e,
            a_e,
            p_act,
            0.0,
            (v_e / 0.353,) * 4,
            0.0,
            0.0,
            False,
            True,
            0,
        )
        before = state.plan
        t0 = time.perf_counter_ns()
        state, out = step(params, state, inputs, t)
        elapsed_us = (time.perf_counter_ns() - t0) / 1000.0
        if state.plan is not None and state.plan is not before:
            replan_us.append(elapsed_us)
        else:
            plain_us.append(elapsed_us)
        p_act += (out.pressure_req_mpa - p_act) * dt / 0.06
        gap = max(gap + (v_l - v_e) * dt, 1.0)
        v_e = max(v_e + a_e * dt, 5.0)
        v_l = max(v_l + a_l * dt, 5.0)
        if cycle_t > 5.99:
            v_e, v_l, gap = 30.56, 30.56, 40.0
    return plain_us, replan_us


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=30000)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    plain: list[float] = []
    replan: list[float] = []
    for _ in range(args.repeats):
        p, r = run(args.cycles)
        plain += p
        replan += r
    for name, xs in (("no replan", plain), ("replan", replan)):
        xs.sort()
        med = statistics.median(xs) if xs else float("nan")
        print(
            f"{name:10s} n={len(xs):6d} median={med:7.1f} us  p99={_percentile(xs, 0.99):7.1f} us"
            f"  max={xs[-1] if xs else float('nan'):8.1f} us"
        )


if __name__ == "__main__":
    main()
