"""Campaign engine figures: runs per minute on 1 and 2 workers (the Euro NCAP grid), the
engine's overhead per run against a bare in-process run, a 1,000-run Monte Carlo.

    .venv/bin/python bench/bench_campaign.py [--grid] [--repeat R] [--blocks B] [--mc N]
        [--penalty BLOCKS] [--idle S]

On a shared machine the speed of the same CPU-bound code drifts by 5-15 % from one minute to
the next, in CPU time as in wall time (docs/campaigns.md), more than the 5 % being measured.
So every comparison below is made within one repetition, whose measurements are seconds
apart, and the median of the repetitions is printed with their range; and the overhead is
also composed of three figures that do not depend on comparing two moments.

``--grid`` (default when nothing is asked), ``--repeat`` times, the order rotated each time:
the N = 24 runs of ``euro_ncap_ccr`` (a) one after another in this process, bare
(``run_in_process``: the simulator and the controller on a PairBus, no Dask, no row); as a
campaign on a fresh LocalCluster (b) of 1 worker, (b4) the same with the grid 4 times (4N
runs: the copies under other run ids), (c) and (c4) the same on 2 workers. Printed:

* bare: ms per run of (a), the reference of every percentage.
* campaign wall time, best: from the first submission to the end (the last row, then the
  store flushed, the client and the cluster closed, ``results.parquet`` written); the cluster's
  start is not in it, printed apart.
* speed-up (b) / (c) on the grid, and (b4) / (c4): runs per minute over 4N runs, where the
  fixed costs weigh a quarter as much. Target >= 1.8.
* fixed costs, once per campaign: the cluster's start (the median, and the first in the
  process); the first row's delay beyond the same cell's later copies in the same worker,
  (b4)'s, at the same moment (the tasks submitted, the first one sent, a fresh worker's first
  run, the row sent back); the end.
* overhead per run against (a): steady state (the interval between rows of (b4) / bare run -
  1), slope (((b4) - (b)) / 3N / bare run - 1, the fixed costs cancel), and the whole campaign
  (b) / (a) - 1, fixed costs included. Target <= 5 %.
* the three stable figures: the engine's own cost per run, measured at the same moment (the
  interval between rows minus the rows' own run times ``sim_wall_s``); the task's penalty, what
  a run costs more as its own task than in a loop in the same worker (``--blocks`` blocks of 4
  runs, each as one task then as 4 tasks: seconds apart, many times); the fixed costs over N
  runs and over 1,000. Their sum is the overhead per run.
* in one worker process (a kept 1-worker cluster, pinned like the engine's): the whole and
  marginal overhead against the bare sequence run as a task in that worker, in wall time and
  in CPU time of every process (psutil), and the CPU share of the campaign's own process.

``--penalty BLOCKS``: the task's penalty alone, pinned and not, ``--repeat`` times. ``--mc N``:
the first N runs of ``monte_carlo`` on every core, wall time with the cluster's start.
``--idle S``: the CPU an idle 1-worker cluster takes from the runs, with Dask's defaults and
with the engine's configuration. Machine: ``nproc`` cores, shared.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hil_sim.campaign.engine import Summary, local_cluster, run_campaign
from hil_sim.campaign.runs import RunSpec, expand
from hil_sim.campaign.spec import CampaignSpec, load_campaign
from hil_sim.campaign.worker import run_in_process


def bare(runs: list[RunSpec], controller: str) -> tuple[dict[str, float], float]:
    """The runs one after another in this process, nothing else, after a warm-up run
    (imports, the DBC, the plugin): (each run's wall s by run id, CPU s of this process)."""
    run_in_process(runs[0], controller)
    c0 = time.process_time()
    each = {run.run_id: timed_run(run, controller)[0] for run in runs}
    return each, time.process_time() - c0


@dataclasses.dataclass(frozen=True, slots=True)
class Measured:
    summary: Summary
    first_row_s: float  # from the first submission to the first row stored
    first_run_id: str  # that row's run
    sim_by_id: dict[str, float]  # each row's own run time in the worker (sim_wall_s)
    steady_s: float  # mean interval between consecutive rows
    steady_sim_s: float  # mean of the rows' own bare run times (sim_wall_s), the first excepted


def campaign(
    spec: CampaignSpec, runs: list[RunSpec], workers: int | None, scheduler: str | None = None
) -> Measured:
    """One campaign in a fresh directory, with the time each row was stored."""
    at: list[float] = []
    sims: list[float] = []
    ids: list[str] = []

    def on_row(row: dict[str, Any]) -> None:
        at.append(time.perf_counter())
        sims.append(float(row.get("sim_wall_s") or 0.0))
        ids.append(str(row["run_id"]))

    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        text = Path(spec.source).read_text(encoding="utf-8")
        out = Path(tmp) / "out"
        s = run_campaign(spec, runs, out, text, scheduler, workers, on_row=on_row)
        t_submit = time.perf_counter() - s.wall_s  # what follows wall_s's end is a return
    n = len(at)
    return Measured(
        summary=s,
        first_row_s=at[0] - t_submit,
        first_run_id=ids[0],
        sim_by_id=dict(zip(ids, sims, strict=True)),
        steady_s=(at[-1] - at[0]) / max(n - 1, 1),
        steady_sim_s=statistics.fmean(sims[1:]) if n > 1 else 0.0,
    )


def spread(values: list[float], fmt: str = "{:+.1%}") -> str:
    """The median of the repetitions, and their range."""
    lo, mid, hi = min(values), statistics.median(values), max(values)
    return (
        f"median {fmt.format(mid)} (from {fmt.format(lo)} to {fmt.format(hi)}, {len(values)} runs)"
    )


def copies(runs: list[RunSpec], k: int) -> list[RunSpec]:
    """The grid ``k`` times over, the copies under other run ids."""
    n = len(runs)
    out = list(runs)
    for c in range(1, k):
        out += [
            dataclasses.replace(r, index=c * n + r.index, run_id=f"{r.run_id}-{c + 1}")
            for r in runs
        ]
    return out


def grid(repeat: int, blocks: int) -> None:
    spec = load_campaign("euro_ncap_ccr")
    runs = expand(spec)
    n = len(runs)
    many = copies(runs, 4)
    bare_runs: list[dict[str, float]] = []
    ones: list[Measured] = []
    ones_many: list[Measured] = []
    twos: list[Measured] = []
    twos_many: list[Measured] = []
    for i in range(repeat):  # in turn, so that each sees the machine of the same minutes
        steps: list[Callable[[], None]] = [
            lambda: bare_runs.append(bare(runs, spec.controller)[0]),
            lambda: ones.append(campaign(spec, runs, 1)),
            lambda: ones_many.append(campaign(spec, many, 1)),
            lambda: twos.append(campaign(spec, runs, 2)),
            lambda: twos_many.append(campaign(spec, many, 2)),
        ]
        for step in steps[i % 5 :] + steps[: i % 5]:  # a drift does not favour one of them
            step()
    bares = [sum(b.values()) for b in bare_runs]
    per_run = min(bares) / n
    print(f"Euro NCAP CCR grid: {n} runs, {os.cpu_count()} cores, {repeat} repetitions")
    print(
        f"  bare, in process, one after another: {min(bares):7.2f} s best  "
        f"({per_run * 1e3:.1f} ms per run, {60.0 / per_run:.0f} runs/min)"
    )
    for label, ms, k in (
        ("1 worker ", ones, n),
        ("1 worker ", ones_many, 4 * n),
        ("2 workers", twos, n),
        ("2 workers", twos_many, 4 * n),
    ):
        m = min(ms, key=lambda m: m.summary.wall_s)
        s = m.summary
        print(
            f"  campaign, {label}, {k:3d} runs: {s.wall_s:6.2f} s best  ({k / s.wall_s * 60.0:.0f} "
            f"runs/min; cluster start {s.startup_s:.2f} s; first row after "
            f"{m.first_row_s:.3f} s; after the last row {s.wall_s - s.last_row_s:.3f} s)"
        )

    # Each repetition's own ratios: their measurements were a minute, not ten, apart.
    def ratios(a: list[Measured], b: list[Measured]) -> list[float]:
        return [x.summary.wall_s / y.summary.wall_s for x, y in zip(a, b, strict=True)]

    print(
        f"  speed-up 2 workers / 1 worker, the grid ({n} runs): "
        f"{spread(ratios(ones, twos), '{:.2f} x')}  (target >= 1.8)"
    )
    print(
        f"  speed-up 2 workers / 1 worker, runs per minute over the grid 4 times ({4 * n} runs): "
        f"{spread(ratios(ones_many, twos_many), '{:.2f} x')}  (target >= 1.8)"
    )
    # The first row of the 4N-run campaign against the same cell's later copies in the same
    # worker (their sim_wall_s), at the same moment: the dispatch, a fresh worker's first run
    # and the row's way back. (Against the mean bare run it was biased: the cells' run times
    # differ by some 10 %, and the first is not an average one.)
    first = statistics.median(
        m.first_row_s - statistics.median(m.sim_by_id[f"{m.first_run_id}-{c}"] for c in (2, 3, 4))
        for m in ones_many
    )
    first_bare = statistics.median(
        m.first_row_s - b[m.first_run_id] for m, b in zip(ones, bare_runs, strict=True)
    )
    end = statistics.median(m.summary.wall_s - m.summary.last_row_s for m in ones)
    start = statistics.median(m.summary.startup_s for m in ones)
    start_first = ones[0].summary.startup_s  # repetition 0 runs the bare sequence, then this
    print(
        f"  fixed costs per campaign (1 worker, medians): cluster start {start:.2f} s (the "
        f"first in this process {start_first:.2f} s; not in the wall time); first row beyond "
        f"the same cell's later runs in that worker {first * 1e3:+.0f} ms (beyond its bare "
        f"run, another moment: {first_bare * 1e3:+.0f} ms); end (store flushed, client and "
        f"cluster closed, Parquet written) {end * 1e3:.0f} ms"
    )
    bare_of = [b / n for b in bares]
    steady = [m.steady_s / b - 1.0 for m, b in zip(ones_many, bare_of, strict=True)]
    print(
        f"  engine overhead per run, marginal, steady state (interval between rows of {4 * n} "
        f"runs / bare run - 1), each repetition against its own bare sequence: "
        f"{spread(steady)}  (target <= 5 %)"
    )
    slope = [
        ((m4.summary.wall_s - m1.summary.wall_s) / (3 * n)) / b - 1.0
        for m1, m4, b in zip(ones, ones_many, bare_of, strict=True)
    ]
    print(
        f"  engine overhead per run, marginal, slope (({4 * n} runs - {n} runs) / {3 * n} / "
        f"bare run - 1): {spread(slope)}  (target <= 5 %)"
    )
    whole = [m.summary.wall_s / b - 1.0 for m, b in zip(ones, bares, strict=True)]
    print(
        f"  whole campaign / bare - 1 ({n} runs, 1 worker; the fixed costs but the cluster's "
        f"start included): {spread(whole)}"
    )
    inside = statistics.median((m.steady_s - m.steady_sim_s) / m.steady_sim_s for m in ones_many)
    print(
        f"  the engine's own cost per run, measured at the same moment (interval between rows "
        f"- the rows' own run times sim_wall_s, {4 * n} runs): median {inside:+.1%}"
    )
    pen = task_penalty(spec, runs, blocks, True)[0]
    print(
        f"  a run as its own task against the same run in a loop, same worker ({blocks} blocks "
        f"of 4, pinned): wall {pen:+.1%}"
    )
    for k in (n, 1000):
        fixed = (first + end) / (k * per_run)
        print(
            f"  engine overhead per run, composed of the three stable figures (own cost + the "
            f"task's penalty + fixed costs / {k} runs): {inside:+.1%} {pen:+.1%} {fixed:+.1%} "
            f"= {inside + pen + fixed:+.1%}  (target <= 5 %)"
        )
    same_worker(spec, runs, many, repeat)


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


def cpu_s(p: Any) -> float:
    t = p.cpu_times()
    return float(t.user + t.system)


def same_worker(spec: CampaignSpec, runs: list[RunSpec], many: list[RunSpec], repeat: int) -> None:
    """The cost per run with everything in one worker process: one 1-worker cluster kept for
    the whole measurement, its worker pinned and warmed as the engine's own local workers are,
    the bare sequence run as one task in that worker, the N- and kN-run campaigns through its
    scheduler, in turn, ``repeat`` times. Wall time, and CPU time: this process (client,
    scheduler, nanny) plus the worker, read with psutil. CPU time is what the engine costs
    whether or not a core was free for it; it leaves out the time a process waited for a core
    (other processes, other machines on the host), which is most of what makes the wall times
    of two minutes differ."""
    import psutil  # type: ignore[import-untyped]

    from hil_sim.campaign.worker_setup import PLUGIN_NAME, WorkerSetup, local_cores

    n = len(runs)
    client, cluster = local_cluster(1)
    walls: list[tuple[float, float, float]] = []  # bare, N runs, kN runs
    cpus: list[tuple[float, float, float]] = []
    main_share: list[float] = []
    try:
        client.register_plugin(WorkerSetup(spec.controller, local_cores(1)), name=PLUGIN_NAME)
        address = str(cluster.scheduler_address)
        me = psutil.Process()
        worker = psutil.Process(next(iter(client.run(os.getpid).values())))

        def both() -> float:
            return cpu_s(me) + cpu_s(worker)

        for _ in range(repeat):
            m0 = cpu_s(me)
            each, cpu_b = client.submit(bare, runs, spec.controller, pure=False).result()
            wall_b = sum(each.values())
            cpu_b += cpu_s(me) - m0  # this process idles meanwhile: counted on both sides
            c0 = both()
            m1 = campaign(spec, runs, None, address)
            c1 = both()
            m0 = cpu_s(me)
            m2 = campaign(spec, many, None, address)
            c2 = both()
            walls.append((wall_b, m1.summary.wall_s, m2.summary.wall_s))
            cpus.append((cpu_b, c1 - c0, c2 - c1))
            main_share.append((cpu_s(me) - m0) / len(many))
    finally:
        client.close()
        cluster.close()
    per_run = min(w[0] for w in walls) / n
    for label, data in (("wall time", walls), ("CPU time", cpus)):
        whole = [one / b - 1.0 for b, one, _ in data]
        extra = len(many) - n
        marginal = [((more - one) / extra) / (b / n) - 1.0 for b, one, more in data]
        print(
            f"  in one worker process (kept 1-worker cluster, pinned; bare there "
            f"{per_run * 1e3:.1f} ms per run), {label}, each repetition against its own bare "
            f"sequence:\n    whole campaign ({n} runs, fixed costs included) {spread(whole)};"
            f"\n    marginal (({len(many)} - {n} runs) / {extra} / bare run - 1) {spread(marginal)}"
            "  (target <= 5 %)"
        )
    cpu_per_run = statistics.median(c[0] for c in cpus) / n
    print(
        f"    of the CPU: this process (client, scheduler, nanny) "
        f"{statistics.median(main_share) * 1e3:.1f} ms per run = "
        f"{statistics.median(main_share) / cpu_per_run:+.1%} of a bare run's CPU "
        f"({cpu_per_run * 1e3:.1f} ms)"
    )


def timed_run(run: RunSpec, controller: str) -> tuple[float, float]:
    """(wall s, CPU s of this thread) of one bare run."""
    t0, c0 = time.perf_counter(), time.thread_time()
    run_in_process(run, controller)
    return time.perf_counter() - t0, time.thread_time() - c0


def timed_loop(runs: list[RunSpec], controller: str) -> list[tuple[float, float]]:
    return [timed_run(run, controller) for run in runs]


def task_penalty(spec: CampaignSpec, runs: list[RunSpec], blocks: int, pin: bool) -> list[float]:
    """What a run costs more as its own task than in a loop, in the same worker at nearly the
    same moment: ``blocks`` times, 4 runs as one task (a loop), then the same 4 runs as 4
    queued tasks, each run timed inside the worker. Returns the wall and CPU ratios (tasks /
    loop - 1) of all blocks together, and the medians of the blocks' ratios."""
    from hil_sim.campaign.worker_setup import PLUGIN_NAME, WorkerSetup, local_cores

    client, cluster = local_cluster(1)
    loop_w = loop_c = task_w = task_c = 0.0
    ratios_w: list[float] = []
    ratios_c: list[float] = []
    try:
        cores = local_cores(1) if pin else ()
        client.register_plugin(WorkerSetup(spec.controller, cores), name=PLUGIN_NAME)
        client.submit(timed_loop, runs[:2], spec.controller, pure=False).result()
        k = 4
        for i in range(blocks):
            block = [runs[(i * k + j) % len(runs)] for j in range(k)]
            a = client.submit(timed_loop, block, spec.controller, pure=False).result()
            futures = [client.submit(timed_run, r, spec.controller, pure=False) for r in block]
            b = [f.result() for f in futures]
            aw, ac = sum(x[0] for x in a), sum(x[1] for x in a)
            bw, bc = sum(x[0] for x in b), sum(x[1] for x in b)
            loop_w, loop_c, task_w, task_c = loop_w + aw, loop_c + ac, task_w + bw, task_c + bc
            ratios_w.append(bw / aw - 1.0)
            ratios_c.append(bc / ac - 1.0)
    finally:
        client.close()
        cluster.close()
    return [
        task_w / loop_w - 1.0,
        task_c / loop_c - 1.0,
        statistics.median(ratios_w),
        statistics.median(ratios_c),
    ]


def penalty(repeat: int, blocks: int) -> None:
    spec = load_campaign("euro_ncap_ccr")
    runs = expand(spec)
    for i in range(repeat):
        for pin in (True, False) if i % 2 == 0 else (False, True):
            w, c, mw, mc = task_penalty(spec, runs, blocks, pin)
            print(
                f"a run as its own queued task against the same run in a loop, same worker "
                f"({'pinned' if pin else 'not pinned'}, {blocks} blocks of 4): wall {w:+.1%} "
                f"(median of blocks {mw:+.1%}), CPU {c:+.1%} (median {mc:+.1%})"
            )


def idle(seconds: float) -> None:
    """CPU that an idle 1-worker LocalCluster uses, per process: Dask's defaults (the profiler
    off) against the engine's ``LOCAL_CLUSTER_CONFIG``."""
    import psutil

    from hil_sim.campaign.engine import LOCAL_CLUSTER_CONFIG

    base = {"distributed.worker.profile.enabled": False}
    for label, cfg in (("Dask defaults", base), ("the engine's", LOCAL_CLUSTER_CONFIG)):
        client, cluster = local_cluster(1, cfg)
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
    ap.add_argument("--penalty", type=int, default=0, metavar="BLOCKS")
    ap.add_argument("--blocks", type=int, default=20, help="--grid's task-penalty blocks")
    args = ap.parse_args()
    if args.idle:
        idle(args.idle)
    if args.penalty:
        penalty(args.repeat, args.penalty)
    if args.grid or not (args.mc or args.idle or args.penalty):
        grid(args.repeat, args.blocks)
    if args.mc:
        monte_carlo(args.mc)


if __name__ == "__main__":
    main()
