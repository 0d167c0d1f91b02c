"""The results store: ``results.parquet`` is every run once, in run order, whether it is
written from the tables the store kept in memory or read back from the parts on disk, and a
resumed campaign keeps the rows stored before it."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from hil_sim.campaign.store import ResultStore, read_rows_table

META = {"name": "t", "run_ids": ["a", "b", "c", "d"]}


def _row(run_id: str, index: int, value: float) -> dict[str, Any]:
    return {"run_id": run_id, "index": index, "min_gap_m": value, "status": "ok"}


def _store(out: Path, resume: bool) -> ResultStore:
    store = ResultStore(out, flush_every_s=1e9, flush_rows=1_000)
    store.start("name = 't'\n", META, resume)
    return store


def test_results_from_memory_equal_the_parts_read_back(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = _store(out, resume=False)
    first.add(_row("c", 2, 3.0))
    first.flush()
    first.add(_row("a", 0, 1.0))
    first.consolidate()  # written from memory: two parts of this session
    assert pq.read_table(out / "results.parquet").to_pylist() == [
        _row("a", 0, 1.0),
        _row("c", 2, 3.0),
    ]
    resumed = _store(out, resume=True)
    resumed.add(_row("d", 3, 4.0))
    resumed.add(_row("a", 0, 9.0))  # the same run again: the last row written wins
    resumed.add(_row("b", 1, 2.0))
    resumed.consolidate()  # the earlier parts from disk, this session's from memory
    table = pq.read_table(out / "results.parquet")
    assert table.to_pylist() == [
        _row("a", 0, 9.0),
        _row("b", 1, 2.0),
        _row("c", 2, 3.0),
        _row("d", 3, 4.0),
    ]
    assert table.equals(read_rows_table(out))  # what every part on disk gives


def test_a_resume_from_results_parquet_alone_keeps_its_rows(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = _store(out, resume=False)
    first.add(_row("a", 0, 1.0))
    first.consolidate()
    shutil.rmtree(out / "parts")  # e.g. a copy of results.parquet and campaign.json only
    resumed = _store(out, resume=True)
    assert resumed.done_ids() == {"a"}
    resumed.add(_row("b", 1, 2.0))
    resumed.consolidate()
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert rows == [_row("a", 0, 1.0), _row("b", 1, 2.0)]
