"""The end of a campaign (``engine._finish``): the client and the cluster close in a thread
while the rows are written, and every path still closes them. Fakes, no Dask."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest

from hil_sim.campaign import engine

WAIT_S = 5.0


class Store:
    """Writes only once the close has begun, as the real flush overlaps it: a close that came
    after the flush would leave ``saw_close`` False (after a 5 s wait)."""

    def __init__(self, closing: threading.Event, fail: bool = False) -> None:
        self.closing = closing
        self.fail = fail
        self.saw_close = False
        self.calls: list[str] = []

    def flush(self) -> None:
        self.calls.append("flush")
        self.saw_close = self.closing.wait(WAIT_S)
        if self.fail:
            raise OSError("disk full")

    def consolidate(self) -> Path:
        self.calls.append("consolidate")
        return Path("results.parquet")


class Client:
    def __init__(self, closing: threading.Event, fail: bool = False) -> None:
        self.closing = closing
        self.fail = fail
        self.calls: list[str] = []

    def close(self) -> None:
        self.calls.append("close")
        self.closing.set()
        if self.fail:
            raise RuntimeError("scheduler gone")

    def unregister_worker_plugin(self, name: str) -> None:
        self.calls.append(f"unregister {name}")


class Cluster:
    def __init__(self) -> None:
        self.closed_in: str | None = None

    def close(self) -> None:
        self.closed_in = threading.current_thread().name


def _parts(**kw: Any) -> tuple[Store, Client, Cluster]:
    closing = threading.Event()
    return (
        Store(closing, kw.get("store_fails", False)),
        Client(closing, kw.get("client_fails", False)),
        Cluster(),
    )


def test_the_close_overlaps_the_flush_and_the_results_are_consolidated() -> None:
    store, client, cluster = _parts()
    results = engine._finish(store, client, cluster, "p", consolidate=True)  # type: ignore[arg-type]
    assert results == Path("results.parquet")
    assert store.saw_close  # the close had begun while the flush ran
    assert store.calls == ["flush", "consolidate"]
    assert client.calls == ["close"]  # a local cluster: no plugin to remove
    assert cluster.closed_in is not None and cluster.closed_in.startswith("campaign-close")


def test_an_interrupted_campaign_is_flushed_not_consolidated() -> None:
    store, client, cluster = _parts()
    assert engine._finish(store, client, cluster, "p", consolidate=False) is None  # type: ignore[arg-type]
    assert store.calls == ["flush"]
    assert cluster.closed_in is not None


def test_a_failed_flush_still_closes_the_cluster_and_is_raised() -> None:
    store, client, cluster = _parts(store_fails=True)
    with pytest.raises(OSError, match="disk full"):
        engine._finish(store, client, cluster, "p", consolidate=True)  # type: ignore[arg-type]
    assert client.calls == ["close"] and cluster.closed_in is not None
    assert store.calls == ["flush"]


def test_a_failed_client_close_still_closes_the_local_cluster_and_is_raised() -> None:
    store, client, cluster = _parts(client_fails=True)
    with pytest.raises(RuntimeError, match="scheduler gone"):
        engine._finish(store, client, cluster, "p", consolidate=True)  # type: ignore[arg-type]
    assert cluster.closed_in is not None
    assert store.calls == ["flush", "consolidate"]  # the rows are written whatever the close did


def test_a_cluster_that_outlives_the_campaign_loses_the_plugin_and_is_not_closed() -> None:
    store, client, _ = _parts()
    engine._finish(store, client, None, "hil_sim-setup", consolidate=True)  # type: ignore[arg-type]
    assert client.calls == ["unregister hil_sim-setup", "close"]
