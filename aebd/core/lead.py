"""Lead-vehicle acceleration history and its second-order extrapolation (section 2.2.1).

The lead's absolute acceleration ``a_L = ego_accel + rel_accel`` is recorded once per new
radar sample (keyed by ``lead_sample_time_s``) over a window of ``lead_history_s``. At a
replan, a least-squares polynomial in time is fitted: second order with at least three
samples spread over at least two distinct times, first order with two, a constant with one.
The polynomial is evaluated (in time measured from the plan start) and clamped by
:class:`LeadExtrapolation` to the range of accelerations *observed in the window*, intersected
with ``[lead_accel_min_mps2, lead_accel_max_mps2]``: a quadratic fitted over 0.2 s and
extrapolated over 0.5 s is dominated by onset transients (a lead whose deceleration is still
building up at 10 m/s^3 would be predicted to brake at the parameter clamp); bounded by the
observations it keeps the second-order shape inside the data's envelope and predicts a ramp in
progress to hold at its current level. See ``docs/algorithm.md`` (3.2) for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Hard cap on the number of stored samples (a 2 ms radar over 0.2 s gives 100).
MAX_LEAD_SAMPLES = 256


@dataclass(frozen=True, slots=True)
class LeadHistory:
    """Sample times (s, caller clock) and lead absolute accelerations (m/s^2), oldest first."""

    times_s: tuple[float, ...] = ()
    accels_mps2: tuple[float, ...] = ()


EMPTY_HISTORY = LeadHistory()


def add_sample(
    history: LeadHistory, time_s: float, accel_mps2: float, window_s: float
) -> LeadHistory:
    """Append one sample and drop those older than ``window_s`` before it (and over the cap)."""
    times = history.times_s
    if times and time_s <= times[-1]:
        return history  # not a new radar sample (or a clock going backwards: ignore it)
    oldest_s = time_s - window_s - 1e-9
    n = len(times)
    first = 0
    while first < n and (times[first] < oldest_s or n + 1 - first > MAX_LEAD_SAMPLES):
        first += 1
    if first:
        return LeadHistory((*times[first:], time_s), (*history.accels_mps2[first:], accel_mps2))
    return LeadHistory((*times, time_s), (*history.accels_mps2, accel_mps2))


@dataclass(frozen=True, slots=True)
class LeadExtrapolation:
    """``a_L(tau) = clamp(b0 + b1 tau + b2 tau^2)``, tau from the plan start (s)."""

    b0: float
    b1: float
    b2: float
    accel_min_mps2: float
    accel_max_mps2: float

    def accel_mps2(self, tau_s: float) -> float:
        a = self.b0 + tau_s * (self.b1 + tau_s * self.b2)
        if a < self.accel_min_mps2:
            return self.accel_min_mps2
        if a > self.accel_max_mps2:
            return self.accel_max_mps2
        return a


def _solve3(m: list[list[float]], r: list[float]) -> tuple[float, float, float] | None:
    """Gaussian elimination with partial pivoting on a 3x3 system; None if singular."""
    a = [[*row, r[i]] for i, row in enumerate(m)]
    tol = 1e-10 * max(abs(m[0][0]), abs(m[1][1]), abs(m[2][2]))
    for col in range(3):
        piv = max(range(col, 3), key=lambda i: abs(a[i][col]))
        if abs(a[piv][col]) <= tol:
            return None
        a[col], a[piv] = a[piv], a[col]
        for i in range(col + 1, 3):
            f = a[i][col] / a[col][col]
            for j in range(col, 4):
                a[i][j] -= f * a[col][j]
    x2 = a[2][3] / a[2][2]
    x1 = (a[1][3] - a[1][2] * x2) / a[1][1]
    x0 = (a[0][3] - a[0][1] * x1 - a[0][2] * x2) / a[0][0]
    return x0, x1, x2


def fit_lead(
    history: LeadHistory,
    t0_s: float,
    accel_min_mps2: float,
    accel_max_mps2: float,
    fallback_accel_mps2: float,
    bounded: bool = True,
) -> LeadExtrapolation:
    """Least-squares polynomial of the history in ``tau = t - t0_s``, clamped on evaluation.

    With no sample at all, the constant ``fallback_accel_mps2`` (the current measurement).
    With two or more, the evaluation clamp is the observed range intersected with
    ``[accel_min_mps2, accel_max_mps2]``; ``bounded=False`` is the paper's literal
    extrapolation, clamped to the parameter range only (for comparisons).
    Times are scaled by the window length for conditioning; a (near-)singular quadratic
    system falls back to the linear fit.
    """
    times = history.times_s
    accels = history.accels_mps2
    n = len(times)
    if n == 0:
        return LeadExtrapolation(fallback_accel_mps2, 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    if n == 1:
        return LeadExtrapolation(accels[0], 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    if bounded:  # bound the extrapolation by what was observed (and the parameter clamps)
        lo = max(accel_min_mps2, min(accels))
        hi = min(accel_max_mps2, max(accels))
        if hi < lo:  # observations entirely outside the parameter range
            hi = lo
        accel_min_mps2, accel_max_mps2 = lo, hi
    span_s = times[-1] - times[0]
    if span_s <= 0.0:
        mean = sum(accels) / n
        return LeadExtrapolation(mean, 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    scale = 1.0 / span_s
    s0 = float(n)
    xs = [(t - t0_s) * scale for t in times]
    x2s = [x * x for x in xs]
    s1 = sum(xs)
    s2 = sum(x2s)
    s3 = sum([x2 * x for x2, x in zip(x2s, xs, strict=True)])
    s4 = sum([x2 * x2 for x2 in x2s])
    r0 = sum(accels)
    r1 = sum([a * x for a, x in zip(accels, xs, strict=True)])
    r2 = sum([a * x2 for a, x2 in zip(accels, x2s, strict=True)])
    if n >= 3:
        sol = _solve3([[s0, s1, s2], [s1, s2, s3], [s2, s3, s4]], [r0, r1, r2])
        if sol is not None:
            b0, b1, b2 = sol
            return LeadExtrapolation(
                b0, b1 * scale, b2 * scale * scale, accel_min_mps2, accel_max_mps2
            )
    det = s0 * s2 - s1 * s1
    if abs(det) < 1e-300:
        return LeadExtrapolation(r0 / n, 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    b1 = (s0 * r1 - s1 * r0) / det
    b0 = (r0 - b1 * s1) / s0
    return LeadExtrapolation(b0, b1 * scale, 0.0, accel_min_mps2, accel_max_mps2)
