"""The naturalistic campaign: one Dask task per episode, rows in Parquet, the totals.

``OUT/episodes.parquet`` one row per episode (:func:`events.summarize`, plus ``status``,
``error``, ``cpu_s``), ``OUT/events.parquet`` one row per event (:class:`events.Event`),
``OUT/summary.json`` the totals (:func:`totals`) and the run's configuration, and
``OUT/report.html`` (:mod:`hil_sim.naturalistic.report`). ``workers=0`` runs every episode in
this process, without Dask (tests, one episode). An episode that cannot be read or run is
an error row with a one-line reason, never a traceback on the console.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_sim.naturalistic.comfort import comfort_row, comfort_totals
from hil_sim.naturalistic.episode import Episode, EpisodeError, episode_files, read_episode
from hil_sim.naturalistic.events import KINDS, event_window, find_events, summarize
from hil_sim.naturalistic.loop import LoopRun, profile_name, run_loop
from hil_sim.naturalistic.shadow import ShadowError, ShadowRun, run_shadow

#: Events that get their trace window (for the report's figures): the brakings.
BRAKING_KINDS = ("PARTIAL", "FULL")


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    row: dict[str, Any]
    events: list[dict[str, Any]]
    comfort: dict[str, Any] | None = None  # the closed loop's (comfort.comfort_row)


@dataclass(frozen=True, slots=True)
class LoopSpec:
    """How an episode runs: the vehicle profile (``icd``, ``toyota``, ``kona``), open or
    closed loop, the controller plugin's name (it serves the ICD bus and the cars), the sensor
    period."""

    profile: str = "icd"
    closed: bool = False
    controller: str = "aebd"
    sensor_period_s: float = 0.01


def _run(ep: Episode, doc: Mapping[str, Any], spec: LoopSpec) -> tuple[ShadowRun, LoopRun | None]:
    """The ICD bus open loop is the shadow replay (no plant: the fast path); everything
    else runs on hil_sim's simulation (:mod:`hil_sim.naturalistic.loop`)."""
    if profile_name(spec.profile) == "icd" and not spec.closed:
        return run_shadow(ep, doc, spec.controller, spec.sensor_period_s), None
    loop = run_loop(
        ep,
        doc,
        spec.profile,
        spec.closed,
        spec.controller,
        spec.sensor_period_s,
    )
    return loop.run, loop


def run_episode(
    path: Path, controller_doc: Mapping[str, Any], spec: LoopSpec = LoopSpec()
) -> EpisodeResult:
    """One episode: its summary row, its events and (closed loop) its comfort row (never
    raises for the episode's own problems: an error row)."""
    logging.getLogger().addHandler(logging.NullHandler())
    t0 = time.process_time()
    try:
        ep = read_episode(path)
        run, loop = _run(ep, controller_doc, spec)
    except (EpisodeError, ShadowError, ValueError) as e:
        row: dict[str, Any] = {"episode": Path(path).name, "status": "error", "error": str(e)}
        return EpisodeResult(row, [])
    events = find_events(ep, run)
    row = summarize(ep, run, events)
    comfort = comfort_row(ep, loop) if loop is not None and spec.closed else None
    if comfort is not None:
        row["collision"] = comfort["collision"]
    row.update(status="ok", error="", cpu_s=round(time.process_time() - t0, 3))
    rows = [e.row() for e in events]
    for r in rows:
        if r["kind"] in BRAKING_KINDS:
            r["window_json"] = json.dumps(event_window(ep, run, float(r["t_s"])))
    return EpisodeResult(row, rows, comfort)


