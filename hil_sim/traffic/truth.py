"""What really happened in a traffic run, for telling prompted activations from unprompted.

Per SUMO step: the true constant-acceleration TTC of the ego's lead (the in-lane object
ahead, ground truth), the intervals during which it was under ``PROMPT_TTC_S`` (3 s: an
activation then is prompted) with aebd's braking taken out (while aebd's request is
active, the ego goes on as :class:`FreeEgo` from the request's start, the driver's
acceleration kept: the threat aebd brakes against does not vanish from the count because
aebd brakes), the
smallest TTC of the run, and the ego's pose every ``POSE_EVERY_S`` (where on the network
an activation happened: the report's map).
"""

from __future__ import annotations

import bisect
import math
from array import array
from dataclasses import dataclass, field

PROMPT_TTC_S = 3.0
#: an activation counts as prompted by a TTC under 3 s from this long before it
PROMPT_BEFORE_S = 1.0
POSE_EVERY_S = 0.1


@dataclass(frozen=True, slots=True)
class FreeEgo:
    """The ego as it was when aebd's brake request became active: time, position, speed
    and acceleration (the driver's), from which it goes on without aebd's braking."""

    t_s: float
    position_m: float
    speed_mps: float
    accel_mps2: float

    def at(self, t_s: float) -> tuple[float, float, float]:
        """(position, speed, acceleration) at ``t_s`` had aebd not braked: the
        acceleration kept, the speed never below 0."""
        dt = max(t_s - self.t_s, 0.0)
        v0, a = self.speed_mps, self.accel_mps2
        if a < 0.0 and v0 + a * dt <= 0.0:
            stop = v0 / -a
            return self.position_m + v0 * stop + 0.5 * a * stop * stop, 0.0, 0.0
        return self.position_m + v0 * dt + 0.5 * a * dt * dt, v0 + a * dt, a


def ttc_constant_accel_s(gap_m: float, closing_mps: float, closing_accel_mps2: float) -> float:
    """Time until the gap closes if the relative acceleration stays: the smallest positive
    root of ``gap - closing t - closing_accel t^2 / 2`` (inf if it never closes)."""
    if gap_m <= 0.0:
        return 0.0
    a = 0.5 * closing_accel_mps2
    b = closing_mps
    if abs(a) < 1e-9:
        return gap_m / b if b > 0.0 else math.inf
    disc = b * b + 4.0 * a * gap_m
    if disc < 0.0:
        return math.inf
    root = math.sqrt(disc)
    ts = [t for t in ((-b + root) / (2.0 * a), (-b - root) / (2.0 * a)) if t > 0.0]
    return min(ts) if ts else math.inf


@dataclass(slots=True)
class TruthLog:
    danger: list[tuple[float, float]] = field(default_factory=list)  # TTC < 3 s intervals
    min_ttc_s: float = math.inf
    pose_t_s: array[float] = field(default_factory=lambda: array("d"))
    pose_x_m: array[float] = field(default_factory=lambda: array("d"))
    pose_y_m: array[float] = field(default_factory=lambda: array("d"))
    pose_ttc_s: array[float] = field(default_factory=lambda: array("d"))  # lowest since last
    distance_m: float = 0.0
    _open_since: float | None = None
    _next_pose_s: float = 0.0
    _ttc_since_pose_s: float = math.inf

    def record(
        self,
        t_s: float,
        ttc_s: float,
        x_m: float,
        y_m: float,
        driven_m: float,
        prompt_ttc_s: float | None = None,
    ) -> None:
        """``ttc_s``: the true TTC; ``prompt_ttc_s``: the one that prompts (default the
        same): the TTC without aebd's own braking (the ego as :class:`FreeEgo`)."""
        self.min_ttc_s = min(self.min_ttc_s, ttc_s)
        self.distance_m = driven_m
        if (ttc_s if prompt_ttc_s is None else prompt_ttc_s) < PROMPT_TTC_S:
            if self._open_since is None:
                self._open_since = t_s
        elif self._open_since is not None:
            self.danger.append((self._open_since, t_s))
            self._open_since = None
        self._ttc_since_pose_s = min(self._ttc_since_pose_s, ttc_s)
        if t_s + 1e-9 >= self._next_pose_s:
            self.pose_t_s.append(t_s)
            self.pose_x_m.append(x_m)
            self.pose_y_m.append(y_m)
            self.pose_ttc_s.append(self._ttc_since_pose_s)
            self._ttc_since_pose_s = math.inf
            self._next_pose_s = t_s + POSE_EVERY_S

    def finish(self, t_s: float) -> None:
        if self._open_since is not None:
            self.danger.append((self._open_since, t_s))
            self._open_since = None

    def prompted(self, t_s: float) -> bool:
        """A TTC under 3 s at some time in [t - 1 s, t]."""
        lo = t_s - PROMPT_BEFORE_S
        for a, b in self.danger:
            if a <= t_s and b >= lo:
                return True
        return self._open_since is not None and self._open_since <= t_s

    def lowest_ttc_s(self, t_s: float) -> float:
        """The lowest true TTC in [t - 1 s, t] (at the poses' resolution, 0.1 s)."""
        lo = bisect.bisect_left(self.pose_t_s, t_s - PROMPT_BEFORE_S)
        hi = bisect.bisect_right(self.pose_t_s, t_s + POSE_EVERY_S)
        return min(self.pose_ttc_s[lo:hi], default=math.inf)

    def where(self, t_s: float) -> tuple[float, float]:
        """The ego's position at (about) ``t_s``."""
        if not self.pose_t_s:
            return (math.nan, math.nan)
        i = min(bisect.bisect_left(self.pose_t_s, t_s), len(self.pose_t_s) - 1)
        return self.pose_x_m[i], self.pose_y_m[i]
