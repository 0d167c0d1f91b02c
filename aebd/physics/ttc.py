"""TTC* of Eq. 1-2: the first positive root of the predicted gap, shared by the controller
and the simulator's reports (a pure formula, like the tyre curve).

Relative quantities are lead minus ego. The predicted gap is
``s(t) = s0 + v t + a t^2 / 2``; TTC* is its smallest positive root, ``math.inf`` when there
is none. The root is computed in its rationalised form ``2 s0 / (-v + sqrt(v^2 - 2 a s0))``,
which equals the paper's ``(-v - sqrt(D)) / a`` for ``a != 0`` and tends continuously to
``-s0 / v`` as ``a -> 0``: there is no special case (and no jump) around ``a = 0``. For
``v > 0`` (only possible with ``a < 0``) the equivalent ``(v + sqrt(D)) / -a`` is used, which
avoids the cancellation of ``-v + sqrt(D)``.
"""

from __future__ import annotations

import math

_isfinite = math.isfinite
_sqrt = math.sqrt
_inf = math.inf


def ttc_star(gap_m: float, rel_speed_mps: float, rel_accel_mps2: float) -> float:
    """TTC* in s of Eq. 2; ``math.inf`` when no collision is predicted.

    ``gap_m <= 0`` returns 0.0 (already touching). Raises ``ValueError`` on a non-finite
    input (the state machine checks its inputs first and goes to FAULT instead).
    """
    if not (_isfinite(gap_m) and _isfinite(rel_speed_mps) and _isfinite(rel_accel_mps2)):
        raise ValueError(
            f"ttc_star needs finite inputs, got gap_m={gap_m!r}, "
            f"rel_speed_mps={rel_speed_mps!r}, rel_accel_mps2={rel_accel_mps2!r}"
        )
    return _ttc_unchecked(gap_m, rel_speed_mps, rel_accel_mps2)


def _ttc_unchecked(s0: float, v: float, a: float) -> float:
    """:func:`ttc_star` without the finiteness check (callers have checked)."""
    if s0 <= 0.0:
        return 0.0
    if a > 0.0:
        # Opening parabola: needs closing speed and a non-negative discriminant.
        if v >= 0.0:
            return _inf
        disc = v * v - 2.0 * a * s0
        if disc < 0.0:
            return _inf
        return 2.0 * s0 / (-v + _sqrt(disc))  # D == 0: the double root -v/a = -2 s0/v
    if a == 0.0:
        return -s0 / v if v < 0.0 else _inf
    # a < 0: D = v^2 + 2|a| s0 > v^2, one positive root always.
    disc = v * v - 2.0 * a * s0
    if v > 0.0:
        return (v + _sqrt(disc)) / -a
    return 2.0 * s0 / (-v + _sqrt(disc))
