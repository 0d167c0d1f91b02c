"""The HTML report's section for SUMO traffic runs: rates per 1,000 km and the map.

Rows with traffic columns (hil_sim/traffic/metrics.py) are summed per network: hours and
kilometres driven, FCW / partial braking / FULL per 1,000 km and each unprompted,
collisions, the smallest true TTC, and the injected emergencies (avoided, braked for). The
map draws the network's lanes (from its description: no SUMO needed) and where each
activation happened: FCW, partial, FULL in their colours, unprompted ones filled, prompted
ones hollow.
"""

from __future__ import annotations

import html
import json
from collections import defaultdict
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from hil_sim.campaign.figures import _png
from hil_sim.traffic.networks import layout
from hil_sim.traffic.spec import parse_traffic

KINDS = ("fcw", "partial", "full")
COLOURS = {"fcw": "tab:orange", "partial": "tab:blue", "full": "tab:red"}


def _network_of(row: dict[str, Any]) -> tuple[str, Any] | None:
    try:
        spec = parse_traffic(json.loads(row["scenario_json"]))
    except (ValueError, KeyError, TypeError):
        return None
    if spec is None:
        return None
    return repr(spec.network), spec.network


def traffic_map(network: Any, acts: list[list[Any]], title: str) -> bytes:
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    for e in layout(network).edges:
        xs = [p[0] for p in e.shape]
        ys = [p[1] for p in e.shape]
        ax.plot(xs, ys, color="0.6", lw=max(1.0, 1.5 * e.lanes), solid_capstyle="butt")
    for kind in KINDS:
        for prompted in (False, True):
            pts = [a for a in acts if a[0] == kind and bool(a[4]) == prompted]
            if not pts:
                continue
            ax.scatter(
                [a[2] for a in pts],
                [a[3] for a in pts],
                s=28,
                facecolors="none" if prompted else COLOURS[kind],
                edgecolors=COLOURS[kind],
                label=f"{kind} ({'prompted' if prompted else 'unprompted'}): {len(pts)}",
                zorder=3,
            )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    return _png(fig)


def _rate(n: float, km: float) -> str:
    return f"{1000.0 * n / km:.3g}" if km > 0 else "-"


def traffic_section(rows: list[dict[str, Any]], img: Any) -> str:
    """The section (empty without traffic rows); ``img(png, alt)`` inlines a figure."""
    ok = [r for r in rows if r.get("status") == "ok" and r.get("traffic_distance_km") is not None]
    if not ok:
        return ""
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    nets: dict[str, Any] = {}
    for r in ok:
        found = _network_of(r)
        if found is not None:
            groups[found[0]].append(r)
            nets[found[0]] = found[1]
    head = (
        "<tr><th class='l'>network</th><th>runs</th><th>hours</th><th>km</th>"
        + "".join(f"<th>{k} /1000 km</th><th>{k} unprompted /1000 km</th>" for k in KINDS)
        + "<th>collisions</th><th>min true TTC [s]</th><th>emergencies avoided</th>"
        "<th>braked for</th></tr>"
    )
    body = []
    figs = []
    for key, rs in groups.items():
        net = nets[key]
        km = sum(float(r["traffic_distance_km"]) for r in rs)
        hours = sum(float(r.get("traffic_hours") or 0.0) for r in rs)
        cells = [
            f"<td class='l'>{html.escape(net.kind)} R {net.radius_m:g} m, {net.lanes} lanes</td>",
            f"<td>{len(rs)}</td><td>{hours:.2f}</td><td>{km:.0f}</td>",
        ]
        for k in KINDS:
            n = sum(int(r.get(f"n_{k}") or 0) for r in rs)
            u = sum(int(r.get(f"n_{k}_unprompted") or 0) for r in rs)
            cells.append(f"<td>{_rate(n, km)}</td><td>{_rate(u, km)}</td>")
        ttcs = [float(r["min_ttc_true_s"]) for r in rs if r.get("min_ttc_true_s") is not None]
        em = sum(int(r.get("emergencies") or 0) for r in rs)
        cells.append(f"<td>{sum(1 for r in rs if r.get('collision'))}</td>")
        cells.append(f"<td>{min(ttcs):.2f}</td>" if ttcs else "<td>-</td>")
        cells.append(
            f"<td>{sum(int(r.get('emergencies_avoided') or 0) for r in rs)} of {em}</td>"
            f"<td>{sum(int(r.get('emergencies_braked') or 0) for r in rs)}</td>"
        )
        body.append("<tr>" + "".join(cells) + "</tr>")
        acts = [a for r in rs for a in json.loads(r.get("activations_json") or "[]")]
        figs.append(
            img(
                traffic_map(net, acts, f"where the activations happened: {net.kind}"),
                f"map {net.kind}",
            )
        )
    return (
        "<h2>Traffic</h2>"
        '<p class="note">SUMO traffic runs; "unprompted": no object in the ego\'s lane with a '
        "true constant-acceleration TTC under 3 s in the second before the activation.</p>"
        f"<table>{head}{''.join(body)}</table>" + "".join(figs)
    )
