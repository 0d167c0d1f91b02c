"""Campaign engine figures: runs per minute on 1 and 2 workers (the Euro NCAP grid), the
engine's overhead per run against a bare in-process run, a 1,000-run Monte Carlo.

    .venv/bin/python bench/bench_campaign.py [--grid] [--mc N] [--repeat 1] [--idle S]

``--grid`` (default when nothing is asked), each ``--repeat`` times in turn, best of them kept
per figure: the N = 24 runs of ``euro_ncap_ccr`` (a) one after another in this process, bare
(``run_in_process``: the simulator and the controller on a PairBus, no Dask, no row), (b) as a
campaign on a LocalCluster of 1 worker, (b2) the same with the grid twice (2N runs: the
second copy under other run ids), (c) on 2 workers. What is printed:

* bare: ms per run of (a), the reference of every percentage.
* campaign wall time: from the first submission to the end (the last row, then the store
  flushed, the client and the cluster closed, ``results.parquet`` written); the cluster's start
  is not in it, printed apart. Runs per minute from it.
* fixed costs, once per campaign: the cluster's start; the first row's delay beyond one bare
  run (the tasks submitted, the first one sent, a fresh worker's first run); the end (wall
  time after the last row: store flushed, client and cluster closed, Parquet written).
* per-run marginal overhead, what each further run costs beyond a bare run, two ways:
  steady state, the mean interval between consecutive rows of (b2) (one worker busy all the
  time: the run, the task's dispatch, the row built, sent and stored) minus the bare run;
  and the slope, ((b2) - (b)) / N minus the bare run (the fixed costs cancel). Both compare
  the worker with (a), measured at another moment: on a shared machine the CPU a run costs
  drifts by several % from one minute to the next (docs/campaigns.md), so also printed: the
  steady interval minus the rows' own bare run times (``sim_wall_s``, measured inside the
  worker at the same moment), which is the engine's own cost per run.
* the old figure, whole campaign minus bare: ((b) - (a)) / N, fixed costs included (spread
  over 24 runs), with its end-of-campaign share.
* the marginal overhead again, in one worker process: a 1-worker cluster kept for the
  measurement, the bare sequence run as a task in its worker, (b) and (b2) through its
  scheduler (fixed costs: no cluster start or close); steady state and slope against that
  bare sequence. Each campaign above starts a fresh worker process, and what a run costs
  differs by several % between processes; here it is one process throughout.
* speed-up (b) / (c). Targets: speed-up >= 1.8; engine overhead per run <= 5 %.

``--mc N``: the first N runs of ``monte_carlo`` on every core, wall time with the cluster's
start. ``--idle S``: the CPU an idle 1-worker cluster takes from the runs, with Dask's defaults
and with the engine's configuration. Machine: ``nproc`` cores, shared.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from hil_sim.campaign.engine import Summary, run_campaign
from hil_sim.campaign.runs import RunSpec, expand
from hil_sim.campaign.spec import CampaignSpec, load_campaign
from hil_sim.campaign.worker import run_in_process


def bare(runs: list[RunSpec], controller: str) -> float:
    """Seconds for the runs one after another in this process, nothing else."""
    run_in_process(runs[0], controller)  # warm: imports, the DBC, the plugin
    t0 = time.perf_counter()
    for run in runs:
        run_in_process(run, controller)
    return time.perf_counter() - t0


@dataclasses.dataclass(frozen=True, slots=True)
class Measured:
    summary: Summary
    first_row_s: float  # from the first submission to the first row stored
    steady_s: float  # mean interval between consecutive rows
    steady_sim_s: float  # mean of the rows' own bare run times (sim_wall_s), the first excepted
    sim_total_s: float  # sum of every row's sim_wall_s


def campaign(
    spec: CampaignSpec, runs: list[RunSpec], workers: int | None, scheduler: str | None = None
) -> Measured:
    """One campaign in a fresh directory, with the time each row was stored."""
    at: list[float] = []
    sims: list[float] = []

    def on_row(row: dict[str, Any]) -> None:
        at.append(time.perf_counter())
        sims.append(float(row.get("sim_wall_s") or 0.0))

    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        text = Path(spec.source).read_text(encoding="utf-8")
        out = Path(tmp) / "out"
        s = run_campaign(spec, runs, out, text, scheduler, workers, on_row=on_row)
        t_submit = time.perf_counter() - s.wall_s  # what follows wall_s's end is a return
    n = len(at)
    return Measured(
        summary=s,
        first_row_s=at[0] - t_submit,
        steady_s=(at[-1] - at[0]) / max(n - 1, 1),
        steady_sim_s=statistics.fmean(sims[1:]) if n > 1 else 0.0,
        sim_total_s=sum(sims),
    )


def _ms(seconds: float, per_run: float) -> str:
    return f"{seconds * 1e3:+.1f} ms = {100.0 * seconds / per_run:+.1f} %"


def grid(repeat: int) -> None:
    spec = load_campaign("euro_ncap_ccr")
    runs = expand(spec)
    n = len(runs)
    twice = runs + [dataclasses.replace(r, index=n + r.index, run_id=f"{r.run_id}-2") for r in runs]
    t_bares: list[float] = []
    ones: list[Measured] = []
    doubles: list[Measured] = []
    twos: list[Measured] = []
    for _ in range(repeat):  # in turn, so that each sees the machine of the same minutes
        t_bares.append(bare(runs, spec.controller))
        ones.append(campaign(spec, runs, 1))
        doubles.append(campaign(spec, twice, 1))
        twos.append(campaign(spec, runs, 2))
    t_bare = min(t_bares)
    one = min(ones, key=lambda m: m.summary.wall_s)
    dbl = min(doubles, key=lambda m: m.summary.wall_s)
    two = min(twos, key=lambda m: m.summary.wall_s)
    per_run = t_bare / n
    print(f"Euro NCAP CCR grid: {n} runs, {os.cpu_count()} cores, best of {repeat}")
    print(
        f"  bare, in process, one after another: {t_bare:7.2f} s  "
        f"({per_run * 1e3:.1f} ms per run, {60.0 / per_run:.0f} runs/min)"
    )
    for label, m, k in (("1 worker ", one, n), ("1 worker ", dbl, 2 * n), ("2 workers", two, n)):
        s = m.summary
        print(
            f"  campaign, {label}, {k} runs: {s.wall_s:7.2f} s  ({k / s.wall_s * 60.0:.0f} "
            f"runs/min; cluster start {s.startup_s:.2f} s; first row after "
            f"{m.first_row_s:.3f} s; after the last row {s.wall_s - s.last_row_s:.3f} s)"
        )
    print(
        f"  speed-up 2 workers / 1 worker: {one.summary.wall_s / two.summary.wall_s:.2f} x"
        "  (target >= 1.8)"
    )
    first = min(m.first_row_s for m in ones) - per_run
    end = min(m.summary.wall_s - m.summary.last_row_s for m in ones)
    start = min(m.summary.startup_s for m in ones)
    print(
        f"  fixed costs per campaign (1 worker): cluster start {start:.2f} s (not in the wall "
        f"time); first row beyond a bare run {first * 1e3:+.0f} ms; end (store flushed, client "
        f"and cluster closed, Parquet written) {end * 1e3:.0f} ms"
    )
    steady = min(m.steady_s for m in doubles) - per_run
    print(
        f"  engine overhead per run, marginal, steady state ({2 * n} runs: interval between "
        f"rows - bare run): {_ms(steady, per_run)} of a bare run  (target <= 5 %)"
    )
    slope = (dbl.summary.wall_s - one.summary.wall_s) / n - per_run
    fixed = one.summary.wall_s - n * (per_run + slope)
    print(
        f"  engine overhead per run, marginal, slope (({2 * n} runs - {n} runs) / {n} - bare "
        f"run): {_ms(slope, per_run)}  (target <= 5 %); the fixed part of the wall time "
        f"it leaves: {fixed:.3f} s"
    )
    inside = min(m.steady_s - m.steady_sim_s for m in doubles)
    print(
        f"  engine overhead per run, marginal, against the worker's own bare run times "
        f"(interval between rows - sim_wall_s): {_ms(inside, per_run)}"
    )
    over = (one.summary.wall_s - t_bare) / n
    tail = (one.summary.wall_s - one.summary.last_row_s) / n
    print(
        f"  whole campaign - bare, per run ({n} runs, 1 worker; fixed costs but the cluster's "
        f"start included): {_ms(over, per_run)}, of which the end {_ms(tail, per_run)}"
    )
    whole_inside = (one.summary.wall_s - one.sim_total_s) / n
    print(f"  whole campaign - its rows' own bare run times, per run: {_ms(whole_inside, per_run)}")
    same_worker(spec, runs, twice, repeat)


def monte_carlo(n: int) -> None:
    spec = load_campaign("monte_carlo")
    runs = expand(spec)[:n]
    t0 = time.perf_counter()
    s = campaign(spec, runs, None).summary
    total = time.perf_counter() - t0
    print(
        f"Monte Carlo: {len(runs)} runs on {s.workers} workers: {total:.1f} s wall "
        f"(cluster start {s.startup_s:.1f} s; {len(runs) / s.wall_s * 60.0:.0f} runs/min); "
        f"{s.failed} not passed (collisions), {s.errors} errors"
    )


def local_cluster(config: dict[str, Any]) -> tuple[Any, Any]:
    """(client, cluster): a LocalCluster of one single-threaded worker, like the engine's."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(config):
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=1,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    return Client(cluster), cluster  # type: ignore[no-untyped-call]


