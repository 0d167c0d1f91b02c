"""TTC* of the paper's Eq. 2 from true relative motion (for reports; the controller has its own)."""

from __future__ import annotations

import math


def ttc_star_s(gap_m: float, rel_speed_mps: float, rel_accel_mps2: float) -> float:
    """First positive root of ``s + v t + a t^2 / 2 = 0``; ``math.inf`` when there is none."""
    s, v, a = gap_m, rel_speed_mps, rel_accel_mps2
    if s <= 0.0:
        return 0.0
    if abs(a) < 1e-9:
        return -s / v if v < 0.0 else math.inf
    disc = v * v - 2.0 * a * s
    if disc < 0.0:
        return math.inf
    root = (-v - math.sqrt(disc)) / a
    if a > 0.0:
        return root if v < 0.0 and root > 0.0 else math.inf
    return root
