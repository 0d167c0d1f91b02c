"""The engine: a campaign's runs on Dask distributed, one task per run.

By default a ``LocalCluster`` of one single-threaded worker process per core, each pinned to
its core (:mod:`hil_sim.campaign.worker_setup`), bound to 127.0.0.1 with no dashboard;
``scheduler="ADDRESS"`` uses a cluster started elsewhere (``dask scheduler`` and ``dask
worker``). Runs are independent tasks: a worker that dies
loses only the task it was running, which the scheduler gives to another worker; a task
that still cannot finish (its workers died ``distributed.scheduler.allowed-failures``
times) is recorded as an error row. Rows are stored as they arrive; Ctrl-C stops the
campaign, keeps the rows so far, and ``resume=True`` runs only the missing ones.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.campaign.controller import (
    Attach,
    ControllerLookupError,
    attach_vehicle,
    close_pump,
    load_controller,
)
from hil_sim.campaign.runs import RunSpec
from hil_sim.campaign.spec import CampaignError, CampaignSpec
from hil_sim.campaign.store import ResultStore
from hil_sim.campaign.worker import (
    aebd_version,
    evaluate,
    execute_run,
    identity_columns,
    source_hash,
)
from hil_sim.car_channels import pair_channels
from hil_sim.pairbus import PairBus


class CampaignInterruptedError(KeyboardInterrupt):
    """Ctrl-C: ``done`` of ``total`` runs are stored."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"interrupted: {done} of {total} runs stored")
        self.done = done
        self.total = total


@dataclass(frozen=True, slots=True)
class Summary:
    total: int
    ran: int  # in this invocation
    skipped: int  # already stored (resume)
    errors: int
    failed: int  # criteria or rule not met (errors included)
    wall_s: float  # from the first submission to the end (store flushed, cluster closed)
    startup_s: float  # starting the local cluster or connecting to the scheduler
    workers: int
    results: Path
    last_row_s: float = 0.0  # from the first submission to the last row stored


def preflight(spec: CampaignSpec, runs: list[RunSpec]) -> None:
    """Find the controller and validate each distinct configuration once, here, so that a
    bad key is one line before any run starts (not a thousand error rows)."""
    try:
        attach = load_controller(spec.controller)
    except ControllerLookupError as e:
        raise CampaignError(f"{spec.source}: controller: {e}") from None
    seen: set[str] = set()
    for run in runs:
        key = json.dumps(run.controller_doc, sort_keys=True)
        if key in seen:
            continue
        seen.add(key)
        try:
            _try_attach(attach, run)
        except ValueError as e:
            first = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise CampaignError(f"{spec.source}: {run.cell}: controller: {first}") from None


def _try_attach(attach: Attach, run: RunSpec) -> None:
    """Build the controller of ``run`` on throw-away buses (the ICD bus or the car's)."""
    if run.vehicle is None:
        a, b = PairBus.pair("preflight")
        try:
            attach(b, run.controller_doc)
        finally:
            a.shutdown()
            b.shutdown()
        return
    profile = load_profile(run.vehicle)
    channels, ctl_side = pair_channels(profile, ProfileCodec(profile), "preflight")
    try:
        close_pump(attach_vehicle(attach, ctl_side, run.controller_doc, run.vehicle))
    finally:
        channels.shutdown()
        for bus in ctl_side.values():
            bus.shutdown()


#: Dask configuration of the local cluster. A run is CPU-bound pure Python in a worker's task
#: thread; every periodic callback of a worker's (or of the scheduler's and nanny's, in this
#: process) event loop wakes a thread that takes the GIL or a core from it. Measured on an idle
#: 1-worker cluster (docs/campaigns.md, figures): the defaults cost 1.9 % of a core in the
#: worker and 2.7 % in this process, these 0.3 % and 0.7 %. What is slowed down is diagnostics:
#: no statistical profiler (it samples the task's stack every 10 ms, holding the GIL); the
#: event loop's latency probe ("tick", 20 ms) every 1 s; the system monitor's CPU, memory,
#: network and disk counters (500 ms) every 10 s, without disk; the memory monitor (100 ms:
#: spilling, pausing, the nanny's kill at 95 %) every 1 s, ample for runs of a few MB.
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.worker.memory.monitor-interval": "1s",
}


