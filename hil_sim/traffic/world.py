"""The traffic of a run: SUMO stepped in process (libsumo), with hil_sim's ego in it.

:class:`World` starts SUMO on the network and demand of a :class:`TrafficSpec` (seeded:
same seed, same traffic), lets the traffic settle for ``warmup_s``, puts the ego and the
placed vehicles on the road, and then advances one SUMO step (10 ms) at a time: the ego,
whose speed SUMO may not choose (speed mode 0, no lane changes), is moved exactly to the
distance the plant has driven, so that the other drivers see it and react to it. After each
step it reads what the sensors need: the ego's lead along its lane (SUMO's leader: ground
truth, bumper to bumper), the ego's pose, and every vehicle near it.

libsumo holds one simulation per process: one :class:`World` at a time (a second one is an
error, one line).
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hil_sim.toml_fields import ScenarioError
from hil_sim.traffic.demand import EGO_ROUTE, EGO_TYPE, write_routes
from hil_sim.traffic.geometry import LaneFrame
from hil_sim.traffic.networks import LANE_WIDTH_M, Layout, build, layout
from hil_sim.traffic.spec import TrafficSpec

# libsumo prints a notice on import when pyarrow's version differs from the one it was
# built with (it bundles its own arrow libraries: harmless here)
with contextlib.redirect_stdout(io.StringIO()):
    import libsumo as ls

EGO = "ego"
LEADER_RANGE_M = 250.0
#: how far round the ego the vehicles are read for the radars
NEAR_M = 200.0
#: the ego's path curvature: from its lane's points this far behind and ahead
CURVE_BASE_M = 10.0
#: a lane's station of a point abreast of another lane's is searched this far either side
#: (lanes 3.5 m apart differ by 11 m over a half circle; five lanes: 44 m)
ABREAST_WINDOW_M = 60.0
#: a car's station along the ego's lane is searched this far either side of its distance
#: ahead in the ego's frame (250 m into an R 750 m curve they differ by 1.2 m, 3.5 m over
#: by 1.2 m more)
LOCATE_WINDOW_M = 8.0

_open: list[World] = []


class TrafficError(ScenarioError):
    """One line: the traffic could not be set up or went wrong."""


@dataclass(frozen=True, slots=True)
class Pose:
    x_m: float
    y_m: float
    heading_rad: float  # mathematical: 0 east, counter-clockwise


@dataclass(frozen=True, slots=True)
class Other:
    """A vehicle near the ego: front bumper centre, heading, ground speed, size."""

    vehicle_id: str
    pose: Pose
    speed_mps: float
    length_m: float
    width_m: float


@dataclass(frozen=True, slots=True)
class LeaderTruth:
    vehicle_id: str
    gap_m: float
    speed_mps: float
    accel_mps2: float


def heading_of(angle_deg: float) -> float:
    """SUMO's angle (degrees clockwise from north) as a mathematical heading."""
    return math.radians(90.0 - angle_deg)