def same_worker(spec: CampaignSpec, runs: list[RunSpec], twice: list[RunSpec], repeat: int) -> None:
    """The marginal cost per run with everything in one worker process: one 1-worker cluster
    kept for the whole measurement, the bare sequence run as one task in its worker, the N- and
    2N-run campaigns through its scheduler, in turn (``repeat`` times, best of each kept).
    Fresh processes differ from each other by several % in what a run costs
    (docs/campaigns.md), which the comparisons with this process's bare run carry."""
    from hil_sim.campaign.engine import LOCAL_CLUSTER_CONFIG

    n = len(runs)
    client, cluster = local_cluster(LOCAL_CLUSTER_CONFIG)
    try:
        address = str(cluster.scheduler_address)
        bares: list[float] = []
        ones: list[Measured] = []
        doubles: list[Measured] = []
        for _ in range(repeat):
            bares.append(float(client.submit(bare, runs, spec.controller, pure=False).result()))
            ones.append(campaign(spec, runs, None, address))
            doubles.append(campaign(spec, twice, None, address))
    finally:
        client.close()
        cluster.close()
    per_run = min(bares) / n
    steady = min(m.steady_s for m in doubles) - per_run
    one = min(m.summary.wall_s for m in ones)
    slope = (min(m.summary.wall_s for m in doubles) - one) / n - per_run
    print(
        f"  in one worker process (a kept 1-worker cluster; bare there {per_run * 1e3:.1f} ms per "
        f"run): engine overhead per run, marginal, steady state {_ms(steady, per_run)}; slope "
        f"{_ms(slope, per_run)}  (target <= 5 %)"
    )


