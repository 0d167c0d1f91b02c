"""Road centre lines from a small description: straights and arcs, as dense polylines.

Pure math (no SUMO): a road is a list of pieces, each ``("straight", length_m)`` or
``("arc", radius_m, angle_deg)`` (angle positive: a left turn). :func:`polyline` walks
them from the origin heading east and returns the points (x, y) every ``step_m`` at most,
so that SUMO's piecewise-linear lanes follow an arc to well under a centimetre.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass

#: the longest chord of an arc in the polyline
STEP_M = 2.0


@dataclass(frozen=True, slots=True)
class Piece:
    """A straight (``radius_m`` 0) or an arc of ``radius_m`` turning ``angle_deg``
    (positive left); ``length_m`` is the straight's length (ignored for an arc)."""

    length_m: float = 0.0
    radius_m: float = 0.0
    angle_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.radius_m == 0.0 and not self.length_m > 0.0:
            raise ValueError(f"straight length_m = {self.length_m!r}: must be > 0")
        if self.radius_m != 0.0 and not (self.radius_m > 0.0 and self.angle_deg != 0.0):
            raise ValueError("arc: radius_m must be > 0 and angle_deg non-zero")

    @property
    def arc_length_m(self) -> float:
        if self.radius_m == 0.0:
            return self.length_m
        return self.radius_m * math.radians(abs(self.angle_deg))


def straight(length_m: float) -> Piece:
    return Piece(length_m=length_m)


def arc(radius_m: float, angle_deg: float) -> Piece:
    return Piece(radius_m=radius_m, angle_deg=angle_deg)


def polyline(
    pieces: list[Piece],
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    heading_rad: float = 0.0,
    step_m: float = STEP_M,
) -> list[tuple[float, float]]:
    """The centre line's points, from (x0, y0) heading ``heading_rad`` (0: east)."""
    x, y, h = x0_m, y0_m, heading_rad
    pts = [(x, y)]
    for p in pieces:
        if p.radius_m == 0.0:
            x += p.length_m * math.cos(h)
            y += p.length_m * math.sin(h)
            pts.append((x, y))
            continue
        turn = math.radians(p.angle_deg)
        n = max(1, math.ceil(p.arc_length_m / step_m))
        side = 1.0 if turn > 0.0 else -1.0
        cx = x - side * p.radius_m * math.sin(h)
        cy = y + side * p.radius_m * math.cos(h)
        for i in range(1, n + 1):
            hi = h + turn * i / n
            pts.append(
                (cx + side * p.radius_m * math.sin(hi), cy - side * p.radius_m * math.cos(hi))
            )
        h += turn
        x, y = pts[-1]
    return pts


def end_heading_rad(pieces: list[Piece], heading_rad: float = 0.0) -> float:
    return heading_rad + sum(math.radians(p.angle_deg) for p in pieces if p.radius_m != 0.0)


def length_m(pieces: list[Piece]) -> float:
    return sum(p.arc_length_m for p in pieces)


class LaneFrame:
    """A lane's centre line as a frame: a point's station (metres along the line from its
    first point) and lateral offset (positive left), and the point at a station. Pure math
    on SUMO's lane shapes (piecewise linear): on a curve the lanes' shapes differ in length,
    so one lane's metres are not the next lane's."""

    __slots__ = ("_cum", "_pts")

    def __init__(self, points: list[tuple[float, float]]) -> None:
        if len(points) < 2:
            raise ValueError("a lane frame needs two points at least")
        self._pts = points
        cum = [0.0]
        for (x0, y0), (x1, y1) in itertools.pairwise(points):
            cum.append(cum[-1] + math.hypot(x1 - x0, y1 - y0))
        self._cum = cum

    @property
    def length_m(self) -> float:
        return self._cum[-1]

    def point_at(self, station_m: float) -> tuple[float, float, float]:
        """(x, y, heading) at ``station_m`` (clamped to the line)."""
        cum = self._cum
        s = min(max(station_m, 0.0), cum[-1])
        k = min(max(bisect.bisect_right(cum, s) - 1, 0), len(cum) - 2)
        (x0, y0), (x1, y1) = self._pts[k], self._pts[k + 1]
        seg = max(cum[k + 1] - cum[k], 1e-12)
        f = (s - cum[k]) / seg
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0), math.atan2(y1 - y0, x1 - x0)

    def locate(
        self, x_m: float, y_m: float, near_m: float | None = None, window_m: float = 30.0
    ) -> tuple[float, float]:
        """(station, lateral offset positive left) of the line's point nearest (x, y); with
        ``near_m``, only the segments within ``window_m`` of that station are searched."""
        cum = self._cum
        lo, hi = 0, len(cum) - 2
        if near_m is not None:
            lo = max(bisect.bisect_right(cum, near_m - window_m) - 1, 0)
            hi = min(bisect.bisect_left(cum, near_m + window_m), len(cum) - 2)
        best = (math.inf, 0.0, 0.0)
        for k in range(lo, hi + 1):
            (x0, y0), (x1, y1) = self._pts[k], self._pts[k + 1]
            dx, dy = x1 - x0, y1 - y0
            seg2 = dx * dx + dy * dy
            f = (
                0.0
                if seg2 <= 0.0
                else min(max(((x_m - x0) * dx + (y_m - y0) * dy) / seg2, 0.0), 1.0)
            )
            px, py = x0 + f * dx, y0 + f * dy
            d2 = (x_m - px) ** 2 + (y_m - py) ** 2
            if d2 < best[0]:
                seg = math.sqrt(seg2)
                side = 1.0 if dx * (y_m - y0) - dy * (x_m - x0) >= 0.0 else -1.0
                best = (d2, cum[k] + f * seg, side * math.sqrt(d2))
        return best[1], best[2]
