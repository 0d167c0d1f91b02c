"""Planned ego motion over a recovery window: Eq. 2 as a linear ODE in the gap.

TTC(t) must stay a root of the predicted gap at every t of the plan:
``s + s' TTC + s'' TTC^2 / 2 = 0``, i.e. ``s'' = -2 (s' TTC + s) / TTC^2`` with
``s(t0) = gap`` and ``s'(t0) = rel_speed`` (relative = lead minus ego). The gap trajectory
depends only on the TTC profile and the initial relative state; the lead extrapolation then
turns it into ego motion: ``v_E = v_L - s'``, ``a_E = a_L - s''``.

The loop solver is fixed-step classic RK4 (``steps`` steps; the TTC cubic is evaluated
exactly at the stage times). The lead speed is integrated on the same grid with Simpson's
rule on each step (exact for the unclamped quadratic acceleration) and held at 0 once the
lead has stopped (its acceleration is then 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from aebd.core.lead import LeadExtrapolation
from aebd.core.profiles import Cubic


@dataclass(frozen=True, slots=True, init=False)
class EgoPlan:
    """The plan on its grid ``tau_s[0] = 0 .. tau_s[-1] = T`` (all tuples of equal length)."""

    tau_s: tuple[float, ...]
    gap_m: tuple[float, ...]
    rel_speed_mps: tuple[float, ...]
    rel_accel_mps2: tuple[float, ...]
    lead_speed_mps: tuple[float, ...]
    lead_accel_mps2: tuple[float, ...]
    ego_speed_mps: tuple[float, ...]
    ego_accel_mps2: tuple[float, ...]

    def __init__(
        self,
        tau_s: tuple[float, ...],
        gap_m: tuple[float, ...],
        rel_speed_mps: tuple[float, ...],
        rel_accel_mps2: tuple[float, ...],
        lead_speed_mps: tuple[float, ...],
        lead_accel_mps2: tuple[float, ...],
        ego_speed_mps: tuple[float, ...],
        ego_accel_mps2: tuple[float, ...],
    ) -> None:
        object.__setattr__(self, "tau_s", tau_s)
        object.__setattr__(self, "gap_m", gap_m)
        object.__setattr__(self, "rel_speed_mps", rel_speed_mps)
        object.__setattr__(self, "rel_accel_mps2", rel_accel_mps2)
        object.__setattr__(self, "lead_speed_mps", lead_speed_mps)
        object.__setattr__(self, "lead_accel_mps2", lead_accel_mps2)
        object.__setattr__(self, "ego_speed_mps", ego_speed_mps)
        object.__setattr__(self, "ego_accel_mps2", ego_accel_mps2)


#: Relative deceleration used where the TTC profile is unreachable, as a multiple of the
#: no-collision boundary s'^2 / (2 s). At 2, s'' = s'^2 / s makes the closing speed
#: proportional to the gap (s' = v0 s / s0): the gap decays but never reaches zero.
NO_COLLISION_MARGIN: Final = 2.0


def gap_accel_mps2(gap_m: float, rel_speed_mps: float, ttc_s: float) -> float:
    """Right-hand side of the gap ODE: ``s'' = -2 (s' TTC + s) / TTC^2`` on the first-root branch.

    While closing (``s' < 0``) with ``s'' > 0``, the smallest root of Eq. 1 lies in
    ``[s/|s'|, 2 s/|s'|]``: a profile value ``TTC > 2 s / |s'|`` is not reachable as TTC*, and
    the plain ODE then makes TTC(t) the *larger* root, a motion that needs less braking while
    the real TTC* keeps falling. There the plan asks instead for the relative acceleration that
    stops the closing before contact, ``NO_COLLISION_MARGIN * s'^2 / (2 s)`` (TTC* = infinity,
    which is above ttc_brake). At the boundary the plain ODE equals ``s'^2 / (2 s)``.
    """
    if rel_speed_mps < 0.0 and gap_m > 0.0 and -rel_speed_mps * ttc_s > 2.0 * gap_m:
        return NO_COLLISION_MARGIN * rel_speed_mps * rel_speed_mps / (2.0 * gap_m)
    return -2.0 * (rel_speed_mps * ttc_s + gap_m) / (ttc_s * ttc_s)


def plan_ego(
    ttc: Cubic,
    gap_m: float,
    rel_speed_mps: float,
    lead_speed_mps: float,
    lead: LeadExtrapolation,
    steps: int,
) -> EgoPlan:
    """Integrate the gap ODE over ``[0, ttc.duration_s]`` with ``steps`` RK4 steps.

    The TTC profile must be positive on the window (the caller's slope clamp guarantees
    it, see ``docs/algorithm.md``).
    """
    h = ttc.duration_s / steps
    c0, c1, c2, c3 = ttc.c0, ttc.c1, ttc.c2, ttc.c3
    b0, b1, b2 = lead.b0, lead.b1, lead.b2
    a_lo, a_hi = lead.accel_min_mps2, lead.accel_max_mps2

    s = gap_m
    v = rel_speed_mps
    vl = lead_speed_mps if lead_speed_mps > 0.0 else 0.0
    ttc_0 = c0
    al_0 = a_lo if b0 < a_lo else (a_hi if b0 > a_hi else b0)
    acc = gap_accel_mps2(s, v, ttc_0)
    if vl == 0.0 and al_0 < 0.0:
        al_0 = 0.0
    gaps = [s]
    rels = [v]
    racc = [acc]
    vls = [vl]
    als = [al_0]
    al_prev = a_lo if b0 < a_lo else (a_hi if b0 > a_hi else b0)
    half_h = 0.5 * h
    h6 = h / 6.0
    for k in range(steps):
        tm = k * h + half_h
        t1 = (k + 1) * h
        y_m = c0 + tm * (c1 + tm * (c2 + tm * c3))
        y_1 = c0 + t1 * (c1 + t1 * (c2 + t1 * c3))
        # Stage 1 reuses the acceleration computed at the previous grid point.
        s2 = s + half_h * v
        v2 = v + half_h * acc
        k2v = gap_accel_mps2(s2, v2, y_m)
        s3 = s + half_h * v2
        v3 = v + half_h * k2v
        k3v = gap_accel_mps2(s3, v3, y_m)
        s4 = s + h * v3
        v4 = v + h * k3v
        k4v = gap_accel_mps2(s4, v4, y_1)
        s += h6 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v += h6 * (acc + 2.0 * k2v + 2.0 * k3v + k4v)
        acc = gap_accel_mps2(s, v, y_1)
        al_m = b0 + tm * (b1 + tm * b2)
        al_m = a_lo if al_m < a_lo else (a_hi if al_m > a_hi else al_m)
        al_1 = b0 + t1 * (b1 + t1 * b2)
        al_1 = a_lo if al_1 < a_lo else (a_hi if al_1 > a_hi else al_1)
        vl += h6 * (al_prev + 4.0 * al_m + al_1)
        if vl < 0.0:  # a stopped lead stands (and may start again with a_L > 0)
            vl = 0.0
        al_prev = al_1
        gaps.append(s)
        rels.append(v)
        racc.append(acc)
        vls.append(vl)
        als.append(0.0 if (vl == 0.0 and al_1 < 0.0) else al_1)
    return EgoPlan(
        tuple([k * h for k in range(steps + 1)]),
        tuple(gaps),
        tuple(rels),
        tuple(racc),
        tuple(vls),
        tuple(als),
        tuple([a - b for a, b in zip(vls, rels, strict=True)]),
        tuple([a - b for a, b in zip(als, racc, strict=True)]),
    )
