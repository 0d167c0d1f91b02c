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
progress to hold at its current level (``braking_ramp``, the default configuration's: a
braking build-up in progress goes on for as long again, docs/algorithm.md 10.6). See
``docs/algorithm.md`` (3.2) for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

#: Hard cap on the number of stored samples (a 2 ms radar over 0.2 s gives 100).
MAX_LEAD_SAMPLES: Final = 256
#: At most this many samples enter the least-squares fit: with more, every k-th sample
#: counting back from the newest (k = ceil(n / MAX_FIT_SAMPLES)); a 2 ms radar over 0.2 s
#: then uses 25 of its 100 samples (replan time).
MAX_FIT_SAMPLES: Final = 32


@dataclass(frozen=True, slots=True, init=False)
class LeadHistory:
    """Sample times (s, caller clock) and lead absolute accelerations (m/s^2), oldest first."""

    times_s: tuple[float, ...] = ()
    accels_mps2: tuple[float, ...] = ()

    def __init__(
        self, times_s: tuple[float, ...] = (), accels_mps2: tuple[float, ...] = ()
    ) -> None:
        object.__setattr__(self, "times_s", times_s)
        object.__setattr__(self, "accels_mps2", accels_mps2)


EMPTY_HISTORY: Final = LeadHistory()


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
    # slice + concatenation: half the cost of (*times[first:], time_s) when compiled (the
    # unpacking goes through a list), which is why RUF005 is silenced here
    accels = history.accels_mps2
    if first:
        return LeadHistory(
            times[first:] + (time_s,),  # noqa: RUF005
            accels[first:] + (accel_mps2,),  # noqa: RUF005
        )
    return LeadHistory(times + (time_s,), accels + (accel_mps2,))  # noqa: RUF005


@dataclass(frozen=True, slots=True, init=False)
class LeadExtrapolation:
    """``a_L(tau) = clamp(b0 + b1 tau + b2 tau^2)``, tau from the plan start (s)."""

    b0: float
    b1: float
    b2: float
    accel_min_mps2: float
    accel_max_mps2: float

    def __init__(
        self, b0: float, b1: float, b2: float, accel_min_mps2: float, accel_max_mps2: float
    ) -> None:
        object.__setattr__(self, "b0", b0)
        object.__setattr__(self, "b1", b1)
        object.__setattr__(self, "b2", b2)
        object.__setattr__(self, "accel_min_mps2", accel_min_mps2)
        object.__setattr__(self, "accel_max_mps2", accel_max_mps2)

    def accel_mps2(self, tau_s: float) -> float:
        a = self.b0 + tau_s * (self.b1 + tau_s * self.b2)
        if a < self.accel_min_mps2:
            return self.accel_min_mps2
        if a > self.accel_max_mps2:
            return self.accel_max_mps2
        return a