def totals(rows: list[dict[str, Any]], events: list[dict[str, Any]]) -> dict[str, Any]:
    """Rates of each kind per hour and per 100 km, all and not agreed by the human, the
    share of time braking, the replay's speed (driving s per CPU s)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    hours = sum(r["duration_s"] for r in ok) / 3600.0
    km = sum(r["distance_km"] for r in ok)
    cpu = sum(r.get("cpu_s", 0.0) for r in ok)
    out: dict[str, Any] = {
        "episodes": len(rows),
        "errors": len(rows) - len(ok),
        "hours": round(hours, 4),
        "km": round(km, 3),
        "braking_share": round(sum(r["braking_s"] for r in ok) / max(hours * 3600.0, 1e-9), 6),
        "braking_s": round(sum(r["braking_s"] for r in ok), 3),
        "cpu_s": round(cpu, 2),
        "x_realtime_per_cpu": round(hours * 3600.0 / cpu, 2) if cpu > 0 else None,
        "episodes_per_cpu_s": round(len(ok) / cpu, 4) if cpu > 0 else None,
    }
    for kind in KINDS:
        mine = [e for e in events if e["kind"] == kind]
        n, agreed = len(mine), sum(bool(e["agreed"]) for e in mine)
        key = kind.lower()
        out[f"{key}"] = n
        out[f"{key}_agreed"] = agreed
        out[f"{key}_unagreed"] = n - agreed
        out[f"{key}_per_h"] = round(n / hours, 3) if hours else None
        out[f"{key}_per_100km"] = round(100.0 * n / km, 3) if km else None
        out[f"{key}_unagreed_per_100km"] = round(100.0 * (n - agreed) / km, 3) if km else None
    return out


def _parquet(path: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa  # type: ignore[import-untyped]
    import pyarrow.parquet as pq  # type: ignore[import-untyped]

    if rows:
        names = list(dict.fromkeys(k for r in rows for k in r))
        table = pa.table({k: [r.get(k) for r in rows] for k in names})
    else:
        table = pa.table({"episode": pa.array([], pa.string())})
    pq.write_table(table, path)


def _largest_first(files: list[Path]) -> list[tuple[int, Path]]:
    """(index, file) with the largest files first: the longest episodes start first, so
    that the last task to finish is a short one (the set's wall time on N workers)."""

    def size(f: Path) -> int:
        try:
            return f.stat().st_size
        except OSError:
            return 0

    return sorted(enumerate(files), key=lambda x: -size(x[1]))


def run_naturalistic(
    episodes: Path,
    out_dir: Path,
    controller_doc: Mapping[str, Any],
    spec: LoopSpec = LoopSpec(),
    workers: int | None = None,
    scheduler: str | None = None,
    every: int = 1,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Every episode of ``episodes`` (``every``: every n-th in name order, a subset) as
    ``spec`` says; writes ``out_dir`` and returns the totals.
    :class:`EpisodeError` when the folder has no episodes."""
    files = episode_files(episodes)[::every]
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results: list[EpisodeResult] = []
    n_workers = 0
    if workers == 0 and scheduler is None:
        for f in files:
            results.append(run_episode(f, controller_doc, spec))
            if on_row is not None:
                on_row(results[-1].row)
    else:
        from distributed import as_completed

        from hil_sim.campaign.engine import _client

        client, cluster, n_workers = _client(scheduler, workers)
        try:
            futures = [
                client.submit(
                    run_episode,
                    f,
                    dict(controller_doc),
                    spec,
                    key=f"episode-{i}-{f.name}",
                    pure=False,
                )
                for i, f in _largest_first(files)
            ]
            for fut in as_completed(futures):  # type: ignore[no-untyped-call]
                results.append(fut.result())
                if on_row is not None:
                    on_row(results[-1].row)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    order = {f.name.removesuffix(".gz").removesuffix(".csv"): i for i, f in enumerate(files)}
    results.sort(key=lambda r: order.get(str(r.row["episode"]), len(order)))
    rows = [r.row for r in results]
    events = [e for r in results for e in r.events]
    summary = totals(rows, events)
    comfort = [r.comfort for r in results if r.comfort is not None]
    summary.update(
        wall_s=round(time.perf_counter() - t0, 2),
        workers=n_workers,
        source=str(episodes),
        every=every,
        profile=profile_name(spec.profile),
        loop="closed" if spec.closed else "open",
        controller=spec.controller,
        controller_doc=dict(controller_doc),
        sensor_period_s=spec.sensor_period_s,
    )
    if spec.closed:
        summary["comfort"] = comfort_totals(comfort)
        _parquet(out_dir / "comfort.parquet", comfort)
    _parquet(out_dir / "episodes.parquet", rows)
    _parquet(out_dir / "events.parquet", events)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary
