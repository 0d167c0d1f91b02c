"""The car's side of a vehicle profile: the simulation's truth as that car's own frames.

Per tick, :class:`VehicleFrames` turns the simulation's state into every message of the
profile that is due, each encoded by the profile's one :class:`ProfileCodec` (the same
profile and codec aebd reads with: the make's counters and checksums come from there,
never from a second copy). docs/simulator.md, "Vehicle profiles", lists what is sent.

- **Schedule.** Each message at its own ``[messages.X] period_s``, on the 2 ms tick grid
  (due at the first tick at or after ``phase + n * period``, so an 11 ms period comes every
  5 or 6 ticks, 11 ms on average); the phases are staggered by one tick per message so
  that the messages of one channel do not all fall on the same tick. Every message is
  also sent at tick 0, so that the controller's first cycle has all of them (as on the
  ICD bus, where everything is due at tick 0) and starts in STANDBY, not FAULT.
- **The lead.** A profile with one lead object (Hyundai SCC11) gets it from the radar
  model (:mod:`hil_sim.sensors.radar`: latency, noise, bias, dropouts, range) sampled at
  that message's period. A ``[radar_tracks]`` profile (Toyota's 16 TRACK_A) gets a track
  list from :class:`~hil_sim.sensors.tracks.TrackRadar` (clutter, duplicates, new, lost
  and swapped tracks, noise: the RAV4 excerpt's figures) once per scan: one frame per slot,
  a dropped report (the scenario's ``[radar] dropout_prob`` per frame; the excerpt lost
  none) is no frame.
- **Lateral sign.** TrackRadar reports lateral positive left (ISO 8855), as aebd's
  selector wants it; the profile's field ``scale`` (Toyota's LAT_DIST: -1, positive right)
  is applied by the codec both ways, so the frames carry what the real radar sends.
- **Faults.** The scenario's ``[[faults]]`` in one vocabulary with the ICD bus
  (:mod:`hil_sim.faults_vehicle`): an ICD message names the profile's messages that carry
  the same inputs (RADAR_LEAD: the lead's message or every track message).

Pure apart from the models' seeded RNGs: no bus, no clock.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Final, Protocol

from aebd.codec import CanFrame
from aebd.vehicles import VehicleProfile
from aebd.vehicles.codec import EncodedFrame, ProfileCodec, TrackValues
from hil_sim.faults_vehicle import VehicleFaultError, VehicleFaults
from hil_sim.scenario import TICK_S, Scenario
from hil_sim.sensors.radar import LeadTruth, Radar
from hil_sim.sensors.tracks import EgoTruth, TrackRadar, TrackRadarParams, TrackReport
from hil_sim.simulation import Simulation

_EPS_S: Final = 1e-9


class TrackSource(Protocol):
    """What makes the track list: :class:`TrackRadar` on the straight road, a world's own
    (SUMO traffic: ``sim.world.track_radar(params)``)."""

    @property
    def scans(self) -> int: ...

    def measure(
        self, tick: int, lead: LeadTruth, ego: EgoTruth
    ) -> list[TrackReport | None] | None: ...


@dataclass(frozen=True, slots=True)
class CarTruth:
    """What the car's sensors see at one tick, SI (the controller's input names)."""

    values: dict[str, float | bool]
    lead: LeadTruth
    ego: EgoTruth


def truth_of(sim: Simulation) -> CarTruth:
    """The simulation's truth at its current tick, as the profile's input names."""
    ego = sim.ego
    drv = sim.driver
    wf, wr = ego.omega_front_radps, ego.omega_rear_radps
    values: dict[str, float | bool] = {
        "ego_speed_mps": ego.speed_mps,
        "ego_accel_mps2": ego.accel_mps2,
        "wheel_speed_fl_radps": wf,
        "wheel_speed_fr_radps": wf,
        "wheel_speed_rl_radps": wr,
        "wheel_speed_rr_radps": wr,
        "brake_pressure_mpa": sim.hyd.pressure_mpa,
        "road_grade_pct": sim.scenario.road_grade_pct,
        "drive_torque_nm": drv.drive_torque_nm,
        "accel_pedal_pct": drv.accel_pedal_pct,
        "brake_pedal": drv.brake_pedal,
        "aeb_switch_on": drv.aeb_switch_on,
        "yaw_rate_radps": sim.yaw_rate_radps,  # 0 on the straight road, SUMO's path else
        "steering_angle_rad": sim.steering_angle_rad,
    }
    return CarTruth(values, sim.lead_truth(), EgoTruth(ego.position_m, ego.speed_mps))


@dataclass(slots=True)
class _Slot:
    """One scheduled message: its next due time."""

    name: str
    role: str
    period_s: float
    phase_s: float
    next_s: float = 0.0  # every message is sent at tick 0, then on its own grid


def vehicle_scenario(scenario: Scenario, profile: VehicleProfile) -> Scenario:
    """``scenario`` on this car: the plant takes the car's own vehicle parameters
    (``[vehicle.params]`` of the profile, e.g. the RAV4's 1791.6 kg), as aebd does."""
    if not profile.car_params:
        return scenario
    own = {name: getattr(profile.params, name) for name in profile.car_params}
    vehicle = dataclasses.replace(scenario.plant.vehicle, **own)
    return dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, vehicle=vehicle))


