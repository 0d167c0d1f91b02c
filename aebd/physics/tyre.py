"""Pacejka magic-formula longitudinal tyre curve with load dependence, and its inverse.

Sign convention (paper, Eq. 6): the slip ratio ``kappa = (v - r*omega) / v`` is positive when
braking. :func:`braking_force_n` returns the force that the road exerts on the tyre against
the direction of travel (a braking force, positive for positive slip; the curve is odd, so a
driving slip gives a negative braking force, i.e. traction). A simulator that uses a
forward-positive longitudinal force takes ``Fx = -braking_force_n(kappa, Fz)``.
"""

from __future__ import annotations

import math

from aebd.core.params import TyreParams


def _coefficients(fz_n: float, tyre: TyreParams) -> tuple[float, float, float, float]:
    """(B, C, D, E) of the magic formula at vertical load ``fz_n``."""
    dfz = (fz_n - tyre.nominal_load_n) / tyre.nominal_load_n
    mu = tyre.road_friction * max(tyre.p_dx1 + tyre.p_dx2 * dfz, 0.05)
    d_n = mu * fz_n
    c = tyre.p_cx1
    k_n = fz_n * (tyre.p_kx1 + tyre.p_kx2 * dfz) * math.exp(tyre.p_kx3 * dfz)
    b = k_n / (c * d_n) if d_n > 0.0 else 0.0
    return b, c, d_n, tyre.p_ex1


def braking_force_n(slip: float, fz_n: float, tyre: TyreParams) -> float:
    """Braking force (N) of one tyre at slip ratio ``slip`` and vertical load ``fz_n``."""
    if fz_n <= 0.0:
        return 0.0
    b, c, d_n, e = _coefficients(fz_n, tyre)
    bx = b * slip
    return d_n * math.sin(c * math.atan(bx - e * (bx - math.atan(bx))))


def peak_slip(fz_n: float, tyre: TyreParams) -> float:
    """Slip ratio of the force peak: the end of the stable branch of the curve.

    Where ``C * atan(B k - E (B k - atan(B k))) = pi / 2``; solved by bisection on the
    monotonic inner function (valid for ``E <= 1``).
    """
    b, c, _, e = _coefficients(max(fz_n, 1.0), tyre)
    target = math.tan(math.pi / (2.0 * c))  # inner argument at the peak
    lo, hi = 0.0, 1.0
    def inner(k: float) -> float:
        bx = b * k
        return bx - e * (bx - math.atan(bx))
    if inner(hi) <= target:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if inner(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def slip_for_braking_force(force_n: float, fz_n: float, tyre: TyreParams) -> tuple[float, bool]:
    """Invert the curve on its stable branch: the slip in [0, peak] giving ``force_n``.

    Returns ``(slip, saturated)``; ``saturated`` is True when ``force_n`` is at or beyond the
    peak (slip is then the peak slip). A negative force (traction) is mirrored (odd curve).
    """
    if fz_n <= 0.0:
        return 0.0, True
    sign = 1.0 if force_n >= 0.0 else -1.0
    f_abs = abs(force_n)
    k_peak = peak_slip(fz_n, tyre)
    if f_abs >= braking_force_n(k_peak, fz_n, tyre):
        return sign * k_peak, True
    lo, hi = 0.0, k_peak
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if braking_force_n(mid, fz_n, tyre) < f_abs:
            lo = mid
        else:
            hi = mid
    return sign * 0.5 * (lo + hi), False
