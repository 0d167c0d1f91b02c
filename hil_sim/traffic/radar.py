"""The track radar in SUMO traffic: every object in its field of view, in its coordinates.

Per scan the objects are the vehicles near the ego (their nearest face: a car ahead by its
rear bumper, an oncoming one by its front; in view when any of that face is, reported at
its centre), the parked vehicles beside the road, and the
roadside posts of the clutter model, placed along the real edges of the road (so that on a
curve a post can stand dead ahead of the radar). Each is turned into the radar's own
coordinates: range along the ego's heading from its front bumper, lateral offset (positive
left), and relative speed along the radar's axis. What is within ``max_range_m`` and the
field of view (``fov_half_deg`` either side) goes to the slot model of
:class:`~hil_sim.sensors.tracks.TrackRadar` (new, lost and swapped tracks, duplicates,
noise, quantisation, dropouts: the RAV4 excerpt's figures).

Posts are drawn once per post from the radar's seed (tracked or not, from which range, for
how long), as in the straight-road model.
"""

from __future__ import annotations

import bisect
import itertools
import math
import random
from collections.abc import Callable
from dataclasses import dataclass

from hil_sim.sensors.radar import LeadTruth
from hil_sim.sensors.tracks import (
    EgoTruth,
    RadarObject,
    TrackRadar,
    TrackRadarParams,
    TrackReport,
)
from hil_sim.traffic.world import Other, Pose

FOV_HALF_DEG = 25.0


@dataclass(frozen=True, slots=True)
class Post:
    """A roadside post: where (world), where along the ego's route, and its draws."""

    x_m: float
    y_m: float
    s_m: float
    tracked: bool
    detect_m: float
    life_s: float


def posts_along(
    line: list[tuple[float, float]],
    side: float,
    offset_m: float,
    params: TrackRadarParams,
    first_index: int,
) -> list[Post]:
    """One post in every ``clutter_spacing_m`` of a polyline (at a random place in it),
    ``offset_m`` and up to 0.6 m more beside it (``side`` +1 left, -1 right); ``s_m``
    along the line from its start."""
    p = params
    cum = [0.0]
    for a, b in itertools.pairwise(line):
        cum.append(cum[-1] + math.dist(a, b))
    out: list[Post] = []
    for m in range(math.floor(cum[-1] / p.clutter_spacing_m)):
        r = random.Random(p.seed * 1_000_003 + first_index + m)
        at = (m + r.random()) * p.clutter_spacing_m
        k = min(max(bisect.bisect_right(cum, at) - 1, 0), len(line) - 2)
        (x0, y0), (x1, y1) = line[k], line[k + 1]
        seg = max(cum[k + 1] - cum[k], 1e-9)
        ux, uy = (x1 - x0) / seg, (y1 - y0) / seg
        d = at - cum[k]
        lat = offset_m + r.uniform(0.0, 0.6)
        out.append(
            Post(
                x0 + ux * d - uy * side * lat,
                y0 + uy * d + ux * side * lat,
                at,
                r.random() < p.clutter_tracked_prob,
                r.uniform(*p.clutter_detect_m),
                r.expovariate(1.0 / p.clutter_life_s),
            )
        )
    return out


def to_radar(ego: Pose, x_m: float, y_m: float) -> tuple[float, float]:
    """(range along the ego's heading, lateral positive left) of a world point."""
    c, s = math.cos(ego.heading_rad), math.sin(ego.heading_rad)
    dx, dy = x_m - ego.x_m, y_m - ego.y_m
    return dx * c + dy * s, -dx * s + dy * c


def nearest_face(ego: Pose, o: Other) -> tuple[float, float]:
    """The nearer of the other's two bumpers' centres, in radar coordinates."""
    front = to_radar(ego, o.pose.x_m, o.pose.y_m)
    rx = o.pose.x_m - o.length_m * math.cos(o.pose.heading_rad)
    ry = o.pose.y_m - o.length_m * math.sin(o.pose.heading_rad)
    rear = to_radar(ego, rx, ry)
    return front if front[0] < rear[0] else rear