def check_vehicle_scenario(
    scenario: Scenario, profile: VehicleProfile, codec: ProfileCodec
) -> None:
    """:class:`~hil_sim.faults_vehicle.VehicleFaultError` (one line, naming the scenario)
    if the scenario asks for a fault the car cannot carry, or works an input that the
    profile holds constant (the AEB switch of both shipped cars: ``constant = true``)."""
    where = f"scenario {scenario.name} on {profile.name}"
    try:
        VehicleFaults(profile, codec, scenario.faults)
    except VehicleFaultError as err:
        raise VehicleFaultError(f"{where}: {err}") from None
    drv = scenario.driver
    switch = profile.inputs.get("aeb_switch_on")
    if (not drv.aeb_switch_initial or drv.aeb_switch_events) and (
        switch is None or switch.message is None
    ):
        raise VehicleFaultError(
            f"{where}: the scenario works the AEB switch, which the profile holds constant "
            "(no signal for aeb_switch_on)"
        )


class VehicleFrames:
    """Every frame of the car due at the simulation's current tick; see the module docstring."""

    def __init__(self, sim: Simulation, profile: VehicleProfile, codec: ProfileCodec) -> None:
        self.sim = sim
        self.profile = profile
        self.codec = codec
        sc = sim.scenario
        tracks = profile.radar_tracks
        self._track_names = tracks.message_names() if tracks is not None else ()
        self._track_index: dict[str, int] = {}
        if tracks is not None:
            self._track_index = dict(zip(self._track_names, tracks.indices, strict=True))
        lead_spec = profile.inputs.get("lead_gap_m")
        self.lead_message = lead_spec.message if lead_spec is not None else None
        read = set(codec.received_messages().values())
        self._slots: list[_Slot] = []
        self.track_radar: TrackSource | None = None
        self.radar: Radar | None = None
        phase = 0
        for name, spec in profile.messages.items():
            if name not in read or name in self._track_index:
                continue
            if name == self.lead_message:
                rate_hz = min(1.0 / spec.period_s, 500.0)
                self.radar = Radar(dataclasses.replace(sc.radar, rate_hz=rate_hz), TICK_S)
                continue
            self._slots.append(
                _Slot(name, spec.channel, spec.period_s, (phase * TICK_S) % spec.period_s)
            )
            phase += 1
        if tracks is not None:
            first = profile.messages[self._track_names[0]]
            r = sc.radar
            d = TrackRadarParams()  # the RAV4's noise, unless the scenario's is larger
            params = TrackRadarParams(
                slots=len(self._track_names),
                rate_hz=1.0 / first.period_s,
                latency_s=r.latency_s,
                noise_long_m=max(d.noise_long_m, r.noise_gap_m),
                noise_rel_speed_mps=max(d.noise_rel_speed_mps, r.noise_rel_speed_mps),
                # the RAV4 excerpt lost none of its 6400 track frames: only the scenario's
                dropout_prob=r.dropout_prob,
                seed=r.seed,
            )
            own = getattr(sim.world, "track_radar", None)
            self.track_radar = own(params) if own is not None else TrackRadar(params, TICK_S)
        self.faults = VehicleFaults(profile, codec, sc.faults, sim.faults)
        self.scans = 0

    def frames(self) -> list[tuple[str, CanFrame]]:
        """(channel role, frame) of every message due at the current tick: the lead or
        the radar tracks first, then the other messages in the profile's order."""
        sim = self.sim
        k = sim.tick
        t = sim.t_s
        truth = truth_of(sim)
        out: list[tuple[str, CanFrame]] = []
        lead = truth.lead
        if self.radar is not None and self.lead_message is not None:
            meas = self.radar.measure(k, lead)
            if meas is not None:
                values: dict[str, float | bool] = {
                    "lead_valid": meas.lead_valid,
                    "lead_gap_m": meas.gap_m,
                    "lead_rel_speed_mps": meas.rel_speed_mps,
                    "lead_rel_accel_mps2": meas.rel_accel_mps2,
                }
                self._emit(out, self.lead_message, values, None, t)
        if self.track_radar is not None:
            reports = self.track_radar.measure(k, lead, truth.ego)
            if reports is not None:
                self.scans += 1
                for name, report in zip(self._track_names, reports, strict=True):
                    if report is not None:
                        self._emit(out, name, {}, self._track(name, report), t)
        for slot in self._slots:
            if t + _EPS_S < slot.next_s:
                continue
            if k == 0 and slot.phase_s > _EPS_S:
                slot.next_s = slot.phase_s  # the grid starts at the phase
            else:  # the next due time on the grid of this message's own period
                n = math.floor((t + _EPS_S - slot.next_s) / slot.period_s) + 1
                slot.next_s += n * slot.period_s
            self._emit(out, slot.name, truth.values, None, t)
        return out

    def _track(self, name: str, r: TrackReport) -> TrackValues:
        return TrackValues(
            index=self._track_index[name],
            gap_m=r.long_dist_m,
            lateral_m=r.lat_dist_m,
            rel_speed_mps=r.rel_speed_mps,
            valid=r.valid,
            new_track=r.new_track,
        )

    def _emit(
        self,
        out: list[tuple[str, CanFrame]],
        name: str,
        values: dict[str, float | bool],
        track: TrackValues | None,
        t_s: float,
    ) -> None:
        frame = self.faults.encode(name, values, track, t_s)
        if frame is not None:
            out.append((frame.role, _can(frame)))


def _can(frame: EncodedFrame) -> CanFrame:
    return CanFrame(frame.frame_id, frame.data)
