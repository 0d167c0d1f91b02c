"""The results store: one row per run in Parquet (pyarrow), queryable with ordinary tools.

Layout of a campaign's output directory::

    OUT/campaign.toml        the campaign file as run (with its seed: all a rerun needs)
    OUT/campaign.json        name, source, number of runs, the run ids
    OUT/parts/part-*.parquet rows as they come in (written atomically, a few seconds apart)
    OUT/results.parquet      every row once, in run order (written at the end or on Ctrl-C)
    OUT/runs/RUN_ID.png|.npz the figure and trace of runs that failed (or all, if asked)
    OUT/report.html          ``hil_sim campaign report OUT``

``--resume`` reads the parts and skips every run id already there. Queries, e.g.
``duckdb -c "select cell, min_gap_m from 'OUT/results.parquet' order by min_gap_m"`` or
``pandas.read_parquet("OUT/results.parquet")``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any


class StoreError(RuntimeError):
    """One line: why the results directory cannot be used."""


def _arrow() -> tuple[Any, Any]:
    """pyarrow and pyarrow.parquet, imported when first needed (the ``campaign`` extra)."""
    import pyarrow as pa  # type: ignore[import-untyped]
    import pyarrow.parquet as pq  # type: ignore[import-untyped]

    return pa, pq


def _concat(tables: list[Any]) -> Any:
    pa, _ = _arrow()
    return pa.concat_tables(tables, promote_options="permissive")


def read_rows_table(path: Path) -> Any:
    """The results of a directory (parts and consolidated file) or of one Parquet file,
    each run once (the last row written wins), in run order (a ``pyarrow.Table``)."""
    _, pq = _arrow()
    if path.is_file():
        return pq.read_table(path)
    files = sorted((path / "parts").glob("part-*.parquet"))
    if not files:
        final = path / "results.parquet"
        if final.is_file():
            return pq.read_table(final)
        raise StoreError(f"{path}: no campaign results (no parts/*.parquet, no results.parquet)")
    return _each_run_once(_concat([pq.read_table(f) for f in files]))


def _each_run_once(table: Any) -> Any:
    """Each run id's last row, in run order."""
    pa, _ = _arrow()
    ids = table.column("run_id").to_pylist()
    last = {rid: i for i, rid in enumerate(ids)}
    index = table.column("index").to_pylist()
    keep = sorted(last.values(), key=lambda i: index[i])
    return table.take(pa.array(keep, type=pa.int64()))


class ResultStore:
    def __init__(self, out_dir: Path, flush_every_s: float = 2.0, flush_rows: int = 200) -> None:
        self.out = out_dir
        self.parts = out_dir / "parts"
        self.runs_dir = out_dir / "runs"
        self._buf: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._flush_every_s = flush_every_s
        self._flush_rows = flush_rows
        self._n_parts = 0
        #: The tables this store wrote, kept for ``consolidate``, which reads from disk only
        #: the results that were there before (``--resume``).
        self._written: list[Any] = []
        self._before: list[Path] = []

    def has_results(self) -> bool:
        return any(self.parts.glob("part-*.parquet")) or (self.out / "results.parquet").is_file()

    def done_ids(self) -> set[str]:
        if not self.has_results():
            return set()
        return set(read_rows_table(self.out).column("run_id").to_pylist())

    def start(self, campaign_text: str, meta: dict[str, Any], resume: bool) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        self.parts.mkdir(exist_ok=True)
        meta_path = self.out / "campaign.json"
        if resume and meta_path.is_file():
            old = json.loads(meta_path.read_text(encoding="utf-8"))
            if old.get("run_ids") != meta["run_ids"]:
                raise StoreError(
                    f"{self.out}: holds the results of another campaign (or of this one "
                    "edited): use another --out"
                )
        elif not resume and self.has_results():
            raise StoreError(
                f"{self.out}: already holds campaign results: --resume to complete them, "
                "or another --out"
            )
        final = self.out / "results.parquet"
        self._before = sorted(self.parts.glob("part-*.parquet")) or (
            [final] if final.is_file() else []
        )
        (self.out / "campaign.toml").write_text(campaign_text, encoding="utf-8")
        meta_path.write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")

    def add(self, row: dict[str, Any], png: bytes | None = None, npz: bytes | None = None) -> None:
        if png is not None or npz is not None:
            self.runs_dir.mkdir(exist_ok=True)
            if png is not None:
                (self.runs_dir / f"{row['run_id']}.png").write_bytes(png)
            if npz is not None:
                (self.runs_dir / f"{row['run_id']}.npz").write_bytes(npz)
        self._buf.append(row)
        # The first row goes to disk at once (a campaign interrupted after it keeps it; the
        # tests interrupt at that point), then every flush_every_s or flush_rows rows.
        due = self._n_parts == 0 or time.monotonic() - self._last_flush >= self._flush_every_s
        if due or len(self._buf) >= self._flush_rows:
            self.flush()

    def flush(self) -> None:
        self._last_flush = time.monotonic()
        if not self._buf:
            return
        pa, pq = _arrow()
        table = pa.Table.from_pylist(self._buf)
        self._n_parts += 1
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self._n_parts:05d}.parquet"
        tmp = self.parts / f".{name}.tmp"
        pq.write_table(table, tmp)
        tmp.replace(self.parts / name)
        self._buf.clear()
        self._written.append(table)

    def consolidate(self) -> Path:
        """Write ``results.parquet``: every run once, in run order."""
        self.flush()
        final = self.out / "results.parquet"
        if not any(self.parts.glob("part-*.parquet")):
            return final
        _, pq = _arrow()
        if self._written:  # the parts from before (resume) from disk, this run's from memory
            before = [pq.read_table(f) for f in self._before]
            table = _each_run_once(_concat([*before, *self._written]))
        else:
            table = read_rows_table(self.out)
        tmp = self.out / ".results.parquet.tmp"
        pq.write_table(table, tmp)
        tmp.replace(final)
        return final