def face_point_nearest_boresight(
    ego: Pose, o: Other, face: tuple[float, float]
) -> tuple[float, float]:
    """The point of the other's facing bumper (centre ``face``, the vehicle's width across
    its heading) with the least lateral offset, in radar coordinates: the face's centre moved
    toward the boresight by up to half the width (to it, where the face spans it). What the
    field of view is tested on: a real radar sees a car whose near corner is in view."""
    long_m, lat_m = face
    rel = o.pose.heading_rad - ego.heading_rad
    # half the face, from its centre to its left corner (radar coordinates)
    hx, hy = -0.5 * o.width_m * math.sin(rel), 0.5 * o.width_m * math.cos(rel)
    if abs(hy) < 1e-9:
        return face
    t = min(max(-lat_m / hy, -1.0), 1.0)
    return long_m + t * hx, lat_m + t * hy


class TrafficTrackRadar:
    """Same interface as :class:`TrackRadar` (``measure``, ``scans``), objects from the
    world: ``scene()`` gives (ego pose, ego speed, ego's route position, others, parked)."""

    def __init__(
        self,
        params: TrackRadarParams,
        tick_s: float,
        scene: Callable[[], tuple[Pose, float, float, list[Other], list[Pose]]],
        posts: list[Post],
        ring_m: float = 0.0,
        fov_half_deg: float = FOV_HALF_DEG,
    ) -> None:
        self.params = params
        self.slots = TrackRadar(params, tick_s)
        self.period_ticks = self.slots.period_ticks
        self._scene = scene
        self._posts = sorted(posts, key=lambda q: q.s_m)
        self._post_s = [q.s_m for q in self._posts]
        self._ring_m = ring_m
        self._tan_fov = math.tan(math.radians(fov_half_deg))
        self._rng = random.Random(f"{params.seed}:traffic")

    @property
    def scans(self) -> int:
        return self.slots.scans

    def measure(self, tick: int, lead: LeadTruth, ego: EgoTruth) -> list[TrackReport | None] | None:
        """The scan due at ``tick`` (``lead`` and ``ego`` are the straight road's: unused)."""
        if tick % self.period_ticks:
            return None
        return self.slots.scan(self.objects())

    def _in_view(self, long_m: float, lat_m: float) -> bool:
        p = self.params
        return p.min_range_m <= long_m <= p.max_range_m and abs(lat_m) <= long_m * self._tan_fov

    def objects(self) -> list[RadarObject]:
        pose, v_ego, s_ego, others, parked = self._scene()
        p = self.params
        out: list[RadarObject] = []
        for o in others:
            face = nearest_face(pose, o)
            long_m, lat_m = face
            if not self._in_view(*face_point_nearest_boresight(pose, o, face)):
                continue
            along = o.speed_mps * math.cos(o.pose.heading_rad - pose.heading_rad)
            obj = RadarObject(o.vehicle_id, long_m, lat_m, along - v_ego, True)
            out.append(obj)
            if random.Random(f"{p.seed}:{o.vehicle_id}").random() < p.duplicate_prob:
                out.append(
                    RadarObject(f"{o.vehicle_id}#2", long_m + 0.3, lat_m + 0.2, along - v_ego, True)
                )
        for i, q in enumerate(parked):
            long_m, lat_m = to_radar(pose, q.x_m, q.y_m)
            if self._in_view(long_m, lat_m):
                out.append(RadarObject(f"parked{i}", long_m, lat_m, -v_ego, False))
        out.extend(self._posts_seen(pose, v_ego, s_ego))
        return out

    def _posts_seen(self, pose: Pose, v_ego: float, s_ego: float) -> list[RadarObject]:
        p = self.params
        out: list[RadarObject] = []
        life_m = max(v_ego, 1.0)
        windows = [(s_ego, s_ego + p.max_range_m + 10.0)]
        if self._ring_m > 0.0:
            s_ego %= self._ring_m
            windows = [(s_ego, s_ego + p.max_range_m + 10.0)]
            if windows[0][1] > self._ring_m:
                windows.append((0.0, windows[0][1] - self._ring_m))
        for lo, hi in windows:
            a = bisect.bisect_left(self._post_s, lo)
            b = bisect.bisect_right(self._post_s, hi)
            for k in range(a, b):
                q = self._posts[k]
                if not q.tracked:
                    continue
                long_m, lat_m = to_radar(pose, q.x_m, q.y_m)
                if not self._in_view(long_m, lat_m):
                    continue
                if long_m <= q.detect_m and q.detect_m - long_m <= q.life_s * life_m:
                    out.append(RadarObject(f"post{k}", long_m, lat_m, -v_ego, False))
        return out
