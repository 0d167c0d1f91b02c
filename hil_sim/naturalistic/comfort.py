"""The closed loop against the human's own run: gap, speed and comfort (docs/naturalistic.md).

Per episode (:func:`comfort_row`): collision and impact speed; the smallest gap, the closed
loop's and the recording's; the largest speed loss against the recording and the gap added at
the end (a braking that cost speed costs distance); the peak deceleration and the peak jerk
(the acceleration low-passed at 10 Hz and differentiated, above 1 m/s, as
:func:`hil_sim.report.jerk_mps3` computes it for every scenario) of the closed loop (the
plant's acceleration) and of the human (the recorded acceleration on the same 2 ms grid),
over the whole episode (without its first 0.5 s, as the events) and over aebd's brakings
only (request active, plus 1 s after). For the set (:func:`comfort_totals`): the counts,
the extremes and the medians.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np

from hil_sim.naturalistic.episode import Episode
from hil_sim.naturalistic.events import SKIP_S
from hil_sim.naturalistic.loop import LoopRun
from hil_sim.report import JERK_MIN_SPEED_MPS, jerk_mps3
from hil_sim.scenario import TICK_S

#: After a braking's request ends, its jerk (the release) still counts for this long.
AFTER_BRAKING_S: Final = 1.0


def _peaks(accel: np.ndarray, speed: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """(peak |jerk|, peak deceleration) over ``mask`` (nan where empty)."""
    jerk = jerk_mps3(accel)
    m_j = mask & (speed > JERK_MIN_SPEED_MPS)
    peak_jerk = float(np.abs(jerk[m_j]).max()) if m_j.any() else math.nan
    peak_decel = float(max(-accel[mask].min(), 0.0)) if mask.any() else math.nan
    return peak_jerk, peak_decel


def _braking_mask(active: np.ndarray) -> np.ndarray:
    """Ticks of aebd's brakings and the ``AFTER_BRAKING_S`` after each."""
    n = round(AFTER_BRAKING_S / TICK_S)
    if not active.any():
        return active.copy()
    kernel = np.ones(n + 1)
    spread = np.convolve(active.astype(float), kernel)[: active.size]
    return spread > 0.0


def comfort_row(ep: Episode, loop: LoopRun) -> dict[str, Any]:
    """One episode's closed loop against its recording (see the module docstring)."""
    t = loop.run.t_s
    t_ep = ep.t_s - ep.t_s[0]
    a_h = np.interp(t, t_ep, ep.ego_accel_mps2)
    v_h = np.clip(np.interp(t, t_ep, ep.ego_speed_mps), 0.0, None)
    n = min(t.size, loop.accel_mps2.size)
    a_s, v_s = loop.accel_mps2[:n], loop.speed_mps[:n]
    a_h, v_h = a_h[:n], v_h[:n]
    everywhere = t[:n] >= SKIP_S  # the start: the plant settling onto the recording
    braking = _braking_mask(loop.run.active[:n]) & everywhere
    jerk, decel = _peaks(a_s, v_s, everywhere)
    h_jerk, h_decel = _peaks(a_h, v_h, everywhere)
    b_jerk, b_decel = _peaks(a_s, v_s, braking)
    hb_jerk, hb_decel = _peaks(a_h, v_h, braking)
    gap_end = float(loop.world.gap_m[-1]) if loop.world.gap_m.size else math.nan
    return {
        "episode": ep.name,
        "collision": loop.collision,
        "impact_speed_mps": round(loop.impact_speed_mps, 3),
        "aeb_braking_s": round(float(np.count_nonzero(loop.run.active)) * TICK_S, 3),
        "min_gap_m": round(float(loop.world.gap_m.min()), 3),
        "human_min_gap_m": round(float(ep.gap_m.min()), 3),
        "max_speed_loss_mps": round(float(np.max(v_h - v_s)), 3),
        "gap_added_at_end_m": round(gap_end - float(ep.gap_m[-1]), 3),
        "peak_jerk_mps3": round(jerk, 3),
        "human_peak_jerk_mps3": round(h_jerk, 3),
        "peak_decel_mps2": round(decel, 3),
        "human_peak_decel_mps2": round(h_decel, 3),
        "braking_peak_jerk_mps3": round(b_jerk, 3),
        "human_braking_peak_jerk_mps3": round(hb_jerk, 3),
        "braking_peak_decel_mps2": round(b_decel, 3),
        "human_braking_peak_decel_mps2": round(hb_decel, 3),
    }


def _finite(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    x = np.array([float(r[key]) for r in rows if key in r], dtype=float)
    return np.asarray(x[np.isfinite(x)])


def comfort_totals(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The set: collisions, the smallest gaps, the extremes and medians of the peaks, over
    every episode and over the episodes where aebd braked."""
    ok = [r for r in rows if "collision" in r]
    braked = [r for r in ok if r["aeb_braking_s"] > 0.0]
    out: dict[str, Any] = {
        "episodes": len(ok),
        "collisions": sum(bool(r["collision"]) for r in ok),
        "episodes_braked": len(braked),
        "aeb_braking_s": round(sum(r["aeb_braking_s"] for r in ok), 3),
    }
    for key, fn in (("min_gap_m", np.min), ("human_min_gap_m", np.min)):
        x = _finite(ok, key)
        out[key] = round(float(fn(x)), 3) if x.size else None
    x = _finite(ok, "max_speed_loss_mps")
    out["max_speed_loss_mps"] = round(float(x.max()), 3) if x.size else None
    for key in (
        "peak_jerk_mps3",
        "human_peak_jerk_mps3",
        "peak_decel_mps2",
        "human_peak_decel_mps2",
        "braking_peak_jerk_mps3",
        "human_braking_peak_jerk_mps3",
        "braking_peak_decel_mps2",
        "human_braking_peak_decel_mps2",
    ):
        x = _finite(braked if key.startswith(("braking", "human_braking")) else ok, key)
        out[f"{key}_max"] = round(float(x.max()), 3) if x.size else None
        out[f"{key}_median"] = round(float(np.median(x)), 3) if x.size else None
    return out
