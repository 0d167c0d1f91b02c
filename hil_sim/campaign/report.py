"""``hil_sim campaign report``: one self-contained HTML page (figures inlined as PNG).

Sections: the summary (runs, errors, controller, versions), the standard grid's tables next
to each rule with pass/fail colouring and the score, SUMO traffic's rates per 1,000 km and
map (:mod:`hil_sim.campaign.traffic_section`), what the simulation cannot cover, the
parameter sets side by side (safety against comfort), heat maps, distributions of peak jerk
and deceleration, the worst runs with their Fig. 11/12-style figures (stored for failed
runs; otherwise run again in process from the row, which holds everything the run needs),
the errors with their tracebacks, and the campaign file with the controller's parameters.
A small inline script marks ``<body data-figures="OK/N" data-errors="K">`` once the page has
loaded, which the browser test reads.
"""

from __future__ import annotations

import base64
import html
import json
import math
import statistics
import tomllib
from collections import defaultdict
from pathlib import Path
from typing import Any

from hil_sim.campaign import figures
from hil_sim.campaign.standards import STANDARDS
from hil_sim.campaign.store import read_rows_table
from hil_sim.campaign.traffic_section import traffic_section

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}
td,th{border:1px solid #bbb;padding:3px 7px;text-align:right}
th{background:#eee} td.l,th.l{text-align:left}
td.pass{background:#b7e4b0} td.part{background:#fbe7a1} td.fail{background:#f4a6a6}
td.err{background:#d9a0e0} img{max-width:100%;border:1px solid #ddd;margin:.3em 0}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:12px}
.note{color:#555;font-size:13px} h2{border-bottom:2px solid #ddd;margin-top:1.6em}
"""
_SCRIPT = """
window.__errors = 0;
window.addEventListener('error', function () { window.__errors += 1; }, true);
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) { ok += 1; }
  }
  document.body.setAttribute('data-figures', ok + '/' + imgs.length);
  document.body.setAttribute('data-errors', String(window.__errors));
});
"""


def _e(x: object) -> str:
    return html.escape(str(x))


def _fmt(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.3g}"
    return _e(v)


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode()
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _table(head: list[str], rows: list[list[tuple[str, str]]]) -> str:
    """``rows`` of (text, css class) cells."""
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f'<td class="{c}">{t}</td>' for t, c in r) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _cls(row: dict[str, Any]) -> str:
    if row.get("status") != "ok":
        return "err"
    if row.get("passed"):
        return "pass"
    score = row.get("score")
    return "part" if isinstance(score, float) and score > 0 else "fail"


def _param_sets(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[r.get("grid_params_json") or "{}"].append(r)
    return dict(groups)


def _short(params_json: str) -> str:
    params = json.loads(params_json)
    return (
        ", ".join(
            f"{k.split('.')[-1]}={v:.3g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
            for k, v in params.items()
        )
        or "(base)"
    )


def _partial_s(r: dict[str, Any]) -> float:
    return float(r.get("time_in_state_s__PARTIAL_RECOVERY") or 0.0) + float(
        r.get("time_in_state_s__PARTIAL_RELEASE") or 0.0
    )


def _standard_section(meta: dict[str, Any], rows: list[dict[str, Any]]) -> str:
    name = meta.get("standard")
    if not name or name not in STANDARDS:
        return ""
    std = STANDARDS[name]()
    parts = [f"<h2>{_e(std.title)}</h2>", f'<p class="note">Source: {_e(std.source)}.']
    if not std.verified:
        parts.append(
            " <b>Not every number of this grid was verified against the document</b>: "
            "each rule below names its source or says NOT verified (docs/campaigns.md)."
        )
    parts.append("</p>")
    groups = _param_sets([r for r in rows if r.get("grid")])
    scores = []
    for pj, group in groups.items():
        total, per_grid = std.score(group)
        scores.append((total, pj, group, per_grid))
    scores.sort(key=lambda s: -s[0])
    if len(groups) > 1:
        parts.append("<h3>Score per parameter set</h3>")
        body = [[(_e(_short(pj)), "l"), (f"{100 * s:.1f} %", "")] for s, pj, _, _ in scores]
        parts.append(_table(["parameters", "score"], body))
    shown = scores[:3]
    points = {c.label: c.points for c in std.cells}
    for s, pj, group, per_grid in shown:
        title = _short(pj)
        parts.append(f"<h3>Cells, {_e(title)}: score {100 * s:.1f} %</h3>")
        count: dict[str, int] = defaultdict(int)
        body = []
        for r in sorted(group, key=lambda r: int(r["index"])):
            count[str(r["grid"])] += 1
            c = _cls(r)
            body.append(
                [
                    (_e(r["cell"]), "l"),
                    (_fmt(r.get("initial_rel_speed_kph")), ""),
                    (_fmt(r.get("impact_speed_kph")), c),
                    (_fmt(r.get("speed_reduction_kph")), ""),
                    (_fmt(r.get("min_gap_m")), ""),
                    (_fmt(r.get("warning_lead_s")), ""),
                    (_fmt(r.get("score")), c),
                    (_fmt(points.get(str(r["cell"]))), ""),
                    ("pass" if r.get("rule_pass") else "FAIL", c),
                    (_e(r.get("rule") or ""), "l"),
                ]
            )
        head = [
            "cell",
            "rel. speed km/h",
            "impact km/h",
            "reduction km/h",
            "min gap m",
            "warning lead s",
            "score",
            "points",
            "verdict",
            "rule",
        ]
        parts.append(_table(head, body))
        grid_line = ", ".join(
            f"{g}: {100 * v:.1f} % of {count[g]} cells" for g, v in per_grid.items()
        )
        how = "weighted by the protocol's points per test point" if std.grid_points else "mean"
        parts.append(f'<p class="note">Per grid ({how}): {_e(grid_line)}.</p>')
    parts.append("<h3>What this simulation cannot cover</h3><ul>")
    parts += [f"<li>{_e(t)}</li>" for t in std.not_covered]
    parts.append("</ul>")
    return "\n".join(parts)


def _tradeoff_section(rows: list[dict[str, Any]]) -> str:
    groups = _param_sets([r for r in rows if r.get("status") == "ok"])
    if len(groups) < 2:
        return ""
    labels, gaps, jerks, partial, colls, body = [], [], [], [], [], []
    for pj, group in groups.items():
        n = len(group)
        col = sum(1 for r in group if r.get("collision"))
        gap = sum(float(r.get("min_gap_m") or 0.0) for r in group) / n
        jerk = sum(float(r.get("peak_jerk_mps3") or 0.0) for r in group) / n
        part = sum(_partial_s(r) for r in group) / n
        labels.append(_short(pj))
        gaps.append(gap)
        jerks.append(jerk)
        partial.append(part)
        colls.append(col)
        body.append(
            [
                (_e(_short(pj)), "l"),
                (str(n), ""),
                (str(col), "fail" if col else "pass"),
                (f"{gap:.2f}", ""),
                (f"{jerk:.2f}", ""),
                (f"{part:.2f}", ""),
            ]
        )
    head = [
        "parameters",
        "runs",
        "collisions",
        "mean min gap m",
        "mean peak jerk m/s³",
        "mean time in partial braking s",
    ]
    png = figures.tradeoff(labels, gaps, jerks, colls, "mean min gap [m]", "mean peak jerk [m/s³]")
    return (
        "<h2>Parameter sets: safety against comfort</h2>"
        + _table(head, body)
        + _img(png, "trade-off")
    )


def _mechanism_section(rows: list[dict[str, Any]]) -> str:
    """Partial braking's mechanism, not its label (issue 26): how soon it presses, what it
    built when FULL came, how much of PARTIAL_RECOVERY presses (hil_sim/report.py)."""
    entered = [
        r
        for r in rows
        if r.get("status") == "ok" and float(r.get("time_in_state_s__PARTIAL_RECOVERY") or 0) > 0
    ]
    if not entered:
        return ""
    first = [v for v in _numeric(entered, "partial_first_pressure_s") if math.isfinite(v)]
    fulls = [r for r in entered if r.get("first_full_s") is not None]
    never = sum(1 for r in fulls if r.get("partial_first_pressure_s") is None)
    at_full = [v for v in _numeric(fulls, "pressure_at_full_mpa") if math.isfinite(v)]
    share = [v for v in _numeric(entered, "partial_pressure_share") if math.isfinite(v)]

    def stats(v: list[float]) -> str:
        if not v:
            return "-"
        return f"{statistics.median(v):.3g} / {max(v):.3g}" if len(v) > 1 else f"{v[0]:.3g}"

    body = [
        [("runs with partial braking", "l"), (str(len(entered)), "")],
        [("partial start to first pressure, s (median / max)", "l"), (stats(first), "")],
        [
            ("... of those going FULL, never pressed before FULL", "l"),
            (f"{never} of {len(fulls)}", ""),
        ],
        [("brake pressure when FULL started, MPa (median / max)", "l"), (stats(at_full), "")],
        [("share of PARTIAL_RECOVERY commanding pressure (median / max)", "l"), (stats(share), "")],
    ]
    return "<h2>Partial braking: the mechanism</h2>" + _table(["figure", "value"], body)


def _numeric(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        out.append(float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan)
    return out


def _axes_for_heatmap(rows: list[dict[str, Any]]) -> list[tuple[str, str]]:
    pcols = sorted({k for r in rows for k in r if k.startswith("p_")})
    numeric = [k for k in pcols if len({v for v in _numeric(rows, k) if math.isfinite(v)}) > 1]
    numeric.sort(key=lambda k: -len(set(_numeric(rows, k))))
    if len(numeric) >= 2:
        return [(numeric[0], numeric[1])]
    return [("ego_speed_kph", "lead_decel_mps2")] if any("ego_speed_kph" in r for r in rows) else []


def _scenario_columns(rows: list[dict[str, Any]]) -> None:
    """Initial ego speed, lead speed and lead deceleration from each run's scenario."""
    for r in rows:
        try:
            doc = json.loads(r.get("scenario_json") or "{}")
        except ValueError:
            continue
        ego, lead = doc.get("ego", {}), doc.get("lead", {})
        r["ego_speed_kph"] = float(ego.get("speed_kph", float(ego.get("speed_mps", 0)) * 3.6))
        r["lead_speed_kph"] = float(lead.get("speed_kph", float(lead.get("speed_mps", 0)) * 3.6))
        segs = lead.get("segments") or [{}]
        r["lead_decel_mps2"] = float(-min(float(s.get("accel_mps2", 0.0)) for s in segs))


def _heatmap_section(rows: list[dict[str, Any]], campaign_text: str) -> str:
    from hil_sim.campaign.runs import column

    ok = [r for r in rows if r.get("status") == "ok"]
    out = []
    try:
        asked = tomllib.loads(campaign_text).get("report", {}).get("heatmaps", [])
    except (tomllib.TOMLDecodeError, AttributeError):
        asked = []
    pairs = [(column("p_", x), column("p_", y)) for x, y in asked] or _axes_for_heatmap(ok)
    for xk, yk in pairs:
        for metric, cmap in (("min_gap_m", "viridis"), ("impact_speed_kph", "magma_r")):
            png = figures.heatmap(
                _numeric(ok, xk),
                _numeric(ok, yk),
                _numeric(ok, metric),
                xk,
                yk,
                f"mean {metric} over {xk} x {yk}",
                cmap,
            )
            if png is not None:
                out.append(_img(png, f"heat map {metric}"))
    return "<h2>Heat maps</h2>" + "".join(out) if out else ""


def _num(v: object, default: float) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else default


def _worst(rows: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    ok = [r for r in rows if r.get("status") == "ok"]
    ok.sort(
        key=lambda r: (
            not r.get("collision"),
            -float(r.get("impact_speed_kph") or 0.0),
            _num(r.get("min_gap_m"), math.inf),
        )
    )
    return ok[:n]


def _rerun_figure(row: dict[str, Any]) -> bytes | None:
    """The run again, in process, from what its row holds (same bytes: deterministic); not
    for a traffic run (hours of it: its section has the map instead)."""
    from hil_sim.campaign.runs import RunSpec
    from hil_sim.campaign.worker import _figure, run_in_process

    if '"traffic"' in str(row.get("scenario_json")):
        return None
    run = RunSpec(
        index=int(row["index"]),
        run_id=str(row["run_id"]),
        grid=str(row.get("grid") or ""),
        cell=str(row["cell"]),
        cell_index=-1,
        standard=None,
        params=(),
        grid_params=(),
        seed=int(row["seed"]),
        sample=int(row.get("sample") or 0),
        scenario_doc=json.loads(row["scenario_json"]),
        controller_doc=json.loads(row["controller_json"]),
        vehicle=None if row.get("vehicle") in (None, "icd") else str(row["vehicle"]),
    )
    try:
        return _figure(run_in_process(run, str(row.get("controller") or "aebd")))
    except Exception:
        return None


def _worst_section(results: Path, rows: list[dict[str, Any]], n: int) -> str:
    worst = _worst(rows, n)
    if not worst:
        return ""
    parts = ["<h2>The worst runs</h2>"]
    for r in worst:
        stored = results / "runs" / f"{r['run_id']}.png" if results.is_dir() else None
        png = stored.read_bytes() if stored is not None and stored.is_file() else _rerun_figure(r)
        parts.append(
            f"<h3>{_e(r['cell'])} {_e(_short(r.get('params_json') or '{}'))}</h3>"
            f'<p class="note">run {_e(r["run_id"])}, seed {r["seed"]}: collision '
            f"{_fmt(r.get('collision'))}, impact {_fmt(r.get('impact_speed_kph'))} km/h, min gap "
            f"{_fmt(r.get('min_gap_m'))} m, peak jerk {_fmt(r.get('peak_jerk_mps3'))} m/s³, "
            f"partial to pressure {_fmt(r.get('partial_first_pressure_s'))} s, pressure at "
            f"FULL {_fmt(r.get('pressure_at_full_mpa'))} MPa, "
            f"brake commands SHA-256 {_e(str(r.get('brake_cmd_sha256'))[:16])}…</p>"
        )
        if png is not None:
            parts.append(_img(png, f"run {r['run_id']}"))
    return "\n".join(parts)


def _errors_section(rows: list[dict[str, Any]]) -> str:
    bad = [r for r in rows if r.get("status") != "ok"]
    if not bad:
        return ""
    parts = [f"<h2>Errors ({len(bad)})</h2>"]
    for r in bad[:50]:
        parts.append(
            f"<details><summary>{_e(r['cell'])} {_e(r['run_id'])}: {_e(r.get('error'))}"
            f"</summary><pre>{_e(r.get('traceback') or '')}</pre></details>"
        )
    return "\n".join(parts)


def render(results: Path, worst: int = 4) -> str:
    table = read_rows_table(results)
    rows: list[dict[str, Any]] = table.to_pylist()
    base = results if results.is_dir() else results.parent
    meta_path = base / "campaign.json"
    meta = json.loads(meta_path.read_text(encoding="utf-8")) if meta_path.is_file() else {}
    text_path = base / "campaign.toml"
    campaign_text = text_path.read_text(encoding="utf-8") if text_path.is_file() else ""
    _scenario_columns(rows)
    n_err = sum(1 for r in rows if r.get("status") != "ok")
    n_fail = sum(1 for r in rows if not r.get("passed"))
    first = rows[0] if rows else {}
    ctl_docs = sorted({str(r.get("controller_json")) for r in rows})
    ok = [r for r in rows if r.get("status") == "ok"]
    hist = figures.histograms(
        {
            "peak jerk [m/s³]": _numeric(ok, "peak_jerk_mps3"),
            "peak deceleration [m/s²]": _numeric(ok, "peak_decel_mps2"),
            "min gap [m]": _numeric(ok, "min_gap_m"),
        }
    )
    total = meta.get("runs", len(rows))
    body = [
        f"<h1>Campaign {_e(meta.get('name', base.name))}</h1>",
        f"<p>{len(rows)} of {total} runs stored; {n_err} errors; {n_fail} not passed; "
        f"controller {_e(first.get('controller', '-'))}, aebd {_e(first.get('aebd_version', '-'))}"
        f", sources {_e(first.get('source_hash', '-'))}; campaign seed {_e(meta.get('seed', '-'))}."
        "</p>",
        _standard_section(meta, rows),
        traffic_section(rows, _img),
        _tradeoff_section(rows),
        _mechanism_section(rows),
        _heatmap_section(rows, campaign_text),
        "<h2>Distributions</h2>" + _img(hist, "distributions"),
        _worst_section(results, rows, worst),
        _errors_section(rows),
        "<h2>Controller parameters</h2>",
        f'<p class="note">{len(ctl_docs)} distinct controller configurations; the first:</p>',
        f"<pre>{_e(json.dumps(json.loads(ctl_docs[0]), indent=1)) if ctl_docs else ''}</pre>",
        "<h2>Campaign file</h2>",
        f"<pre>{_e(campaign_text)}</pre>",
    ]
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f"<title>campaign {_e(meta.get('name', ''))}</title><style>{_CSS}</style>"
        f"<script>{_SCRIPT}</script></head><body>" + "\n".join(body) + "</body></html>\n"
    )


def write_report(results: Path, out: Path, worst: int = 4) -> Path:
    page = render(results, worst)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out
