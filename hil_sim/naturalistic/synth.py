"""Synthetic car-following episodes in the naturalistic format, for tests and benches.

The real episodes (``../shared/carfollowing``) may not be copied into the repository; the
tests use these instead. A lead speed profile (piecewise constant accelerations) is followed
by an Intelligent Driver Model (IDM, Treiber et al. 2000) follower with a reaction delay,
integrated at 100 Hz and sampled at ``rate_hz``; the gap can carry seeded white noise.
Accelerations are written as the model's (not re-derived from speed).

Kinds (:data:`KINDS`): ``follow`` (motorway following, the lead's speed wandering),
``stop_and_go`` (a queue that stops and starts), ``cut_out`` (the lead brakes hard to a
stop, the follower brakes hard too: an emergency the human handles), ``opening`` (the lead
is faster but decelerating: the gap opens while TTC* with the relative acceleration falls).
"""

from __future__ import annotations

import gzip
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from hil_sim.naturalistic.episode import COLUMNS, Episode

KINDS: Final = ("follow", "stop_and_go", "cut_out", "opening")


@dataclass(frozen=True, slots=True)
class Idm:
    """IDM follower parameters (SI)."""

    desired_speed_mps: float = 33.0
    time_headway_s: float = 1.5
    min_gap_m: float = 2.0
    max_accel_mps2: float = 1.5
    comfort_decel_mps2: float = 2.0
    max_decel_mps2: float = 9.0
    reaction_s: float = 0.3


#: (duration s, lead acceleration m/s^2) segments per kind, the lead's initial speed, the
#: follower's initial gap, and the follower's IDM.
_PLANS: Final[dict[str, tuple[float, float, tuple[tuple[float, float], ...], Idm]]] = {
    "follow": (25.0, 40.0, ((20, 0.0), (8, -0.6), (15, 0.0), (8, 0.5), (29, 0.0)), Idm()),
    "stop_and_go": (
        8.0,
        12.0,
        ((5, 0.0), (8, -1.0), (6, 0.0), (10, 1.0), (10, 0.0), (5, -2.0), (8, 0.0), (8, 1.0)),
        Idm(desired_speed_mps=15.0, time_headway_s=1.2),
    ),
    "cut_out": (20.0, 35.0, ((10, 0.0), (3.3, -6.0), (10, 0.0)), Idm(reaction_s=0.5)),
    "opening": (
        22.0,
        25.0,
        ((5, 0.0), (4, 1.0), (6, -1.5), (15, 0.0)),
        Idm(desired_speed_mps=22.0, max_accel_mps2=0.3),
    ),
}


def synthesize(
    kind: str,
    seed: int = 0,
    rate_hz: float = 10.0,
    gap_noise_m: float = 0.0,
    name: str | None = None,
) -> Episode:
    """One synthetic episode of ``kind`` (ValueError for an unknown kind)."""
    if kind not in _PLANS:
        raise ValueError(f"unknown synthetic episode kind {kind!r} (kinds: {', '.join(KINDS)})")
    v_lead0, gap0, segments, idm = _PLANS[kind]
    dt = 0.01
    n = round(sum(d for d, _ in segments) / dt) + 1
    a_lead = np.empty(n)
    edges = np.cumsum([d for d, _ in segments])
    t = np.arange(n) * dt
    for i in range(n):
        k = int(np.searchsorted(edges, t[i], side="right"))
        a_lead[i] = segments[min(k, len(segments) - 1)][1]
    v_lead = np.empty(n)
    x_lead = np.empty(n)
    v_lead[0], x_lead[0] = v_lead0, gap0
    for i in range(1, n):
        v = max(v_lead[i - 1] + a_lead[i - 1] * dt, 0.0)
        a_lead[i - 1] = (v - v_lead[i - 1]) / dt
        x_lead[i] = x_lead[i - 1] + 0.5 * (v + v_lead[i - 1]) * dt
        v_lead[i] = v
    a_lead[-1] = a_lead[-2]
    v_ego = np.empty(n)
    x_ego = np.empty(n)
    a_ego = np.zeros(n)
    v_ego[0] = v_lead0
    x_ego[0] = 0.0
    delay = round(idm.reaction_s / dt)
    for i in range(n - 1):
        j = max(i - delay, 0)
        gap = x_lead[j] - x_ego[j]
        a_ego[i] = _idm_accel(idm, v_ego[j], v_ego[j] - v_lead[j], gap)
        v = max(v_ego[i] + a_ego[i] * dt, 0.0)
        a_ego[i] = (v - v_ego[i]) / dt
        x_ego[i + 1] = x_ego[i] + 0.5 * (v + v_ego[i]) * dt
        v_ego[i + 1] = v
    a_ego[-1] = a_ego[-2]
    step = max(round(1.0 / (rate_hz * dt)), 1)
    idx = np.arange(0, n, step)
    rng = np.random.default_rng(seed)
    gap = x_lead[idx] - x_ego[idx] + rng.normal(0.0, gap_noise_m, idx.size) * (gap_noise_m > 0)
    return Episode(
        name or f"synthetic_{kind}_s{seed}",
        np.round(t[idx], 6),
        np.clip(gap, 0.0, None),
        v_ego[idx],
        a_ego[idx],
        v_lead[idx],
        a_lead[idx],
    )


def _idm_accel(p: Idm, v_mps: float, closing_mps: float, gap_m: float) -> float:
    s_star = p.min_gap_m + max(
        0.0,
        v_mps * p.time_headway_s
        + v_mps * closing_mps / (2.0 * math.sqrt(p.max_accel_mps2 * p.comfort_decel_mps2)),
    )
    a = p.max_accel_mps2 * (
        1.0 - (v_mps / p.desired_speed_mps) ** 4 - (s_star / max(gap_m, 0.1)) ** 2
    )
    return max(a, -p.max_decel_mps2)


def write_episode(path: Path, ep: Episode) -> Path:
    """Write ``ep`` in the naturalistic format (gzip when ``path`` ends in ``.gz``)."""
    lines = [",".join(COLUMNS)]
    for i in range(ep.t_s.size):
        lines.append(
            f"{ep.t_s[i]:.3f},{ep.gap_m[i]:.3f},{ep.ego_speed_mps[i]:.3f},"
            f"{ep.ego_accel_mps2[i]:.3f},{ep.lead_speed_mps[i]:.3f},"
            f"{ep.lead_accel_mps2[i]:.3f},"
        )
    text = "\n".join(lines) + "\n"
    path = Path(path)
    if path.name.endswith(".gz"):
        path.write_bytes(gzip.compress(text.encode(), mtime=0))
    else:
        path.write_text(text, encoding="utf-8")
    return path


def write_set(folder: Path, kinds: tuple[str, ...] = KINDS, seed: int = 0) -> list[Path]:
    """A folder of one synthetic episode per kind (``pairs/NAME.csv.gz``)."""
    pairs = Path(folder) / "pairs"
    pairs.mkdir(parents=True, exist_ok=True)
    return [
        write_episode(pairs / f"synthetic_{k}_s{seed}.csv.gz", synthesize(k, seed)) for k in kinds
    ]