class World:
    def __init__(self, spec: TrafficSpec, cache: Path | None = None) -> None:
        if _open:
            raise TrafficError("one SUMO simulation per process at a time (libsumo)")
        self.spec = spec
        self.layout: Layout = layout(spec.network)
        net = build(spec.network, cache)
        self._tmp = tempfile.TemporaryDirectory(prefix="hil_sim-traffic-")
        routes = write_routes(spec, self.layout, Path(self._tmp.name))
        self.step_s = spec.step_s
        args = [
            "sumo",
            "--net-file",
            str(net),
            "--route-files",
            str(routes),
            "--step-length",
            f"{spec.step_s}",
            "--seed",
            str(spec.seed),
            "--lanechange.duration",
            "2.0",
            "--collision.action",
            "none",
            "--no-step-log",
            "true",
            "--no-warnings",
            "true",
            "--duration-log.disable",
            "true",
            "--time-to-teleport",
            "-1",
            "--default.speeddev",
            "0",
        ]
        try:
            ls.start(args)
        except Exception as err:  # libsumo raises its own TraCIException
            self._tmp.cleanup()
            raise TrafficError(f"SUMO did not start: {err}") from None
        _open.append(self)
        self.t_s = 0.0
        self.ego_distance_m = 0.0
        self.lanes_of_ego_road = self.layout.ego_lanes
        self.leader: LeaderTruth | None = None  # SUMO's (in its lane assignment)
        self.in_path_lead: LeaderTruth | None = None  # its footprint in the ego's lane
        self.ego_pose = Pose(0.0, 0.0, 0.0)
        self.ego_speed_mps = 0.0
        self._lengths: dict[str, tuple[float, float]] = {}
        self._held: dict[str, float] = {}  # vehicle -> speed it is held at (speed mode 0)
        self._taken: set[str] = set()  # vehicles acting every step (take_over)
        # (the ego's edge and the next, lane) -> the lane's centre line over both, and per
        # edge (id, where it starts in the frame, SUMO's lane metres per metre of shape)
        self._frames: dict[
            tuple[tuple[str, ...], int], tuple[LaneFrame, tuple[tuple[str, float, float], ...]]
        ] = {}
        self.ego_lane_id = ""
        self._n_routes = 0
        self._heading_rad = 0.0
        self.ego_curvature_1pm = 0.0
        self._lane = spec.ego_lane  # the ego's lane index (last read off a junction)
        self._on_junction = False

    # -- setting up ------------------------------------------------------------------------

    def warm_up(self) -> None:
        for _ in range(round(self.spec.warmup_s / self.step_s)):
            ls.simulationStep()
        self.t_s = ls.simulation.getTime()

    def add_ego(self, speed_mps: float) -> None:
        s = self.spec
        self._clear_around(s.ego_lane, s.ego_start_m)
        self.add_vehicle(EGO, s.ego_lane, s.ego_start_m, speed_mps, EGO_TYPE)
        ls.vehicle.setSpeedMode(EGO, 0)
        ls.vehicle.setLaneChangeMode(EGO, 0)

    def _clear_around(self, lane: int, pos: float) -> None:
        """Room for the ego: nobody within 150 m behind to 100 m ahead in its lane, where
        the warm-up's traffic is (SUMO inserts only where the gaps are safe)."""
        edge = self.layout.ego_route[0]
        lane_id = f"{edge}_{lane}"
        for vid in ls.lane.getLastStepVehicleIDs(lane_id):
            p = ls.vehicle.getLanePosition(vid)
            if pos - 150.0 < p < pos + 100.0:
                ls.vehicle.remove(vid)

    def add_vehicle(
        self,
        vid: str,
        lane: int,
        front_pos_m: float,
        speed_mps: float,
        vtype: str,
        route: str = EGO_ROUTE,
        edge_length_m: float = math.inf,
    ) -> None:
        """A vehicle on the first edge of ``route`` (the ego's), front bumper at
        ``front_pos_m``."""
        ls.vehicle.add(
            vid,
            route,
            typeID=vtype,
            departLane=str(lane),
            departPos=f"{min(max(front_pos_m, 0.0), edge_length_m - 0.1):.2f}",
            departSpeed=f"{max(speed_mps, 0.0):.3f}",
        )

    def add_vehicle_here(
        self,
        vid: str,
        lane: int,
        front_pos_m: float,
        speed_mps: float,
        vtype: str,
        edges_on: int = 0,
    ) -> None:
        """A vehicle on the ego's current edge, or ``edges_on`` edges further along its
        route (its route: the rest of the ego's from there)."""
        route = ls.vehicle.getRoute(EGO)[ls.vehicle.getRouteIndex(EGO) + edges_on :]
        self._n_routes += 1
        rid = f"r_event{self._n_routes}"
        ls.route.add(rid, list(route))
        length = self.lane_length_m(route[0])
        self.add_vehicle(vid, lane, front_pos_m, speed_mps, vtype, rid, length)

    def start(self, placed: tuple[str, ...] = ()) -> None:
        """Step until the ego and the ``placed`` vehicles are on the road (SUMO inserts a
        vehicle where the gaps are safe: the traffic around the ego's place is cleared
        again before each try, 20 at most)."""
        for _ in range(20):
            ls.simulationStep()
            ids = set(ls.vehicle.getIDList())
            if EGO in ids and ids.issuperset(placed):
                break
            self._clear_around(self.spec.ego_lane, self.spec.ego_start_m)
        else:
            missing = sorted({EGO, *placed} - set(ls.vehicle.getIDList()))
            raise TrafficError(f"no room on the road for {', '.join(missing)} (20 tries)")
        self.t_s = ls.simulation.getTime()
        self.ego_distance_m = ls.vehicle.getDistance(EGO)
        self.ego_lane_id = ls.vehicle.getLaneID(EGO)
        self._sense()

    # -- stepping --------------------------------------------------------------------------

    def step(self, ego_driven_m: float) -> None:
        """One SUMO step; the ego ends it having driven ``ego_driven_m`` since the start."""
        v = max((ego_driven_m - self.ego_distance_m) / self.step_s, 0.0)
        ls.vehicle.setSpeed(EGO, v)
        for vid, speed in self._held.items():
            ls.vehicle.setSpeed(vid, speed)
        ls.simulationStep()
        self.t_s = ls.simulation.getTime()
        if EGO not in ls.vehicle.getIDList():
            raise TrafficError(f"the ego left the network at t = {self.t_s:.2f} s")
        self.ego_distance_m = ls.vehicle.getDistance(EGO)
        self._sense()

    def _sense(self) -> None:
        x, y = ls.vehicle.getPosition(EGO)
        self.ego_speed_mps = ls.vehicle.getSpeed(EGO)
        self.ego_lane_id = ls.vehicle.getLaneID(EGO)
        edge = ls.vehicle.getRoadID(EGO)
        self._on_junction = edge.startswith(":")
        if not self._on_junction:  # on a junction's internal lane: the last values
            self._lane = ls.vehicle.getLaneIndex(EGO)
            heading, self.ego_curvature_1pm = self._path_at(
                edge, ls.vehicle.getLanePosition(EGO), self._lane
            )
            self._heading_rad = heading
        self.ego_pose = Pose(x, y, self._heading_rad)
        lead = ls.vehicle.getLeader(EGO, LEADER_RANGE_M)
        # (SUMO may return a leader beyond the distance asked for)
        if lead is None or not lead[0] or lead[1] > LEADER_RANGE_M:
            self.leader = None
        else:
            vid, gap = lead
            self.leader = LeaderTruth(
                vid, gap, ls.vehicle.getSpeed(vid), ls.vehicle.getAcceleration(vid)
            )
        self.in_path_lead = self._in_path_lead()

    def _in_path_lead(self) -> LeaderTruth | None:
        """The nearest vehicle ahead whose footprint overlaps the ego's lane (its lateral
        extent, from its centre's offset from the lane's centre line, its heading and size,
        against the lane's half width), or SUMO's leader if that is nearer. SUMO makes a car
        changing into the ego's lane its leader only when it moves it over, at the lane
        change's start or midpoint; a car cutting in overlaps the lane, and a real in-path
        lead is that car, before (seed 643172102 of traffic_highway: SUMO's leader 0.35 s
        before the impact)."""
        best = self.leader
        frame, parts = self._frame(self._lane)
        s_ego = self._ego_station(frame, parts)
        half_lane = 0.5 * LANE_WIDTH_M
        ex, ey = self.ego_pose.x_m, self.ego_pose.y_m
        c, sn = math.cos(self.ego_pose.heading_rad), math.sin(self.ego_pose.heading_rad)
        for vid in ls.vehicle.getIDList():
            if vid == EGO or (best is not None and vid == best.vehicle_id):
                continue
            x, y = ls.vehicle.getPosition(vid)
            dx, dy = x - ex, y - ey
            ahead = dx * c + dy * sn
            if not 0.0 < ahead < LEADER_RANGE_M + 10.0 or abs(dy * c - dx * sn) > 0.1 * ahead + 8.0:
                continue
            size = self._lengths.get(vid)
            if size is None:
                size = self._lengths[vid] = (ls.vehicle.getLength(vid), ls.vehicle.getWidth(vid))
            length, width = size
            h = heading_of(ls.vehicle.getAngle(vid))
            mx, my = x - 0.5 * length * math.cos(h), y - 0.5 * length * math.sin(h)
            s_mid, lat = frame.locate(mx, my, s_ego + ahead, LOCATE_WINDOW_M)
            _px, _py, lane_h = frame.point_at(s_mid)
            dh = h - lane_h
            half_lat = abs(0.5 * length * math.sin(dh)) + abs(0.5 * width * math.cos(dh))
            half_long = abs(0.5 * length * math.cos(dh)) + abs(0.5 * width * math.sin(dh))
            gap = s_mid - half_long - s_ego
            if gap <= 0.0 or abs(lat) - half_lat >= half_lane:
                continue
            if best is None or (gap, vid) < (best.gap_m, best.vehicle_id):
                best = LeaderTruth(
                    vid, gap, ls.vehicle.getSpeed(vid), ls.vehicle.getAcceleration(vid)
                )
        return best if best is not None and best.gap_m <= LEADER_RANGE_M else None

    def along_ego_lane(self, x_m: float, y_m: float) -> tuple[float, float]:
        """(metres ahead of the ego's front bumper along its lane, offset from the lane's
        centre line positive left) of a world point on the ego's edge or the next."""
        frame, parts = self._frame(self._lane)
        s_ego = self._ego_station(frame, parts)
        s, lat = frame.locate(x_m, y_m)
        return s - s_ego, lat

    def _path_at(self, edge: str, pos_m: float, lane: int) -> tuple[float, float]:
        """(heading, signed curvature, positive left) of the lane at ``pos_m``: the circle
        through its points ``CURVE_BASE_M`` behind, here and ahead (exact on an arc)."""
        length = self.lane_length_m(edge)
        a = min(max(pos_m - CURVE_BASE_M, 0.0), length)
        c = min(max(pos_m + CURVE_BASE_M, 0.0), length)
        b = 0.5 * (a + c)
        pa = ls.simulation.convert2D(edge, a, lane)
        pb = ls.simulation.convert2D(edge, b, lane)
        pc = ls.simulation.convert2D(edge, c, lane)
        heading = math.atan2(pc[1] - pa[1], pc[0] - pa[0])
        cross = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0])
        sides = math.dist(pa, pb) * math.dist(pb, pc) * math.dist(pa, pc)
        return heading, (2.0 * cross / sides if sides > 1e-9 else 0.0)

    def others_near(self) -> list[Other]:
        """Every vehicle within ``NEAR_M`` of the ego (not the ego)."""
        ex, ey = self.ego_pose.x_m, self.ego_pose.y_m
        out: list[Other] = []
        for vid in ls.vehicle.getIDList():
            if vid == EGO:
                continue
            x, y = ls.vehicle.getPosition(vid)
            if abs(x - ex) > NEAR_M or abs(y - ey) > NEAR_M:
                continue
            size = self._lengths.get(vid)
            if size is None:
                size = self._lengths[vid] = (ls.vehicle.getLength(vid), ls.vehicle.getWidth(vid))
            out.append(
                Other(
                    vid,
                    Pose(x, y, heading_of(ls.vehicle.getAngle(vid))),
                    ls.vehicle.getSpeed(vid),
                    size[0],
                    size[1],
                )
            )
        return out

    # -- what events do --------------------------------------------------------------------

    def take_over(self, vid: str) -> None:
        """``vid`` acts every step from now on (SUMO's drivers decide every
        ``DRIVER_ACTION_STEP_S``): what an event or a placement commands happens at once."""
        if vid not in self._taken:
            self._taken.add(vid)
            ls.vehicle.setActionStepLength(vid, self.step_s, True)

    def hold_speed(self, vid: str, speed_mps: float | None) -> None:
        """Drive ``vid`` at this speed from now on, whatever is ahead (None: SUMO's again)."""
        self.take_over(vid)
        if speed_mps is None:
            self._held.pop(vid, None)
            if vid in ls.vehicle.getIDList():
                ls.vehicle.setSpeed(vid, -1.0)
                ls.vehicle.setSpeedMode(vid, 31)
            return
        if vid not in self._held:
            ls.vehicle.setSpeedMode(vid, 0)
        self._held[vid] = max(speed_mps, 0.0)

    def set_speed(self, vid: str, speed_mps: float) -> None:
        """Keep ``vid`` at this speed as long as it is safe (its driver's speed mode)."""
        self.take_over(vid)
        ls.vehicle.setSpeed(vid, speed_mps)

    def keep_lane(self, vid: str) -> None:
        self.take_over(vid)
        ls.vehicle.setLaneChangeMode(vid, 0)

    def change_lane(self, vid: str, lane: int) -> None:
        self.take_over(vid)
        ls.vehicle.setLaneChangeMode(vid, 0)
        ls.vehicle.changeLane(vid, lane, 30.0)

    def exists(self, vid: str) -> bool:
        return vid in ls.vehicle.getIDList()

    def speed_of(self, vid: str) -> float:
        return float(ls.vehicle.getSpeed(vid))

    def ego_lane_index(self) -> int:
        return int(ls.vehicle.getLaneIndex(EGO))

    def ego_lane_position_m(self) -> float:
        return float(ls.vehicle.getLanePosition(EGO))

    def ego_edge(self) -> str:
        return str(ls.vehicle.getRoadID(EGO))

    def abreast_ahead(self, lane: int, ahead_m: float) -> tuple[int, float]:
        """Where in ``lane`` is abreast of the ego lane's centre ``ahead_m`` ahead of the
        ego's front bumper, measured along the ego's lane: (edges on from the ego's along
        its route, SUMO's lane position there). SUMO gives every lane of an edge the edge's
        length, so on a curve the same lane position is not abreast in two lanes (on the
        oval's R 750 m half circles the next lane's was up to 5.3 m behind)."""
        own, own_parts = self._frame(self._lane)
        s_ego = self._ego_station(own, own_parts)
        px, py, _h = own.point_at(s_ego + ahead_m)
        frame, parts = self._frame(lane)
        s, _lat = frame.locate(px, py, s_ego + ahead_m, ABREAST_WINDOW_M)
        for k in range(len(parts) - 1, -1, -1):
            _edge, start, per_m = parts[k]
            if s >= start or k == 0:
                return k, (s - start) * per_m
        raise AssertionError("unreachable")  # pragma: no cover

    def _ego_station(self, frame: LaneFrame, parts: tuple[tuple[str, float, float], ...]) -> float:
        """The ego's front bumper's station in the frame of its lane (from its lane
        position in SUMO's metres, then its point)."""
        x, y = ls.vehicle.getPosition(EGO)
        if self._on_junction:  # (its lane position is the internal lane's)
            return frame.locate(x, y)[0]
        hint = ls.vehicle.getLanePosition(EGO) / parts[0][2]
        return frame.locate(x, y, hint, ABREAST_WINDOW_M)[0]

    def _frame(self, lane: int) -> tuple[LaneFrame, tuple[tuple[str, float, float], ...]]:
        """``lane``'s centre line over the ego's edge and the next one of its route (where
        that has the lane), and per edge (id, start in the frame, lane metres per metre)."""
        route = ls.vehicle.getRoute(EGO)
        i = ls.vehicle.getRouteIndex(EGO)
        edges = tuple(route[i : i + 2])
        key = (edges, lane)
        hit = self._frames.get(key)
        if hit is not None:
            return hit
        pts: list[tuple[float, float]] = []
        parts: list[tuple[str, float, float]] = []
        start = 0.0
        for edge in edges:
            if lane >= ls.edge.getLaneNumber(edge):
                break
            shape = self.lane_shape(edge, lane)
            line = LaneFrame(shape)
            parts.append((edge, start, ls.lane.getLength(f"{edge}_{lane}") / line.length_m))
            pts.extend(shape if not pts else shape[1:])
            start = LaneFrame(pts).length_m
        out = (LaneFrame(pts), tuple(parts))
        self._frames[key] = out
        return out

    # -- geometry of the road --------------------------------------------------------------

    def lane_shape(self, edge: str, lane: int) -> list[tuple[float, float]]:
        return [(float(x), float(y)) for x, y in ls.lane.getShape(f"{edge}_{lane}")]

    def lane_length_m(self, edge: str) -> float:
        return float(ls.lane.getLength(f"{edge}_0"))

    def road_point(self, at_m: float, lane: int) -> Pose:
        """The centre of ``lane`` of the ego's route ``at_m`` from the route's start."""
        rest = at_m
        for edge in self.layout.ego_route:
            length = ls.lane.getLength(f"{edge}_0")
            if rest <= length or edge == self.layout.ego_route[-1]:
                pos = min(rest, length - 0.5)
                x, y = ls.simulation.convert2D(edge, pos, lane)
                x2, y2 = ls.simulation.convert2D(edge, pos + 0.5, lane)
                return Pose(x, y, math.atan2(y2 - y, x2 - x))
            rest -= length
        raise TrafficError(f"at_m = {at_m}: beyond the ego's route")  # pragma: no cover

    @property
    def lane_width_m(self) -> float:
        return LANE_WIDTH_M

    def close(self) -> None:
        if self in _open:
            ls.close()
            _open.remove(self)
            self._tmp.cleanup()
