"""Radar-track sensor model: a radar that reports a list of tracks, not "the lead".

Production radars of track-based cars (Toyota TSS-P: 16 TRACK_A slots at 20 Hz; Honda Nidec:
16 slots) report every target they track. This model produces such a report list from the
scenario's truth, with what makes real ones hard. The values come from the real 2017 RAV4
excerpt (`tests/data/vehicles/toyota_rav4_2017/`), measured by `bench/bench_track_radar.py`
and listed in docs/simulator.md:

- **Slots.** ``slots`` slots per scan, one scan every ``1 / rate_hz`` seconds, seen
  ``latency_s`` late.
- **New tracks.** A new track takes a free slot chosen at random. Its first report has
  NEW_TRACK = 1, and VALID = 0 with probability ``new_track_invalid_prob``.
- **Noise and quantisation.** Longitudinal, lateral and relative-speed noise (Gaussian), then
  the DBC's quanta: 0.01 m, 0.04 m, 0.025 m/s.
- **Roadside clutter.** Stationary posts and guard-rail returns at ``clutter_lateral_m``
  either side, one every ``clutter_spacing_m`` of road. Each is tracked with probability
  ``clutter_tracked_prob``, from a range drawn in ``clutter_detect_m``, for
  ``clutter_life_s`` on average (exponential).
- **Overhead structures.** Stationary returns near the lane centre, one every
  ``overhead_spacing_m`` of road, that leave the beam below ``overhead_vanish_m``.
- **Traffic in the next lane.** ``adjacent_cars`` moving cars at ``adjacent_lateral_m``.
- **Duplicates.** Each moving car is reported in a second slot as well with probability
  ``duplicate_prob``, a few decimetres off (the RAV4 reports one car in slots 2/8, 3/13,
  4/12 and 7/10).
- **Lost tracks.** A moving car's track is lost ``moving_track_loss_per_s`` times a second
  on average and picked up again as a new track in the next scan.
- **Slot swaps.** An object moves to another slot ``slot_swap_per_s`` times a second on
  average: the old slot goes VALID = 0 and the new one starts with NEW_TRACK = 1.
- **Dropouts.** A slot's frame is lost with probability ``dropout_prob`` (``None`` in the
  list).

Pure apart from its seeded RNG (same seed, same reports). Lateral distance is positive to
the left (ISO 8855); a profile's codec converts to the car's own sign convention.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass

from hil_sim.sensors.radar import LeadTruth

#: Quanta of the Toyota TRACK_A signals (toyota_adas.dbc): LONG_DIST, LAT_DIST, REL_SPEED.
LONG_QUANTUM_M = 0.01
LAT_QUANTUM_M = 0.04
REL_SPEED_QUANTUM_MPS = 0.025


@dataclass(frozen=True, slots=True)
class TrackReport:
    """One slot of one scan: what a TRACK_A frame says (lateral positive left)."""

    slot: int
    long_dist_m: float
    lat_dist_m: float
    rel_speed_mps: float
    valid: bool
    new_track: bool


@dataclass(frozen=True, slots=True)
class TrackRadarParams:
    """Defaults: the RAV4 excerpt's figures (docs/simulator.md, "Radar tracks")."""

    slots: int = 16
    rate_hz: float = 20.0
    latency_s: float = 0.0
    max_range_m: float = 150.0
    min_range_m: float = 1.0
    noise_long_m: float = 0.05
    noise_lat_m: float = 0.05
    noise_rel_speed_mps: float = 0.033
    new_track_invalid_prob: float = 0.5
    clutter_spacing_m: float = 12.0
    clutter_lateral_m: tuple[float, float] = (5.5, 6.1)
    clutter_tracked_prob: float = 0.5
    clutter_detect_m: tuple[float, float] = (20.0, 100.0)
    clutter_life_s: float = 2.0
    overhead_spacing_m: float = 400.0
    overhead_vanish_m: float = 72.0
    adjacent_cars: int = 4
    adjacent_lateral_m: float = -3.3
    adjacent_gap_m: float = 25.0
    adjacent_rel_speed_mps: float = 0.5
    duplicate_prob: float = 0.5
    moving_track_loss_per_s: float = 0.3
    slot_swap_per_s: float = 0.05
    dropout_prob: float = 0.01
    seed: int = 1

    def __post_init__(self) -> None:
        probs = (
            "new_track_invalid_prob",
            "clutter_tracked_prob",
            "duplicate_prob",
        )
        for name in probs:
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} = {v!r}: must be in [0, 1]")
        if not 0.0 <= self.dropout_prob < 1.0:
            raise ValueError(f"dropout_prob = {self.dropout_prob!r}: must be in [0, 1)")
        if not 1 <= self.slots <= 64:
            raise ValueError(f"slots = {self.slots!r}: must be in [1, 64]")
        if not 1.0 <= self.rate_hz <= 100.0:
            raise ValueError(f"rate_hz = {self.rate_hz!r}: must be in [1, 100]")
        if not 0.0 <= self.latency_s <= 1.0:
            raise ValueError(f"latency_s = {self.latency_s!r}: must be in [0, 1]")
        if not 0.0 < self.min_range_m < self.max_range_m:
            raise ValueError("min_range_m, max_range_m: must be 0 < min < max")
        for name in ("clutter_lateral_m", "clutter_detect_m"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be 0 <= lo <= hi")
        for name in (
            "noise_long_m",
            "noise_lat_m",
            "noise_rel_speed_mps",
            "slot_swap_per_s",
            "moving_track_loss_per_s",
            "adjacent_gap_m",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be >= 0")
        for name in ("clutter_spacing_m", "clutter_life_s", "overhead_spacing_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not 0 <= self.adjacent_cars <= 8:
            raise ValueError(f"adjacent_cars = {self.adjacent_cars!r}: must be in [0, 8]")


@dataclass(frozen=True, slots=True)
class EgoTruth:
    """What the track radar needs of the ego: distance driven and speed (world frame)."""

    x_m: float
    speed_mps: float


@dataclass(slots=True)
class RadarObject:
    """A target the radar may track: position relative to the ego (radar coordinates,
    lateral positive left), relative speed along the radar's axis."""

    key: str
    long_m: float
    lat_m: float
    rel_speed_mps: float
    moving: bool


@dataclass(slots=True)
class _Track:
    slot: int
    reports: int = 0


class TrackRadar:
    """The track list of each scan; see the module docstring."""

    def __init__(self, params: TrackRadarParams, tick_s: float) -> None:
        self.params = params
        self.tick_s = tick_s
        self.period_ticks = max(1, round(1.0 / (params.rate_hz * tick_s)))
        self._history: deque[tuple[LeadTruth, EgoTruth]] = deque(
            maxlen=round(params.latency_s / tick_s) + 1
        )
        self._rng = random.Random(params.seed)
        self._tracks: dict[str, _Track] = {}  # object key -> its slot
        #: post index -> (x_m, lat_m, tracked, detect_m, life_m), drawn once per post
        self._clutter: dict[int, tuple[float, float, bool, float, float]] = {}
        self.scans = 0

    def measure(self, tick: int, lead: LeadTruth, ego: EgoTruth) -> list[TrackReport | None] | None:
        """The reports of the scan due at ``tick`` (one per slot, ``None`` for a frame lost),
        or ``None`` when no scan is due."""
        self._history.append((lead, ego))
        if tick % self.period_ticks:
            return None
        seen_lead, seen_ego = self._history[0]
        return self.scan(self._objects(seen_lead, seen_ego))

    def scan(self, objects: list[RadarObject]) -> list[TrackReport | None]:
        """One scan of these objects (a world that places its own: SUMO traffic)."""
        self.scans += 1
        return self._reports(objects)

    # -- the world the radar looks at ---------------------------------------------------

    def _objects(self, lead: LeadTruth, ego: EgoTruth) -> list[RadarObject]:
        p = self.params
        cars: list[RadarObject] = []
        if lead.present and p.min_range_m <= lead.gap_m <= p.max_range_m:
            cars.append(RadarObject("lead", lead.gap_m, 0.0, lead.rel_speed_mps, True))
        for i in range(p.adjacent_cars):
            gap = p.adjacent_gap_m * (1 + i) + 8.0 * math.sin(0.05 * ego.x_m / (1 + i))
            if p.min_range_m <= gap <= p.max_range_m:
                lat, rel_v = p.adjacent_lateral_m, p.adjacent_rel_speed_mps
                cars.append(RadarObject(f"adj{i}", gap, lat, rel_v, True))
        out: list[RadarObject] = []
        for car in cars:
            out.append(car)
            if random.Random(f"{p.seed}:{car.key}").random() < p.duplicate_prob:
                out.append(
                    RadarObject(
                        f"{car.key}#2", car.long_m + 0.3, car.lat_m + 0.2, car.rel_speed_mps, True
                    )
                )
        out.extend(self._roadside(ego))
        return out

    def _roadside(self, ego: EgoTruth) -> list[RadarObject]:
        """Posts either side and overhead structures, fixed in the world (seeded per index,
        so the same road is seen whatever the scan times)."""
        p = self.params
        out: list[RadarObject] = []
        first = math.floor((ego.x_m + p.min_range_m) / p.clutter_spacing_m)
        last = math.floor((ego.x_m + p.max_range_m) / p.clutter_spacing_m)
        for i in range(first, last + 1):
            post = self._clutter.get(i)
            if post is None:
                r = random.Random(p.seed * 1_000_003 + i)
                side = 1.0 if r.random() < 0.5 else -1.0
                lat = side * r.uniform(*p.clutter_lateral_m)
                x = (i + r.random()) * p.clutter_spacing_m
                tracked = r.random() < p.clutter_tracked_prob
                detect_m = r.uniform(*p.clutter_detect_m)
                life_m = r.expovariate(1.0 / p.clutter_life_s) * max(ego.speed_mps, 1.0)
                post = (x, lat, tracked, detect_m, life_m)
                self._clutter[i] = post
            x, lat, tracked, detect_m, life_m = post
            rel_x = x - ego.x_m
            # tracked from its detection range on, for its life (as road driven past it)
            if tracked and p.min_range_m <= rel_x <= detect_m and detect_m - rel_x <= life_m:
                out.append(RadarObject(f"post{i}", rel_x, lat, -ego.speed_mps, False))
        for j in range(
            math.floor((ego.x_m + p.overhead_vanish_m) / p.overhead_spacing_m),
            math.floor((ego.x_m + p.max_range_m) / p.overhead_spacing_m) + 1,
        ):
            r = random.Random(p.seed * 7_000_003 + j)
            x = (j + 0.5) * p.overhead_spacing_m
            rel_x = x - ego.x_m
            if p.overhead_vanish_m <= rel_x <= p.max_range_m:
                out.append(
                    RadarObject(f"overhead{j}", rel_x, r.uniform(-1.5, 1.5), -ego.speed_mps, False)
                )
        self._forget_behind(first)
        return out

    def _forget_behind(self, first: int) -> None:
        for i in [i for i in self._clutter if i < first - 2]:
            del self._clutter[i]

    # -- the track list ------------------------------------------------------------------

    def _reports(self, objects: list[RadarObject]) -> list[TrackReport | None]:
        p = self.params
        rng = self._rng
        scan_s = 1.0 / p.rate_hz
        reports: list[TrackReport | None] = [
            TrackReport(s, 0.0, 0.0, 0.0, False, False) for s in range(p.slots)
        ]
        present = {o.key for o in objects}
        lost = p.moving_track_loss_per_s * scan_s
        moving = {o.key for o in objects if o.moving}
        for key in list(self._tracks):
            if key not in present or (key in moving and rng.random() < lost):
                del self._tracks[key]  # out of view, or lost: its slot reads VALID = 0
        if p.slot_swap_per_s > 0.0:
            for track in list(self._tracks.values()):
                if rng.random() < p.slot_swap_per_s * scan_s:
                    free = self._free_slots()
                    if free:
                        track.slot = rng.choice(free)
                        track.reports = 0
        for obj in sorted(objects, key=lambda o: o.long_m):
            known = self._tracks.get(obj.key)
            if known is None:
                free = self._free_slots()
                if not free:
                    continue  # more objects than slots: the farthest go unreported
                known = self._tracks[obj.key] = _Track(rng.choice(free))
            track = known
            new = track.reports == 0
            track.reports += 1
            valid = not (new and rng.random() < p.new_track_invalid_prob)
            reports[track.slot] = TrackReport(
                track.slot,
                _quantise(obj.long_m + rng.gauss(0.0, p.noise_long_m), LONG_QUANTUM_M),
                _quantise(obj.lat_m + rng.gauss(0.0, p.noise_lat_m), LAT_QUANTUM_M),
                _quantise(
                    obj.rel_speed_mps + rng.gauss(0.0, p.noise_rel_speed_mps),
                    REL_SPEED_QUANTUM_MPS,
                ),
                valid,
                new,
            )
        if p.dropout_prob > 0.0:
            for s in range(p.slots):
                if rng.random() < p.dropout_prob:
                    reports[s] = None
        return reports

    def _free_slots(self) -> list[int]:
        used = {t.slot for t in self._tracks.values()}
        return [s for s in range(self.params.slots) if s not in used]


def _quantise(value: float, quantum: float) -> float:
    return round(value / quantum) * quantum
