"""What every worker of a campaign does before its first run: on the workers there when the
campaign starts, and on any worker that joins or restarts during it (a Dask worker plugin).

* Pinning, on a local cluster with no more workers than cores: worker ``i`` (LocalCluster
  names its workers 0, 1, ...) stays on core ``i``. A run as its own task cost 2.4-4.5 % more
  CPU than the same run in a loop in the same worker; with the worker pinned, 1.0-1.4 %
  (docs/campaigns.md, figures). The likely cause: between two tasks the worker thread sleeps,
  and the kernel may wake it on the other core, whose caches hold none of the run's data. A
  cluster the user started (``--scheduler``) is not pinned: its cores are not ours to assign.
* Warming: the modules, the controller plugin and the DBC are loaded, then ``gc.freeze()``:
  what is loaded now lives as long as the worker, and the collector stops walking it, in every
  collection of the runs and in the interpreter's final one (a worker with everything loaded
  took 0.15 s to exit, most of ``LocalCluster.close``; frozen: 0.02 s). On a cluster that
  outlives the campaign the engine removes the plugin at the end, which unfreezes.
"""

from __future__ import annotations

import contextlib
import gc
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from distributed.core import Status
from distributed.diagnostics.plugin import WorkerPlugin

from aebd.codec import load_database
from hil_sim.campaign.controller import load_controller
from hil_sim.pairbus import PairBus

PLUGIN_NAME = "hil_sim-campaign-setup"


def warm(controller: str) -> str:
    """Load what the runs use (returns the sources' hash), then freeze it."""
    import hil_sim.campaign.worker as w

    a, b = PairBus.pair("warm")
    try:
        load_controller(controller)(b, {})
    finally:
        a.shutdown()
        b.shutdown()
    load_database()
    w.aebd_version()
    digest = w.source_hash()
    gc.collect()
    gc.freeze()
    return digest


def core_for(worker_name: object, cpus: Sequence[int]) -> int | None:
    """The core of a local worker named ``0``, ``1``, ...; None for any other name, or with no
    cores given."""
    if not cpus:
        return None
    try:
        index = int(str(worker_name))
    except ValueError:
        return None
    return cpus[index] if 0 <= index < len(cpus) else None


def pin_process(cpu: int) -> None:
    """Every thread of this process on one core (``sched_setaffinity`` of pid 0 would move
    only the calling thread, and the task thread may exist already)."""
    for tid in os.listdir(Path("/proc/self/task")):
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            os.sched_setaffinity(int(tid), {cpu})


class WorkerSetup(WorkerPlugin):
    """Registered by the engine for the length of a campaign."""

    def __init__(self, controller: str, cpus: Sequence[int] = ()) -> None:
        self.controller = controller
        self.cpus = tuple(cpus)

    def setup(self, worker: Any) -> None:
        cpu = core_for(worker.name, self.cpus)
        if cpu is not None:
            pin_process(cpu)
        warm(self.controller)

    def teardown(self, worker: Any) -> None:
        """Removed from a worker that lives on (the end of a campaign on a cluster that
        outlives it): what was frozen can be collected again, and a later campaign freezes its
        own. A worker that is closing keeps the freeze: unfrozen, its exit took 0.17 s
        (``LocalCluster.close``), frozen 0.04 s."""
        if worker.status == Status.running:
            gc.unfreeze()


def local_cores(n_workers: int) -> tuple[int, ...]:
    """The cores local workers are pinned to: this process's, if there are enough."""
    cpus = sorted(os.sched_getaffinity(0))
    return tuple(cpus[:n_workers]) if n_workers <= len(cpus) else ()
