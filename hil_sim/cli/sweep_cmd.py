"""``hil_sim sweep``: many scenarios, each against its own spawned aebd; one table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hil_sim.cli.common import (
    EXIT_EXPECT,
    EXIT_FAIL,
    EXIT_OK,
    EXIT_USAGE,
    VehicleArgError,
    add_timing_arguments,
    add_vehicle_argument,
    err,
    load_vehicle,
)
from hil_sim.closed_loop import ClosedLoopError, read_aebd_config, run_closed_loop
from hil_sim.faults_vehicle import VehicleFaultError
from hil_sim.lockstep_runner import LockstepOptions
from hil_sim.scenario import ScenarioError, builtin_names, load_scenario
from hil_sim.spawn import merged_config
from hil_sim.tables import baseline_table, paper_table, sweep_table


def add_subparser(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "sweep", help="run many scenarios (each with a spawned aebd) and print one table"
    )
    p.add_argument(
        "--scenario",
        action="append",
        default=[],
        metavar="NAME_OR_FILE",
        help="repeatable; default: every built-in scenario",
    )
    p.add_argument("--aebd-config", type=Path, metavar="FILE", help="aebd configuration")
    p.add_argument("--out", type=Path, default=Path("hil_sim_out"), metavar="DIR")
    add_vehicle_argument(p)
    p.add_argument("--markdown", action="store_true", help="print Markdown tables")
    p.add_argument("--plot", action="store_true", help="also write a figure per scenario")
    p.add_argument(
        "--compare-step",
        action="store_true",
        help="run the paper scenarios again with [algorithm] pressure_profile = "
        '"step" (the stiff baseline) and print the jerk comparison',
    )
    p.add_argument(
        "--compare-profile",
        metavar="NAME",
        help="run the paper scenarios again with [algorithm] profile = NAME (e.g. paper: the "
        "seed's behaviour) and put both configurations side by side in the paper table",
    )
    add_timing_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    names = args.scenario or builtin_names()
    try:
        scenarios = [load_scenario(n) for n in names]
        cfg = read_aebd_config(args.aebd_config)
        vehicle, vehicle_arg = load_vehicle(args.vehicle)
    except (ScenarioError, ClosedLoopError, VehicleArgError) as e:
        err(str(e))
        return EXIT_USAGE
    opts = LockstepOptions(args.timeout, args.retries, args.startup_timeout)
    reports: list[dict[str, Any]] = []
    code = EXIT_OK
    jobs = [(sc, cfg, "") for sc in scenarios]
    if args.compare_step:
        step_cfg = merged_config(cfg, {"algorithm": {"pressure_profile": "step"}})
        jobs += [(sc, step_cfg, "step") for sc in scenarios if sc.name.startswith("paper_")]
    if args.compare_profile:
        prof_cfg = merged_config(cfg, {"algorithm": {"profile": args.compare_profile}})
        jobs += [
            (sc, prof_cfg, f"profile-{args.compare_profile}")
            for sc in scenarios
            if sc.name.startswith("paper_")
        ]
    baseline: dict[str, dict[str, Any]] = {}
    profiled: list[dict[str, Any]] = []
    for sc, job_cfg, tag in tqdm(jobs, desc="sweep", unit="run", leave=False):
        try:
            res = run_closed_loop(
                sc,
                args.out,
                job_cfg,
                options=opts,
                plot=args.plot,
                tag=tag,
                vehicle=vehicle,
                vehicle_arg=vehicle_arg,
            )
        except VehicleFaultError as e:  # a fault this car cannot carry: not run, said so
            tqdm.write(f"hil_sim: skipped: {e}", file=sys.stderr)
            continue
        except (ClosedLoopError, OSError) as e:
            tqdm.write(f"hil_sim: {sc.name}: {e}", file=sys.stderr)
            code = EXIT_FAIL
            continue
        if res.result is None:
            code = EXIT_FAIL
            continue
        rep = res.result.report
        if tag.startswith("profile-"):
            profiled.append(rep)
            continue
        if tag:
            baseline[sc.name] = rep
            continue
        reports.append(rep)
        if rep["error"] or res.daemon_problem:
            tqdm.write(f"hil_sim: {sc.name}: {rep['error'] or res.daemon_problem}", file=sys.stderr)
            code = EXIT_FAIL
        elif not rep["expectations_met"] and code == EXIT_OK:
            code = EXIT_EXPECT
    bus = reports[0]["bus"] if reports else "-"
    print(
        f"{len(reports)} scenarios, lockstep, each against its own aebd ({bus} or alike)"
        + (f", vehicle {vehicle.name}" if vehicle is not None else "")
        + (f", aebd config {args.aebd_config}" if args.aebd_config else "")
    )
    print()
    print(sweep_table(reports, args.markdown))
    paper = paper_table(reports, args.markdown, profiled or None, args.compare_profile or "paper")
    if paper:
        print()
        print(paper)
    pairs = [(r, baseline[r["scenario"]]) for r in reports if r["scenario"] in baseline]
    if pairs:
        print()
        print(baseline_table(pairs, args.markdown))
    print()
    print(f"reports: {args.out}/")
    return code
