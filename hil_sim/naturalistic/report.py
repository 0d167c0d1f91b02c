"""The naturalistic campaign's HTML report: the totals, the worst events, the episodes.

``write_report(OUT)`` reads ``OUT/summary.json``, ``OUT/episodes.parquet``,
``OUT/events.parquet`` (and the closed loop's ``OUT/comfort.parquet``) and writes
``OUT/report.html`` (one self-contained page; a figure, an embedded PNG, for each of the
worst brakings; the closed loop's comfort table).
"""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Any

from hil_sim.naturalistic.events import KINDS

#: Worst first: FULL, then partial brakings, then warnings; within a kind, the human's own
#: deceleration (an unagreed event first) and the lowest true TTC.
_KIND_RANK = {"FULL": 0, "PARTIAL": 1, "FCW": 2, "FAULT": 3, "INHIBITED": 4}

EVENT_COLUMNS = (
    "episode",
    "kind",
    "t_s",
    "duration_s",
    "ttc_star_s",
    "true_ttc_s",
    "const_speed_ttc_s",
    "gap_m",
    "ego_speed_mps",
    "lead_speed_mps",
    "rel_accel_mps2",
    "human_min_accel_2s_mps2",
    "agreed",
    "opening",
    "peak_pressure_mpa",
)


def _rows(path: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq  # type: ignore[import-untyped]

    if not path.is_file():
        return []
    rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    return rows


def worst_events(events: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    def key(e: dict[str, Any]) -> tuple[int, bool, float]:
        return (_KIND_RANK.get(str(e["kind"]), 9), bool(e["agreed"]), float(e["true_ttc_s"]))

    return sorted(events, key=key)[:n]


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    return html.escape(str(v))


def _table(rows: list[dict[str, Any]], columns: tuple[str, ...] | list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(r.get(c, ''))}</td>" for c in columns) + "</tr>" for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def event_figure(event: dict[str, Any]) -> bytes:
    """A PNG of one braking event's window: gap and speeds, TTC*, brake request."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = json.loads(event["window_json"])
    fig, ax = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(w["t_s"], w["gap_m"], label="gap m")
    ax[0].plot(w["t_s"], w["ego_speed_mps"], label="ego m/s")
    ax[0].plot(w["t_s"], w["lead_speed_mps"], label="lead m/s")
    ax[0].legend(fontsize=7)
    ax[1].plot(w["t_s"], w["ttc_star_s"], label="TTC* s (aebd)")
    ax[1].plot(w["t_s"], w["ego_accel_mps2"], label="ego accel m/s2 (human)")
    ax[1].set_ylim(-8, 12)
    ax[1].legend(fontsize=7)
    ax[2].plot(w["t_s"], w["pressure_mpa"], label="brake request MPa")
    ax[2].legend(fontsize=7)
    ax[2].set_xlabel("t s")
    fig.suptitle(f"{event['episode']}: {event['kind']} at {event['t_s']} s", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return buf.getvalue()


def write_report(out_dir: Path, worst: int = 20, out: Path | None = None, figures: int = 8) -> Path:
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    episodes = _rows(out_dir / "episodes.parquet")
    events = _rows(out_dir / "events.parquet")
    rates = [
        {
            "event": k,
            "count": summary[k.lower()],
            "per hour": summary[f"{k.lower()}_per_h"],
            "per 100 km": summary[f"{k.lower()}_per_100km"],
            "human agreed": summary[f"{k.lower()}_agreed"],
            "not agreed per 100 km": summary[f"{k.lower()}_unagreed_per_100km"],
        }
        for k in KINDS
    ]
    parts = [
        "<!doctype html><meta charset='utf-8'><title>naturalistic replay</title>",
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}</style>",
        f"<h1>Naturalistic replay: {html.escape(str(summary.get('source', '')))}</h1>",
        f"<p>Profile {html.escape(str(summary.get('profile', 'icd')))}, "
        f"{html.escape(str(summary.get('loop', 'open')))} loop"
        + (f", every {summary['every']}th episode" if summary.get("every", 1) > 1 else "")
        + ".</p>",
        f"<p>{summary['episodes']} episodes ({summary['errors']} errors), "
        f"{summary['hours']:.2f} h, {summary['km']:.1f} km; brake request active "
        f"{summary['braking_s']:.1f} s = {100 * summary['braking_share']:.3f} % of the time. "
        f"Replay: {summary['cpu_s']} CPU s ({summary['x_realtime_per_cpu']}x real time per "
        f"CPU), wall {summary.get('wall_s')} s on {summary.get('workers')} workers.</p>",
        "<p>Controller configuration: <code>"
        + html.escape(json.dumps(summary.get("controller_doc", {}), sort_keys=True))
        + "</code></p>",
        "<h2>Rates</h2>",
        _table(rates, list(rates[0])),
        f"<h2>Worst {worst} events</h2>",
    ]
    worst_rows = worst_events(events, worst)
    parts.append(_table(worst_rows, EVENT_COLUMNS))
    for e in [e for e in worst_rows if e.get("window_json")][:figures]:
        data = base64.b64encode(event_figure(e)).decode()
        parts.append(
            f"<h3>{html.escape(str(e['episode']))} {e['kind']} at {e['t_s']} s</h3>"
            f"<img src='data:image/png;base64,{data}'>"
        )
    comfort = _rows(out_dir / "comfort.parquet") if (out_dir / "comfort.parquet").exists() else []
    if "comfort" in summary:
        parts.append("<h2>Closed loop against the human's own run</h2>")
        parts.append(_table([summary["comfort"]], list(summary["comfort"])))
        parts.append(_table(comfort, list(comfort[0])) if comfort else "")
    parts.append("<h2>Episodes</h2>")
    if episodes:
        parts.append(_table(episodes, list(episodes[0])))
    path = out or out_dir / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