def local_cluster(n_workers: int, config: dict[str, Any] | None = None) -> tuple[Any, Any]:
    """(client, cluster): a ``LocalCluster`` of ``n_workers`` single-threaded worker processes
    on 127.0.0.1 with no dashboard, under ``config`` (default :data:`LOCAL_CLUSTER_CONFIG`;
    the benchmark also measures Dask's own defaults)."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG if config is None else config):
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,  # no dashboard; its HTTP server (health) on loopback only
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    return Client(cluster), cluster  # type: ignore[no-untyped-call]


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, Any, int]:
    if scheduler:
        from distributed import Client

        client = Client(scheduler, timeout="20s")  # type: ignore[no-untyped-call]
        n = len(client.scheduler_info().get("workers", {}))
        return client, None, n
    n = workers or os.cpu_count() or 1
    client, cluster = local_cluster(n)
    return client, cluster, n


def _progress(total: int, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        desc="campaign",
        disable=not sys.stderr.isatty(),
        dynamic_ncols=True,
    )


def run_campaign(
    spec: CampaignSpec,
    runs: list[RunSpec],
    out_dir: Path,
    campaign_text: str,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> Summary:
    """Run (or, with ``resume``, complete) a campaign into ``out_dir``.

    Ctrl-C at any moment (the cluster starting, runs in flight, the cluster closing) ends in
    :class:`CampaignInterruptedError` with every finished run stored, which ``resume``
    completes without running them again."""
    store = ResultStore(out_dir)
    try:
        return _run(spec, runs, store, campaign_text, scheduler, workers, resume, on_row)
    except KeyboardInterrupt:  # runs in flight (cancelled), the cluster starting or closing
        store.consolidate()
        raise CampaignInterruptedError(len(store.done_ids()), len(runs)) from None


def _run(
    spec: CampaignSpec,
    runs: list[RunSpec],
    store: ResultStore,
    campaign_text: str,
    scheduler: str | None,
    workers: int | None,
    resume: bool,
    on_row: Callable[[dict[str, Any]], None] | None,
) -> Summary:
    meta = {
        "name": spec.name,
        "source": spec.source,
        "seed": spec.seed,
        "standard": spec.standard,
        "runs": len(runs),
        "run_ids": [r.run_id for r in runs],
    }
    store.start(campaign_text, meta, resume)
    done = store.done_ids() if resume else set()
    todo = [r for r in runs if r.run_id not in done]
    preflight(spec, todo)
    errors = failed = ran = 0
    n_workers = 0
    results: Path | None = None
    t_start = time.perf_counter()
    t0 = t_last = t_start
    if todo:
        from distributed import as_completed

        from hil_sim.campaign.worker_setup import PLUGIN_NAME, WorkerSetup, local_cores

        client, cluster, n_workers = _client(scheduler, workers)
        cores = local_cores(n_workers) if cluster is not None else ()
        # Each worker, and any that restarts: pinned (local), then warmed, before its first run.
        client.register_plugin(WorkerSetup(spec.controller, cores), name=PLUGIN_NAME)
        t0 = time.perf_counter()
        bar = _progress(len(runs), len(runs) - len(todo))
        futures: dict[Any, RunSpec] = {}
        try:
            for run in todo:
                fut = client.submit(
                    execute_run,
                    run,
                    spec.controller,
                    spec.criteria,
                    spec.time_limit_s,
                    spec.keep_traces,
                    key=f"run-{run.run_id}",
                    pure=False,
                    retries=1,
                )
                futures[fut] = run
            for fut in as_completed(list(futures)):  # type: ignore[no-untyped-call]
                run = futures[fut]
                try:
                    outcome = fut.result()
                    row, png, npz = outcome.row, outcome.figure_png, outcome.trace_npz
                except Exception as e:  # e.g. KilledWorker: its workers kept dying
                    row = _lost_row(run, spec, e)
                    png = npz = None
                store.add(row, png, npz)
                t_last = time.perf_counter()
                ran += 1
                errors += row["status"] != "ok"
                failed += not row["passed"]
                if on_row is not None:
                    on_row(row)
                bar.set_postfix(failed=failed, errors=errors, refresh=False)
                bar.update(1)
        except KeyboardInterrupt:  # run_campaign stores what finished and says so
            for fut in futures:
                fut.cancel()
            raise
        finally:
            bar.close()
            results = _finish(store, client, cluster, PLUGIN_NAME, consolidate=ran == len(todo))
    if results is None:  # nothing to run (resume of a complete campaign)
        results = store.consolidate()
    return Summary(
        total=len(runs),
        ran=ran,
        skipped=len(runs) - len(todo),
        errors=errors,
        failed=failed,
        wall_s=time.perf_counter() - t0,
        startup_s=t0 - t_start,
        workers=n_workers,
        results=results,
        last_row_s=max(t_last - t0, 0.0),
    )


def _finish(
    store: ResultStore, client: Any, cluster: Any, plugin: str, consolidate: bool
) -> Path | None:
    """The rows written (and, when every run is in, ``results.parquet``) while the client
    and the cluster close in a thread: closing is mostly waiting for the workers' processes to
    leave. Returns the results file, or None when not consolidated. Ctrl-C meanwhile still
    waits for the close (a second Ctrl-C stops the wait)."""
    with ThreadPoolExecutor(1, thread_name_prefix="campaign-close") as pool:
        closed = pool.submit(_close, client, cluster, plugin)
        try:
            store.flush()
            return store.consolidate() if consolidate else None
        finally:
            closed.result()


def _close(client: Any, cluster: Any, plugin: str) -> None:
    try:
        if cluster is None:  # a cluster that outlives the campaign: not ours to keep
            _unregister(client, plugin)
        client.close()
    finally:  # the local cluster's processes go, whatever came first
        if cluster is not None:
            cluster.close()


def _unregister(client: Any, name: str) -> None:
    try:
        client.unregister_worker_plugin(name)
    except Exception as e:  # a scheduler gone: nothing left to clean
        logging.getLogger(__name__).debug("unregister %s: %s", name, e)


def _lost_row(run: RunSpec, spec: CampaignSpec, err: BaseException) -> dict[str, Any]:
    row = identity_columns(run, spec.controller)
    row.update(
        status="error",
        error=f"{type(err).__name__}: {err}",
        traceback="".join(traceback.format_exception(err)),
        aebd_version=aebd_version(),
        source_hash=source_hash(),
    )
    evaluate(run, row, spec.criteria)
    return row
