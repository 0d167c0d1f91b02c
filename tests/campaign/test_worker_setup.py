"""Each worker of a local cluster pinned to its own core and warmed (frozen), a worker that
restarts mid-campaign included; a cluster the user started is left unpinned, and unfrozen at
the end."""

from __future__ import annotations

import gc
import os
import time
from pathlib import Path
from typing import Any

import pytest

from hil_sim.campaign import engine
from hil_sim.campaign.worker_setup import PLUGIN_NAME, WorkerSetup, core_for, local_cores


def test_core_for_names_local_workers_only() -> None:
    assert core_for(0, (3, 5)) == 3
    assert core_for("1", (3, 5)) == 5
    assert core_for(2, (3, 5)) is None  # more workers than cores: not pinned
    assert core_for("w0", (3, 5)) is None  # a worker someone named
    assert core_for(0, ()) is None  # a cluster that is not ours


def test_local_cores_only_when_there_are_enough() -> None:
    cpus = sorted(os.sched_getaffinity(0))
    assert local_cores(1) == (cpus[0],)
    assert local_cores(len(cpus)) == tuple(cpus)
    assert local_cores(len(cpus) + 1) == ()


def test_a_closing_worker_keeps_the_freeze_a_running_one_does_not() -> None:
    """Unfrozen at its close, a worker's exit walks everything it loaded (0.17 s against
    0.04 s of ``LocalCluster.close``); removed from a worker that lives on, the plugin
    unfreezes."""
    from types import SimpleNamespace

    from distributed.core import Status

    plugin = WorkerSetup("aebd")
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        assert frozen > 0
        plugin.teardown(SimpleNamespace(status=Status.closing))
        assert gc.get_freeze_count() == frozen
        plugin.teardown(SimpleNamespace(status=Status.running))
        assert gc.get_freeze_count() == 0
    finally:
        gc.unfreeze()


def _threads_cores() -> list[list[int]]:
    """The cores each thread of this process may run on."""
    tids = sorted(os.listdir(Path("/proc/self/task")))
    return [sorted(os.sched_getaffinity(int(tid))) for tid in tids]


def _frozen() -> int:
    return gc.get_freeze_count()


def _state(client: Any) -> dict[str, tuple[list[list[int]], int, int]]:
    threads = client.run(_threads_cores)
    frozen = client.run(_frozen)
    pids = client.run(os.getpid)
    return {a: (threads[a], frozen[a], pids[a]) for a in threads}


@pytest.mark.slow
@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores")
def test_local_workers_pinned_and_warmed_and_a_restarted_one_too() -> None:
    client, cluster, n = engine._client(None, 2)
    try:
        cores = local_cores(n)
        client.register_plugin(WorkerSetup("aebd", cores), name=PLUGIN_NAME)
        state = _state(client)
        assert len(state) == 2
        pinned = sorted({c for threads, _, _ in state.values() for t in threads for c in t})
        assert pinned == list(cores)  # each worker on one core, every thread of it
        for threads, frozen, _ in state.values():
            assert len({tuple(t) for t in threads}) == 1 and len(threads[0]) == 1
            assert frozen > 1000  # the modules, the plugin, the DBC: frozen
        victim = sorted(state)[0]
        old_pid = state[victim][2]
        client.restart_workers([victim])
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            after = _state(client)
            if len(after) == 2 and old_pid not in {p for _, _, p in after.values()}:
                break
            time.sleep(0.2)
        else:
            pytest.fail("the restarted worker did not come back")
        again = sorted({c for threads, _, _ in after.values() for t in threads for c in t})
        assert again == list(cores)  # the new process took the old one's core
        assert all(frozen > 1000 for _, frozen, _ in after.values())
    finally:
        client.close()
        cluster.close()


@pytest.mark.slow
def test_a_cluster_the_user_started_is_warmed_not_pinned_and_unfrozen_at_the_end(
    tmp_path: Path,
) -> None:
    from distributed import Client

    from hil_sim.campaign.engine import run_campaign
    from hil_sim.campaign.runs import expand
    from hil_sim.campaign.spec import load_campaign
    from tests.campaign.cluster import Cluster
    from tests.campaign.conftest import TINY, write_campaign

    path = write_campaign(tmp_path, TINY)
    spec = load_campaign(str(path))
    cluster = Cluster(tmp_path, 1)
    client = Client(cluster.address, timeout="20s")
    during: list[dict[str, tuple[list[list[int]], int, int]]] = []

    def on_row(row: dict[str, Any]) -> None:
        if not during:
            during.append(_state(client))

    try:
        run_campaign(
            spec, expand(spec), tmp_path / "out", path.read_text(), cluster.address, on_row=on_row
        )
        ((threads, frozen, _),) = during[0].values()
        allowed = sorted(os.sched_getaffinity(0))
        assert all(t == allowed for t in threads)  # its cores are not ours to assign
        assert frozen > 1000  # warmed before the first run
        assert list(client.run(_frozen).values()) == [0]  # collectable again after it
        plugins = client.run_on_scheduler(_plugins)
        assert PLUGIN_NAME not in plugins
    finally:
        client.close()
        cluster.stop()


def _plugins(dask_scheduler: Any) -> list[str]:
    return list(dask_scheduler.worker_plugins)
