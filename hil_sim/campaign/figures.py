"""The report's figures (matplotlib, Agg), each returned as PNG bytes: plot code alone."""

from __future__ import annotations

import io
import itertools
import math
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _png(fig: object) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[arg-type]
    return buf.getvalue()


def _edges(values: np.ndarray, max_bins: int = 12) -> tuple[np.ndarray, list[str]]:
    """Bin edges: one bin per distinct value when there are few, else equal widths."""
    distinct = np.unique(values)
    if distinct.size <= max_bins:
        mids = (distinct[1:] + distinct[:-1]) / 2.0
        lo = distinct[0] - 0.5 if distinct.size == 1 else distinct[0] - (mids[0] - distinct[0])
        hi = distinct[-1] + 0.5 if distinct.size == 1 else distinct[-1] + (distinct[-1] - mids[-1])
        return np.concatenate([[lo], mids, [hi]]), [f"{v:g}" for v in distinct]
    edges = np.linspace(distinct[0], distinct[-1], max_bins + 1)
    return edges, [f"{(a + b) / 2:.3g}" for a, b in itertools.pairwise(edges)]


def heatmap(
    x: Sequence[float],
    y: Sequence[float],
    z: Sequence[float],
    xlabel: str,
    ylabel: str,
    title: str,
    cmap: str = "viridis",
) -> bytes | None:
    """Mean of ``z`` in each (x, y) bin, with the value written in the cell; None when no
    run has all three finite (e.g. no impact speed in a campaign without collisions, or a
    metric the runs do not have: traffic hours have no minimum gap)."""
    xs, ys, zs = (np.asarray(v, dtype=float) for v in (x, y, z))
    ok = np.isfinite(xs) & np.isfinite(ys) & np.isfinite(zs)
    xs, ys, zs = xs[ok], ys[ok], zs[ok]
    if xs.size == 0:
        return None
    xe, xl = _edges(xs)
    ye, yl = _edges(ys)
    ix = np.clip(np.searchsorted(xe, xs, side="right") - 1, 0, len(xl) - 1)
    iy = np.clip(np.searchsorted(ye, ys, side="right") - 1, 0, len(yl) - 1)
    total = np.zeros((len(yl), len(xl)))
    count = np.zeros_like(total)
    np.add.at(total, (iy, ix), zs)
    np.add.at(count, (iy, ix), 1.0)
    grid = np.where(count > 0, total / np.maximum(count, 1.0), np.nan)
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap)
    for (r, c), v in np.ndenumerate(grid):
        if math.isfinite(v):
            ax.text(c, r, f"{v:.2g}", ha="center", va="center", fontsize=7, color="white")
    ax.set_xticks(range(len(xl)), xl, rotation=45, fontsize=7)
    ax.set_yticks(range(len(yl)), yl, fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax)
    fig.tight_layout()
    return _png(fig)


def histograms(series: dict[str, Sequence[float]]) -> bytes:
    """One histogram per named series, side by side."""
    n = max(len(series), 1)
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 3.0), squeeze=False)
    for ax, (name, values) in zip(axes[0], series.items(), strict=False):
        v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
        if v.size:
            ax.hist(v, bins=min(30, max(5, v.size // 3)), color="tab:blue", alpha=0.8)
        ax.set_title(name, fontsize=9)
        ax.grid(True, lw=0.3)
    fig.tight_layout()
    return _png(fig)


def tradeoff(
    labels: Sequence[str],
    safety: Sequence[float],
    comfort: Sequence[float],
    collisions: Sequence[int],
    safety_label: str,
    comfort_label: str,
) -> bytes:
    """One point per parameter set: comfort against safety, collisions as colour."""
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    top = max([1, *collisions])
    sc = ax.scatter(
        comfort, safety, c=collisions, cmap="RdYlGn_r", vmin=0, vmax=top, s=60, edgecolors="k"
    )
    for lab, xv, yv in zip(labels, comfort, safety, strict=True):
        ax.annotate(lab, (xv, yv), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel(comfort_label)
    ax.set_ylabel(safety_label)
    ax.grid(True, lw=0.3)
    fig.colorbar(sc, ax=ax, label="collisions")
    ax.set_title("safety against comfort, one point per parameter set", fontsize=10)
    fig.tight_layout()
    return _png(fig)
