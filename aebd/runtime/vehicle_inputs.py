"""The input stage of a real car's profile: its frames -> the core's :class:`Inputs`.

The profile codec decodes each frame of the car's own messages into SI values and checks
the make's checksum (:mod:`aebd.vehicles.codec`). The profile receiver applies the ICD's
receiver rules to each message: counters, the five-strike rule capped at ten, timeouts,
and FAULT_FLAGS by input group (:mod:`aebd.vehicles.receiver`). This stage turns the
latest accepted values into one :class:`Inputs` per cycle, and finds the lead on the way:

- **A car that reports one lead object** (Hyundai SCC11): its gap and relative speed are the
  lead, as they come.
- **A car that reports radar tracks** (Toyota's 16 TRACK_A): the track selector
  (:mod:`aebd.core.tracks`) picks the in-path target once per radar scan. A scan is
  complete once every track message has come since the last one, or once one of them comes
  a second time (a new scan has started), or a fifth of the period after the last track
  frame; the selector gets the slots accepted in that scan, so a slot whose frame was lost
  (or discarded by the receiver's rules) has no track in it. docs/tracks.md has the rules.
  The radar is stale when the group as a whole goes quiet (:mod:`aebd.vehicles.receiver`).
- **One estimator: the core's.** Neither radar reports the relative acceleration. The
  core's lead-state estimator (:mod:`aebd.core.lead_estimator`, issue 15) supplies it for
  every car, and this stage passes the radar's own samples: the selected track's gap and
  relative speed in its scan (none while the lead coasts over a missed report), flagged
  ``lead_new_object`` at a hand-over to another object (the new track's own speed slope as
  the first acceleration guess), or each new SCC11 sample.
  :meth:`VehicleInputStage.core_params` tells the core that the radar reports no
  acceleration (``accel_reported = false``: the estimator runs in ``mode = "auto"``) and
  fills in the car's defaults (:data:`CAR_ESTIMATOR_DEFAULTS`, the tracks' noise, the
  accelerometer's low-pass, docs/algorithm.md 10.5) for the ``[estimator]`` keys the
  configuration does not set. The selector's own filter (:mod:`aebd.core.lead_filter`)
  then only associates (coasting, the same object in another slot). With
  ``[estimator] mode = "off"`` the core runs the paper's path on what this stage gives: the
  selector's filter at the scan, or for a one-object radar the same filter fed with each
  new sample. A profile that maps ``lead_rel_accel_mps2`` to a signal passes that signal on
  (the estimator then is what ``[estimator]`` says, as on the ICD bus).

The lead's values are those of its last sample, stamped with that sample's time, so the
core's estimator takes each sample once and predicts between samples, as for a slow radar on
the ICD bus.
Plausibility (bit 6) is the same debounced check as on the ICD bus
(:mod:`aebd.core.plausibility`). No I/O and no clock: frames come in stamped with the
caller's time and the channel role they came on.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Final

from aebd.core.lead_consistency import (
    EMPTY_TRACK,
    LeadConsistencyParams,
    LeadTrack,
    gate_lead,
    update_track,
)
from aebd.core.lead_filter import LeadFilterParams, LeadFilterState, init_filter, update
from aebd.core.params import ControllerParams
from aebd.core.plausibility import PlausibilityFilter, PlausibilityParams, implausibility
from aebd.core.tracks import (
    INITIAL_SELECTOR_STATE,
    LeadSelection,
    RadarTrack,
    TrackSelectorParams,
    TrackSelectorState,
    select_lead,
)
from aebd.core.types import Inputs
from aebd.icd import STALE_MASK, FaultFlags
from aebd.runtime.inputs import Frame
from aebd.vehicles.codec import ProfileCodec, TrackValues
from aebd.vehicles.receiver import ProfileReceiver, Received

_IMPLAUSIBLE: Final = int(FaultFlags.IMPLAUSIBLE)
_NAN: Final = float("nan")
#: A relative acceleration passed on is kept within the ICD's LEAD_REL_ACC range.
_REL_ACCEL_LIMIT_MPS2: Final = 20.0
#: The radar's noise the core's estimator is given for a car whose configuration declares
#: it exact (std 0): the tracks' (the RAV4's, docs/tracks.md), as the selector's own filter.
TRACK_GAP_STD_M: Final = LeadFilterParams().gap_std_m
TRACK_REL_SPEED_STD_MPS: Final = LeadFilterParams().rel_speed_std_mps
#: The low-pass on a car's ego acceleration signal for the core's estimator (s), where the
#: configuration leaves ``estimator.ego_accel_filter_s`` at 0 (docs/algorithm.md 10.5).
CAR_EGO_ACCEL_FILTER_S: Final = 0.1
#: ``[estimator]`` defaults of a car whose radar reports no relative acceleration, for the
#: keys the configuration does not set (docs/algorithm.md 10.5): the partial-braking jerk
#: budget and the partial_max rule off. With 20-50 Hz tracks or SCC11 each turned partial
#: braking the paper's path keeps into FULL braking in closed loop (the budget at the end
#: of a creeping approach, the rule at a medium lead braking).
CAR_ESTIMATOR_DEFAULTS: Final[dict[str, float]] = {
    "partial_max_jerk_mps3": 0.0,
    "partial_max_decel_mps2": 0.0,
}


class VehicleInputStage:
    """Profile receiver, lead finding and plausibility; see the module docstring."""

    def __init__(
        self,
        codec: ProfileCodec,
        plausibility: PlausibilityParams,
        *,
        transmitting: bool,
        selector: TrackSelectorParams | None = None,
        lead_filter: LeadFilterParams | None = None,
        lead_consistency: LeadConsistencyParams | None = None,
        control_period_s: float = 0.002,
    ) -> None:
        self.codec = codec
        self._period_s = control_period_s  # the plausibility debounce's period
        self._lead_params = lead_consistency or LeadConsistencyParams()
        profile = codec.profile
        self._transmitting = transmitting
        self.frames_accepted = 0
        #: radar samples completed so far: scans selected, one-object lead samples (the
        #: event trigger: :mod:`aebd.runtime.trigger`)
        self.radar_samples = 0
        self._radius_m = profile.params.rolling_radius_m
        self._params = plausibility
        self._selector_params = selector or TrackSelectorParams()
        self._filter_params = lead_filter or LeadFilterParams()
        tracks = profile.radar_tracks
        self._track_messages: frozenset[str] = (
            frozenset(tracks.message_names()) if tracks is not None else frozenset()
        )
        # how long after the last track frame a scan with slots missing is closed: a fifth
        # of the tracks' period (a scan's frames come in one burst)
        self._scan_gap = (
            0.2 * profile.messages[tracks.message_names()[0]].period_s if tracks else 0.0
        )
        lead_gap = profile.inputs.get("lead_gap_m")
        self._lead_message = lead_gap.message if lead_gap is not None else None
        accel = profile.inputs.get("lead_rel_accel_mps2")
        self._accel_from_bus = accel is not None and accel.message is not None
        self._estimating = False  # the core's estimator filters the lead (core_params)
        self._yaw_mapped = "yaw_rate_radps" in profile.inputs and (
            profile.inputs["yaw_rate_radps"].message is not None
        )
        self.reset()

    def reset(self) -> None:
        """Forget every input (time went backwards: a new run)."""
        self.receiver = ProfileReceiver(self.codec, transmitting=self._transmitting)
        self._plausibility = PlausibilityFilter(self._params, self._period_s)
        self._selector: TrackSelectorState = INITIAL_SELECTOR_STATE
        self.selection: LeadSelection | None = None
        # ((frames accepted, flags, lead), inputs, implausibility reason) of the last cycle
        self._last: tuple[object, Inputs, str | None] | None = None
        self._scan_tracks: dict[int, TrackValues] = {}
        self._scan_pending = False
        self._scan_t_s = _NAN
        self._lead_t_s = _NAN
        self._filter: LeadFilterState | None = None
        self.lead_track: LeadTrack = EMPTY_TRACK  # the lead-consistency rule's track
        # the same rule on each radar slot's own reports (an object its slot confirmed is the
        # lead at once when the selector picks it)
        self.slot_tracks: dict[int, LeadTrack] = {}
        # the tracks' lead sample: gap, rel speed, rel accel, time, another object, its
        # slot's reports confirmed
        self._sample: tuple[float, float, float, float, bool, bool] = (
            0.0,
            0.0,
            0.0,
            _NAN,
            False,
            False,
        )

    @property
    def selector_state(self) -> TrackSelectorState:
        """The track selector's state after the last scan (telemetry reads it)."""
        return self._selector

    @property
    def implausible_reason(self) -> str | None:
        return self._plausibility.reason

    def on_frame(self, frame: Frame, now_s: float, role: str) -> Received:
        """One received frame on channel ``role``, stamped ``now_s``."""
        got = self.receiver.on_frame(role, frame.arbitration_id, frame.data, now_s)
        if not got.accepted:
            return got
        self.frames_accepted += 1
        name = got.frame.message
        track = got.frame.track
        if track is not None:
            if track.index in self._scan_tracks:  # the next scan has begun: select on the last
                self._select(self._scan_t_s)
            self._scan_tracks[track.index] = track
            self._scan_pending = True
            self._scan_t_s = now_s
            if len(self._scan_tracks) == len(self._track_messages):
                self._select(now_s)
        elif name is not None and name == self._lead_message:
            self._lead_sample(now_s)
        return got

    def _select(self, t_s: float) -> None:
        values = self.receiver.inputs()
        scan = self._scan_tracks
        slots = self.slot_tracks
        p = self._lead_params
        for t in scan.values():
            old = EMPTY_TRACK if t.new_track else slots.get(t.index, EMPTY_TRACK)
            slots[t.index] = update_track(p, old, t.valid, t.gap_m, t.rel_speed_mps, 0.0, t_s)
        tracks = [
            RadarTrack(t.index, t.gap_m, t.lateral_m, t.rel_speed_mps, t.valid, t.new_track)
            for t in (scan[i] for i in sorted(scan))
        ]
        yaw = float(values.get("yaw_rate_radps", 0.0)) if self._yaw_mapped else None
        ego = float(values.get("ego_speed_mps", 0.0))
        self._selector, sel = select_lead(
            self._selector_params, self._selector, tracks, ego, yaw, t_s
        )
        self.selection = sel
        self.radar_samples += 1
        lead = scan.get(sel.track_id) if sel.lead_valid and sel.reason != "coast" else None
        if lead is not None:  # a report of the lead in this scan (coasting: no new sample)
            new = sel.reason == "new_lead"
            a0 = sel.rel_accel_mps2 if new else 0.0
            own = slots.get(lead.index, EMPTY_TRACK).confirmed
            self._sample = (lead.gap_m, lead.rel_speed_mps, a0, t_s, new, own)
        self._scan_tracks = {}
        self._scan_pending = False

    def _lead_sample(self, now_s: float) -> None:
        """A new sample of a one-object lead: its time, and (unless the core's estimator
        does it) the filter for its acceleration."""
        self._lead_t_s = now_s
        self.radar_samples += 1
        if self._estimating or self._accel_from_bus:
            return
        values = self.receiver.inputs()
        if not bool(values.get("lead_valid", False)):
            self._filter = None
            return
        gap = float(values.get("lead_gap_m", _NAN))
        rel_v = float(values.get("lead_rel_speed_mps", _NAN))
        p = self._filter_params
        if self._filter is None:
            self._filter = init_filter(p, now_s, gap, rel_v)
        else:
            self._filter = update(p, self._filter, now_s, gap, rel_v)

    def _lead(self, now_s: float) -> tuple[bool, float, float, float, float, bool, bool]:
        """(valid, gap, rel speed, rel accel, sample time, another object, retracted) of the
        lead the core is to use: the path's lead sample through the one lead-consistency
        rule (:func:`aebd.core.lead_consistency.gate_lead`, as on the ICD bus): the sample
        itself on a confirmed track, else the confirmed track's last sample, else no lead."""
        valid, gap, rel_v, rel_a, t, new, pre = self._path_lead(now_s)
        # an object its slot confirmed by the same rule needs no second confirmation (a
        # hand-over, or the lead back after a scan without one)
        track, use = gate_lead(self._lead_params, self.lead_track, valid, gap, rel_v, rel_a, t, pre)
        self.lead_track = track
        if use is None:
            return False, 0.0, 0.0, 0.0, t, False, track.retracted
        if track.confirmed:  # the latest sample: another object at a hand-over or a switch
            return True, gap, rel_v, rel_a, t, new or track.switched, track.retracted
        return True, use.gap_m, use.rel_speed_mps, use.rel_accel_mps2, use.time_s, False, False

    def _path_lead(self, now_s: float) -> tuple[bool, float, float, float, float, bool, bool]:
        """(valid, gap, rel speed, rel accel, sample time, another object, the object
        already confirmed by its own slot's reports) of the lead as this car's radar path
        finds it (the selected track, or the one-object message)."""
        if self._track_messages:
            sel = self.selection
            if sel is None or not sel.lead_valid:
                t = sel.sample_time_s if sel is not None else now_s
                return False, 0.0, 0.0, 0.0, t, False, False
            if not self._estimating:  # the selector's filter: its estimate at the scan
                rel_a = _clamp_accel(sel.rel_accel_mps2)
                t = sel.sample_time_s
                return True, sel.gap_m, sel.rel_speed_mps, rel_a, t, False, self._sample[5]
            gap, rel_v, rel_a, t, new, own = self._sample
            return True, gap, rel_v, _clamp_accel(rel_a), t, new, own
        values = self.receiver.inputs()
        valid = bool(values.get("lead_valid", False))
        t = self._lead_t_s if self._lead_t_s == self._lead_t_s else now_s
        if not valid:
            return False, 0.0, 0.0, 0.0, t, False, False
        gap = float(values.get("lead_gap_m", 0.0))
        rel_v = float(values.get("lead_rel_speed_mps", 0.0))
        if self._accel_from_bus:
            rel_a = float(values.get("lead_rel_accel_mps2", 0.0))
        elif self._filter is not None and not self._estimating:
            rel_a = self._filter.rel_accel_mps2
        else:
            rel_a = 0.0
        return True, gap, rel_v, _clamp_accel(rel_a), t, False, False

    def core_params(
        self, params: ControllerParams, given: frozenset[str] = frozenset()
    ) -> ControllerParams:
        """The core's parameters for this car (see the module docstring): unless the profile
        maps the lead's relative acceleration to a signal, or the configuration turns the
        estimator off, the core's estimator is told that the radar reports none
        (``accel_reported = false``) and, for the keys not in ``given`` (those the
        configuration sets), gets :data:`CAR_ESTIMATOR_DEFAULTS`; where the configuration
        leaves a noise or the accelerometer's low-pass at 0, the tracks'
        :data:`TRACK_GAP_STD_M`, :data:`TRACK_REL_SPEED_STD_MPS` and
        :data:`CAR_EGO_ACCEL_FILTER_S`. This stage then passes the radar's own samples."""
        est = params.estimator
        self._estimating = est.mode != "off" and not self._accel_from_bus
        self._filter = None
        if not self._estimating:
            return params
        car = {k: v for k, v in CAR_ESTIMATOR_DEFAULTS.items() if k not in given}
        est = replace(
            est,
            accel_reported=False,
            gap_std_m=est.gap_std_m or TRACK_GAP_STD_M,
            rel_speed_std_mps=est.rel_speed_std_mps or TRACK_REL_SPEED_STD_MPS,
            ego_accel_filter_s=est.ego_accel_filter_s or CAR_EGO_ACCEL_FILTER_S,
            **car,  # type: ignore[arg-type]
        )
        return replace(params, estimator=est)

    def inputs(self, now_s: float) -> Inputs:
        """The core's inputs at ``now_s``: latest accepted values and the fault flags.

        A cycle in which no frame was accepted, the fault flags and the lead are unchanged
        (most cycles: a 2 ms loop, a 20 Hz radar, 11-32 ms powertrain messages) reuses the
        last cycle's inputs and implausibility reason, a pure function of them; only the
        plausibility debounce runs."""
        if self._scan_pending and now_s - self._scan_t_s >= self._scan_gap:
            self._select(self._scan_t_s)  # a scan with slots missing: select on what came
        rx = self.receiver
        flags = rx.fault_flags(now_s)
        lead = self._lead(now_s)
        key = (rx.accepted, flags, lead)
        last = self._last
        if last is not None and last[0] == key:
            inputs, reason = last[1], last[2]
        else:
            inputs = self._build(flags, lead)
            reason = implausibility(inputs, flags & STALE_MASK, self._radius_m, self._params)
            self._last = (key, inputs, reason)
        if self._plausibility.update(reason, now_s):
            inputs = replace(inputs, fault_flags=flags | _IMPLAUSIBLE)
        return inputs

    def _build(
        self, flags: int, lead: tuple[bool, float, float, float, float, bool, bool]
    ) -> Inputs:
        v = self.receiver.inputs()
        valid, gap, rel_v, rel_a, lead_t, new_object, retracted = lead
        return Inputs(
            lead_valid=valid,
            gap_m=gap,
            rel_speed_mps=rel_v,
            rel_accel_mps2=rel_a,
            lead_sample_time_s=lead_t,
            ego_speed_mps=float(v.get("ego_speed_mps", 0.0)),
            ego_accel_mps2=float(v.get("ego_accel_mps2", 0.0)),
            brake_pressure_mpa=float(v.get("brake_pressure_mpa", 0.0)),
            road_grade_pct=float(v.get("road_grade_pct", 0.0)),
            wheel_speeds_radps=(
                float(v.get("wheel_speed_fl_radps", 0.0)),
                float(v.get("wheel_speed_fr_radps", 0.0)),
                float(v.get("wheel_speed_rl_radps", 0.0)),
                float(v.get("wheel_speed_rr_radps", 0.0)),
            ),
            drive_torque_nm=float(v.get("drive_torque_nm", 0.0)),
            accel_pedal_pct=float(v.get("accel_pedal_pct", 0.0)),
            brake_pedal=bool(v.get("brake_pedal", False)),
            aeb_switch_on=bool(v.get("aeb_switch_on", True)),
            fault_flags=flags,
            lead_new_object=new_object,
            lead_retracted=retracted,
        )

    def reconfigure(
        self,
        plausibility: PlausibilityParams,
        rolling_radius_m: float,
        lead_consistency: LeadConsistencyParams | None = None,
    ) -> None:
        """New plausibility margins and lead-consistency bounds from the next cycle on (the
        profile's own rolling radius stays: it is the car's)."""
        if lead_consistency is not None:
            self._lead_params = lead_consistency
        self._params = plausibility
        self._plausibility = PlausibilityFilter(plausibility, self._period_s)
        self._last = None  # the reason depends on the margins


def _clamp_accel(rel_accel_mps2: float) -> float:
    limit = _REL_ACCEL_LIMIT_MPS2
    return (
        limit if rel_accel_mps2 > limit else -limit if rel_accel_mps2 < -limit else rel_accel_mps2
    )
