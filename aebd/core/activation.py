"""The activation gate: may TTC* start a warning, a partial braking or a FULL braking now?

The paper's zones start on TTC* alone (Eq. 2 with the relative acceleration): below
``ttc_fcw_s`` a warning, below ``ttc_brake_s`` partial braking, below ``ttc_emerg_s`` FULL.
On real traffic (docs/naturalistic.md, docs/results.md) that fires on ordinary driving: in
stop-and-go at 3-4 m/s a gap of 5-10 m closing at 2-3 m/s is a TTC* under 2 s that a driver
resolves with 1 m/s^2, and a lead that is faster but easing off pulls TTC* under 5 s through
the relative acceleration alone while the gap still opens. What decides whether a human
needs help is not the time to collision but the deceleration that would still avoid it.

So each zone also needs the **required deceleration** (the field's threat measure, e.g.
Brännström, Coelingh & Sjöberg 2010, "Model-based threat assessment for avoiding arbitrary
vehicle collisions"): the constant ego deceleration that just avoids contact with a lead
keeping its present acceleration until it stops, evaluated after a delay during which both
keep their present motion (:func:`required_decel_mps2`); the lead's acceleration is its
predicted one for the braking zones, a braking ramp in progress going on for as long
again (the caller's, ``machine._gate``), and its present one for the warning. It is checked
where a zone is entered, never to end one:

- partial braking: ``required_decel(system_delay_s) >= partial_min_decel_mps2``;
- FULL: ``required_decel(system_delay_s) >= full_min_decel_mps2``;
- the warning, tied to the driver's reaction (not TTC* < 6 s alone):
  ``required_decel(fcw_reaction_s) >= fcw_min_decel_mps2``: what the driver would have to
  brake after a reaction time, which is what a warning is for; and the ego at least at
  ``fcw_min_speed_mps`` (just under 10 km/h): below it a contact is at most a bump at the ego's own
  speed, a warning in a creeping queue is a nuisance, and the braking zones still act.

The TTC* thresholds stay: a zone needs both. ``enabled = false`` lets every zone start on
TTC* alone, the seed's behaviour exactly. Pure: plain floats and ``math``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from aebd.physics.params import finite_fields, require

_INF: Final = math.inf


@dataclass(frozen=True, slots=True)
class ActivationParams:
    """``[activation]`` (docs/algorithm.md, "Activation"). Decelerations in m/s^2 (> 0 is
    braking), times in s."""

    #: On by default (docs/algorithm.md 11), deciding on the lead's predicted motion;
    #: ``false``: the zones start on TTC* alone (the seed's, ``profile = "paper"``).
    enabled: bool = True
    #: The lead's acceleration as predicted (a braking ramp in progress going on for as long
    #: again, docs/algorithm.md 11); false: its present acceleration (the first calibration).
    predicted_lead: bool = True
    system_delay_s: float = 0.3
    partial_min_decel_mps2: float = 2.5
    full_min_decel_mps2: float = 3.0
    fcw_reaction_s: float = 1.5
    fcw_min_decel_mps2: float = 2.5
    #: The warning needs the ego at least this fast (m/s; 9.9 km/h, just under the 10 km/h
    #: where the Euro NCAP and R152 grids start, so that every cell of theirs may warn;
    #: docs/algorithm.md 11). The braking zones have no such floor.
    fcw_min_speed_mps: float = 2.75
    #: How long TTC* and the warning's test must hold, without a break, before the warning
    #: rises (s; 0: at once). Against the short warnings of the estimated car paths
    #: (docs/naturalistic.md); braking because of TTC* warns at once, and with
    #: ``enabled = false`` (the seed's activation) it is not applied.
    fcw_confirm_s: float = 0.3

    def __post_init__(self) -> None:
        s = "activation"
        finite_fields(s, self)
        for name in ("system_delay_s", "fcw_reaction_s", "fcw_confirm_s"):
            value = getattr(self, name)
            require(s, name, value, 0.0 <= value <= 3.0, "must be in [0, 3]")
        for name in ("partial_min_decel_mps2", "full_min_decel_mps2", "fcw_min_decel_mps2"):
            value = getattr(self, name)
            require(s, name, value, 0.0 <= value <= 15.0, "must be in [0, 15]")
        v = self.fcw_min_speed_mps
        require(s, "fcw_min_speed_mps", v, 0.0 <= v <= 20.0, "must be in [0, 20]")


def required_decel_mps2(
    gap_m: float,
    ego_speed_mps: float,
    lead_speed_mps: float,
    ego_accel_mps2: float,
    lead_accel_mps2: float,
    delay_s: float,
) -> float:
    """The constant ego deceleration (m/s^2, >= 0) that avoids the lead, starting after
    ``delay_s`` of both cars keeping their accelerations (speeds never below 0); the lead
    keeps its acceleration until it stops. ``math.inf``: contact within the delay."""
    v_e, v_l, s = ego_speed_mps, lead_speed_mps, gap_m
    if delay_s > 0.0:
        t_e = _time_to_stop(v_e, ego_accel_mps2, delay_s)
        t_l = _time_to_stop(v_l, lead_accel_mps2, delay_s)
        x_e = v_e * t_e + 0.5 * ego_accel_mps2 * t_e * t_e
        x_l = v_l * t_l + 0.5 * lead_accel_mps2 * t_l * t_l
        s = s + x_l - x_e
        v_e = max(v_e + ego_accel_mps2 * t_e, 0.0)
        v_l = max(v_l + lead_accel_mps2 * t_l, 0.0)
    if s <= 0.0:
        return _INF
    if v_e <= 0.0:
        return 0.0
    v_rel = v_l - v_e
    a_l = lead_accel_mps2 if v_l > 0.0 else 0.0
    if a_l < 0.0:
        # The lead stops after v_l / -a_l: if the speeds can match before that, the
        # relative problem decides (closing speed to 0 within the gap); else the ego must
        # stop behind where the lead stops.
        t_stop = v_l / -a_l
        if v_rel < 0.0 and 2.0 * s / -v_rel <= t_stop:
            return max(v_rel * v_rel / (2.0 * s) - a_l, 0.0)
        return v_e * v_e / (2.0 * (s + v_l * v_l / (-2.0 * a_l)))
    if v_rel >= 0.0:
        return 0.0
    return max(v_rel * v_rel / (2.0 * s) - a_l, 0.0)


def _time_to_stop(v: float, a: float, horizon_s: float) -> float:
    """How long, up to ``horizon_s``, a body at speed ``v`` and acceleration ``a`` moves."""
    if a < 0.0 and v + a * horizon_s < 0.0:
        return v / -a
    return horizon_s


class Gate:
    """Which zones TTC* may start this cycle (all three when the gate is disabled)."""

    __slots__ = ("fcw", "full", "partial")

    def __init__(self, partial: bool, full: bool, fcw: bool) -> None:
        self.partial = partial
        self.full = full
        self.fcw = fcw


OPEN: Final = Gate(True, True, True)


def activation_gate(
    p: ActivationParams,
    lead_valid: bool,
    gap_m: float,
    rel_speed_mps: float,
    rel_accel_mps2: float,
    ego_speed_mps: float,
    ego_accel_mps2: float,
    own_braking: bool,
    fcw_rel_accel_mps2: float | None = None,
) -> Gate:
    """The gate for this cycle's lead (relative values lead minus ego, as TTC* uses);
    ``fcw_rel_accel_mps2``: the relative acceleration the warning decides on, if not
    ``rel_accel_mps2`` (the braking zones' may be a prediction, docs/algorithm.md 11).

    ``own_braking``: aebd is braking now, so the ego's measured deceleration is its own, not
    the driver's: the ego is projected with no deceleration (what the car would do without
    it), so that a braking is not gated off by its own effect."""
    if not p.enabled:
        return OPEN
    if not lead_valid:
        return Gate(False, False, False)
    v_l = ego_speed_mps + rel_speed_mps
    a_l = ego_accel_mps2 + rel_accel_mps2
    a_e = max(ego_accel_mps2, 0.0) if own_braking else ego_accel_mps2
    d_sys = required_decel_mps2(gap_m, ego_speed_mps, v_l, a_e, a_l, p.system_delay_s)
    a_w = a_l if fcw_rel_accel_mps2 is None else ego_accel_mps2 + fcw_rel_accel_mps2
    d_fcw = required_decel_mps2(gap_m, ego_speed_mps, v_l, a_e, a_w, p.fcw_reaction_s)
    return Gate(
        d_sys >= p.partial_min_decel_mps2,
        d_sys >= p.full_min_decel_mps2,
        d_fcw >= p.fcw_min_decel_mps2 and ego_speed_mps >= p.fcw_min_speed_mps,
    )