def fit_lead(
    history: LeadHistory,
    t0_s: float,
    accel_min_mps2: float,
    accel_max_mps2: float,
    fallback_accel_mps2: float,
    bounded: bool = True,
    braking_ramp: bool = False,
) -> LeadExtrapolation:
    """Least-squares polynomial of the history in ``tau = t - t0_s``, clamped on evaluation.

    With no sample at all, the constant ``fallback_accel_mps2`` (the current measurement).
    With two or more, the evaluation clamp is the observed range intersected with
    ``[accel_min_mps2, accel_max_mps2]``; ``bounded=False`` is the paper's literal
    extrapolation, clamped to the parameter range only (for comparisons).
    The fit is anchored: it passes through the newest sample exactly (constrained least
    squares on the others), so a plan starts from the measured lead acceleration. Times are
    scaled by the window length for conditioning; a (near-)singular quadratic system falls
    back to the anchored line.

    ``braking_ramp``: a braking build-up still in progress at the newest sample (the
    accelerations falling, sample after sample, over the last ``d`` seconds by ``D``) is
    predicted to go on for as long again, so the bound below is ``a_n - D`` instead of the
    lowest observation (:func:`braking_ramp_drop_mps2`; docs/algorithm.md 10.6).
    """
    times = history.times_s
    accels = history.accels_mps2
    n = len(times)
    if n == 0:
        return LeadExtrapolation(fallback_accel_mps2, 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    if n == 1:
        return LeadExtrapolation(accels[0], 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    if bounded:  # bound the extrapolation by what was observed (and the parameter clamps)
        low = min(accels)
        if braking_ramp:
            low = min(low, accels[-1] - braking_ramp_drop_mps2(accels))
        lo = max(accel_min_mps2, low)
        hi = min(accel_max_mps2, max(accels))
        if hi < lo:  # observations entirely outside the parameter range
            hi = lo
        accel_min_mps2, accel_max_mps2 = lo, hi
    if n > MAX_FIT_SAMPLES:  # every k-th sample, the newest included (order is irrelevant)
        stride = -(-n // MAX_FIT_SAMPLES)
        times = times[::-stride]
        accels = accels[::-stride]
        n = len(times)
    newest = max(range(n), key=times.__getitem__)
    t_n, a_n = times[newest], accels[newest]
    span_s = max(times) - min(times)
    if span_s <= 0.0:
        return LeadExtrapolation(a_n, 0.0, 0.0, accel_min_mps2, accel_max_mps2)
    # Anchored least squares: the polynomial passes through the newest sample exactly, so the
    # plan starts from the measured lead acceleration (and hence the measured ego one), and
    # the older samples set its slope and curvature. x = (t - t_n) / span, y = a - a_n.
    scale = 1.0 / span_s
    xs = [(t - t_n) * scale for t in times]
    ys = [a - a_n for a in accels]
    s2 = sum([x * x for x in xs])
    s3 = sum([x * x * x for x in xs])
    s4 = sum([x * x * x * x for x in xs])
    r1 = sum([x * y for x, y in zip(xs, ys, strict=True)])
    r2 = sum([x * x * y for x, y in zip(xs, ys, strict=True)])
    det = s2 * s4 - s3 * s3
    if n >= 3 and abs(det) > 1e-12 * s2 * s4:
        c1 = (r1 * s4 - r2 * s3) / det
        c2 = (s2 * r2 - s3 * r1) / det
    else:
        c1, c2 = r1 / s2, 0.0
    # Shift from x (about t_n) to tau = t - t0: x = (tau + d) * scale with d = t0 - t_n.
    k1 = c1 * scale
    k2 = c2 * scale * scale
    d = t0_s - t_n
    return LeadExtrapolation(
        a_n + k1 * d + k2 * d * d, k1 + 2.0 * k2 * d, k2, accel_min_mps2, accel_max_mps2
    )


def braking_ramp_drop_mps2(accels_mps2: tuple[float, ...]) -> float:
    """How much the lead's acceleration has fallen over the run of samples that ends at the
    newest one and never rises (0: the newest sample is not below the one before it)."""
    i = len(accels_mps2) - 1
    if i < 1:
        return 0.0
    while i > 0 and accels_mps2[i - 1] >= accels_mps2[i]:
        i -= 1
    return accels_mps2[i] - accels_mps2[-1]


def predicted_lead_accel_mps2(
    history: LeadHistory, accel_now_mps2: float, accel_min_mps2: float
) -> float:
    """The lead acceleration a braking ramp in progress reaches if it goes on for as long
    again (``fit_lead``'s ``braking_ramp`` bound): the newest sample minus
    :func:`braking_ramp_drop_mps2`, not below ``accel_min_mps2``; ``accel_now_mps2`` when
    the history is empty (the filtered path keeps none)."""
    accels = history.accels_mps2
    if not accels:
        return accel_now_mps2
    a = accels[-1] - braking_ramp_drop_mps2(accels)
    return a if a > accel_min_mps2 else accel_min_mps2