def idle(seconds: float) -> None:
    """CPU that an idle 1-worker LocalCluster uses, per process: Dask's defaults (the profiler
    off) against the engine's ``LOCAL_CLUSTER_CONFIG``."""
    import psutil  # type: ignore[import-untyped]

    from hil_sim.campaign.engine import LOCAL_CLUSTER_CONFIG

    def cpu_s(p: psutil.Process) -> float:
        t = p.cpu_times()
        return float(t.user + t.system)

    base = {"distributed.worker.profile.enabled": False}
    for label, cfg in (("Dask defaults", base), ("the engine's", LOCAL_CLUSTER_CONFIG)):
        client, cluster = local_cluster(cfg)
        me = psutil.Process()
        worker = psutil.Process(next(iter(client.run(os.getpid).values())))
        time.sleep(2.0)
        a, b, t0 = cpu_s(me), cpu_s(worker), time.perf_counter()
        time.sleep(seconds)
        dt = time.perf_counter() - t0
        print(
            f"idle 1-worker cluster, {label} configuration, {seconds:g} s: this process "
            f"(client, scheduler, nanny) {100 * (cpu_s(me) - a) / dt:.2f} % of a core, "
            f"the worker {100 * (cpu_s(worker) - b) / dt:.2f} %"
        )
        client.close()
        cluster.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", action="store_true")
    ap.add_argument("--mc", type=int, default=0, metavar="N")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--idle", type=float, default=0.0, metavar="S")
    args = ap.parse_args()
    if args.idle:
        idle(args.idle)
    if args.grid or not (args.mc or args.idle):
        grid(args.repeat)
    if args.mc:
        monte_carlo(args.mc)


if __name__ == "__main__":
    main()
