"""Traffic hours: CPU time of SUMO traffic in closed loop with aebd in process.

    .venv/bin/python bench/bench_traffic.py [--minutes 60] [--vehicles 50] [--profile icd]
        [--seed N] [--set SECTION.KEY=VALUE ...]

The built-in ``traffic/highway_traffic`` scenario (a closed three-lane highway, the ego
following traffic, an injected emergency about every 5 min) for ``--minutes`` of simulated
time with ``--vehicles`` SUMO vehicles: hil_sim's lockstep runner and aebd's
BusClockServer in one thread on a PairBus (``--profile toyota_rav4_2017``: one pair per
channel, the car's stages). Printed: CPU time of the process for the run (SUMO, plant,
sensors, bus and aebd together), SUMO's share (its step alone, timed around each call),
real-time factor, and that CPU time scaled to one hour of traffic (target: under 3 min,
issue 25), plus the run's traffic metrics. ``--seed``: the traffic's seed (SUMO's and the
injected emergencies'; default the scenario's); ``--set``: one aebd setting (TOML value),
e.g. ``activation.enabled=true``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from aebd import native
from hil_sim.cli.naturalistic_cmd import apply_setting
from hil_sim.scenario import load_scenario
from hil_sim.traffic import world  # noqa: F401  (imports libsumo quietly first)
from tests.closed_loop.harness import run_in_process, run_vehicle_in_process


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--vehicles", type=int, default=50)
    ap.add_argument("--profile", default="icd")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    args = ap.parse_args()
    sc = load_scenario("traffic/highway_traffic")
    assert sc.traffic is not None
    spec = dataclasses.replace(sc.traffic, vehicles=args.vehicles)
    if args.seed is not None:
        spec = dataclasses.replace(spec, seed=args.seed)
    doc: dict[str, object] = {}
    for setting in args.set:
        try:
            apply_setting(doc, setting)
        except ValueError as e:
            raise SystemExit(f"bench_traffic: {e}") from None
    sc = dataclasses.replace(sc, duration_s=60.0 * args.minutes, traffic=spec)
    sumo_s = [0.0]
    import libsumo

    step = libsumo.simulationStep

    def timed_step() -> None:
        t = time.process_time()
        step()
        sumo_s[0] += time.process_time() - t

    libsumo.simulationStep = timed_step  # SUMO's share, measured around each step
    t_cpu = time.process_time()
    t_wall = time.perf_counter()
    icd = args.profile == "icd"
    res = run_in_process(sc, doc) if icd else run_vehicle_in_process(sc, args.profile, doc)
    cpu = time.process_time() - t_cpu
    wall = time.perf_counter() - t_wall
    rep = res.report
    hours = sc.duration_s / 3600.0
    print(f"build: {native.describe()}; profile {args.profile}; seed {spec.seed}; set {args.set}")
    print(
        f"{args.minutes:g} min of traffic, {args.vehicles} vehicles: CPU {cpu:.1f} s "
        f"(SUMO {sumo_s[0]:.1f} s), wall {wall:.1f} s, {sc.duration_s / cpu:.1f}x real time "
        f"on CPU; per hour of traffic: {cpu / hours / 60.0:.2f} min CPU (target < 3)"
    )
    keys = [k for k in rep if k.startswith(("n_", "emergenc", "traffic_", "min_ttc_true"))]
    print(", ".join(f"{k}={rep[k]}" for k in keys))
    print(f"collision={rep['collision']} completed={rep['completed']}")
    print(
        "activations (kind, t_s, x_m, y_m, prompted, lowest true TTC in the second before): "
        + rep["activations_json"]
    )


if __name__ == "__main__":
    main()
