"""The input stage: received frames -> the core's :class:`~aebd.core.types.Inputs`.

The receiver's monitor (CRC, counter, DLC, range, timeouts, error counts: FAULT_FLAGS bits
0-5 and 7) and the debounced plausibility check (bit 6) turn the latest accepted value of
each input message into one :class:`Inputs` per cycle. No I/O, no clock: frames come in
stamped with the caller's time.

The radar sample given to the core is the latest one only when it fits the lead's track
(:mod:`aebd.core.lead_consistency`: phantom braking from one forged or corrupted frame);
otherwise the track's last confirmed sample, or no lead.

Before a message has ever been received its values are neutral (no lead, standstill, no
pedal, AEB switch on). Until its timeout has passed since the first cycle it is "not yet
received" (ICD, Receiver: no lead, no braking, its stale bit clear, STANDBY); after that
its stale bit is set, so the core is in FAULT (or, for POWERTRAIN/DRIVER_INPUT, which do
not fault, works on those neutral values).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Final, Protocol

from aebd.codec import (
    AebDatabase,
    DecodeResult,
    DriverInput,
    EgoMotion,
    Powertrain,
    RadarLead,
    RxMonitor,
    WheelSpeeds,
)
from aebd.core.lead_consistency import EMPTY_TRACK, LeadConsistencyParams, LeadTrack, gate_lead
from aebd.core.params import ControllerParams
from aebd.core.plausibility import PlausibilityFilter, PlausibilityParams, implausibility
from aebd.core.types import Inputs
from aebd.icd import STALE_MASK, FaultFlags

_IMPLAUSIBLE: Final = int(FaultFlags.IMPLAUSIBLE)
#: The radar behind RADAR_LEAD where ``[estimator]`` does not say (issue 24: the daemon's
#: defaults assume a real radar; docs/algorithm.md 10): 50 ms old on arrival (the frame has
#: no timestamp), one-sigma noise 0.05 m, 0.05 m/s and 0.1 m/s^2. The estimator then runs
#: (``mode = "auto"``). The simulator declares its own radar (hil_sim.scenario).
ICD_RADAR_DEFAULTS: Final[dict[str, float]] = {
    "latency_s": 0.05,
    "gap_std_m": 0.05,
    "rel_speed_std_mps": 0.05,
    "rel_accel_std_mps2": 0.1,
}
#: An exact radar, declared (the simulator's default one): those four keys at 0.
EXACT_ICD_RADAR: Final[dict[str, float]] = dict.fromkeys(ICD_RADAR_DEFAULTS, 0.0)

_NO_RADAR: Final = RadarLead(lead_valid=False, gap_m=0.0, rel_speed_mps=0.0, rel_accel_mps2=0.0)
_NO_WHEELS: Final = WheelSpeeds(fl_radps=0.0, fr_radps=0.0, rl_radps=0.0, rr_radps=0.0)
_NO_EGO: Final = EgoMotion(
    speed_mps=0.0, accel_mps2=0.0, brake_pressure_mpa=0.0, road_grade_pct=0.0
)
_NO_PT: Final = Powertrain(drive_torque_nm=0.0, accel_pedal_pct=0.0)
_NO_DRIVER: Final = DriverInput(brake_pedal=False, aeb_switch_on=True)


class Frame(Protocol):
    """A received frame: :class:`~aebd.codec.CanFrame` from the bus, or a log's frame."""

    @property
    def arbitration_id(self) -> int: ...

    @property
    def data(self) -> bytes: ...


class InputStage:
    """Monitor + plausibility for one daemon; see the module docstring."""

    __slots__ = (
        "_lead_params",
        "_params",
        "_period_s",
        "_plausibility",
        "_radius_m",
        "frames_accepted",
        "lead_track",
        "monitor",
        "radar_samples",
    )

    def __init__(
        self,
        db: AebDatabase,
        radar_period_s: float,
        plausibility: PlausibilityParams,
        rolling_radius_m: float,
        lead_consistency: LeadConsistencyParams | None = None,
        control_period_s: float = 0.002,
    ) -> None:
        self.monitor = RxMonitor(db, radar_period_s=radar_period_s)
        self._period_s = control_period_s  # the plausibility debounce's period
        self._lead_params = lead_consistency or LeadConsistencyParams()
        self.lead_track: LeadTrack = EMPTY_TRACK
        self._params = plausibility
        self._radius_m = rolling_radius_m
        self._plausibility = PlausibilityFilter(plausibility, self._period_s)
        self.frames_accepted = 0
        #: radar samples completed so far: each accepted RADAR_LEAD (the event trigger)
        self.radar_samples = 0

    @property
    def implausible_reason(self) -> str | None:
        """The last implausibility seen (kept while bit 6 is set)."""
        return self._plausibility.reason

    def on_frame(self, frame: Frame, now_s: float, role: str = "") -> DecodeResult:
        """One received frame, stamped ``now_s`` (the caller's clock); the ICD bus is one
        channel, so ``role`` is not looked at."""
        res = self.monitor.on_frame(frame.arbitration_id, frame.data, now_s)
        msg = res.message
        if msg is not None:
            self.frames_accepted += 1
            if isinstance(msg, RadarLead):
                self.radar_samples += 1
        return res

    def inputs(self, now_s: float) -> Inputs:
        """The core's inputs at ``now_s``: latest accepted values and the fault flags."""
        mon = self.monitor
        radar = mon.latest(RadarLead) or _NO_RADAR
        wheels = mon.latest(WheelSpeeds) or _NO_WHEELS
        ego = mon.latest(EgoMotion) or _NO_EGO
        pt = mon.latest(Powertrain) or _NO_PT
        driver = mon.latest(DriverInput) or _NO_DRIVER
        lead_t = mon.latest_time_s(RadarLead)
        flags = mon.fault_flags(now_s)
        retracted = False
        if lead_t is not None:
            track, use = gate_lead(
                self._lead_params,
                self.lead_track,
                radar.lead_valid,
                radar.gap_m,
                radar.rel_speed_mps,
                radar.rel_accel_mps2,
                lead_t,
            )
            self.lead_track = track
            retracted = track.retracted
            if radar.lead_valid and not track.confirmed:  # not this sample: the track's last
                if use is None:
                    radar = _NO_RADAR
                else:
                    lead_t = use.time_s
                    radar = RadarLead(True, use.gap_m, use.rel_speed_mps, use.rel_accel_mps2)
        inputs = Inputs(
            lead_valid=radar.lead_valid,
            gap_m=radar.gap_m,
            rel_speed_mps=radar.rel_speed_mps,
            rel_accel_mps2=radar.rel_accel_mps2,
            lead_sample_time_s=lead_t if lead_t is not None else now_s,
            ego_speed_mps=ego.speed_mps,
            ego_accel_mps2=ego.accel_mps2,
            brake_pressure_mpa=ego.brake_pressure_mpa,
            road_grade_pct=ego.road_grade_pct,
            wheel_speeds_radps=(wheels.fl_radps, wheels.fr_radps, wheels.rl_radps, wheels.rr_radps),
            drive_torque_nm=pt.drive_torque_nm,
            accel_pedal_pct=pt.accel_pedal_pct,
            brake_pedal=driver.brake_pedal,
            aeb_switch_on=driver.aeb_switch_on,
            fault_flags=flags,
            lead_retracted=retracted,
        )
        reason = implausibility(inputs, flags & STALE_MASK, self._radius_m, self._params)
        out_of_range = mon.pop_out_of_range()  # a discarded frame's values: implausible too
        if reason is None and out_of_range is not None:
            reason = f"out_of_range:{out_of_range}"
        if self._plausibility.update(reason, now_s):
            inputs = replace(inputs, fault_flags=flags | _IMPLAUSIBLE)
        return inputs

    def core_params(
        self, params: ControllerParams, given: frozenset[str] = frozenset()
    ) -> ControllerParams:
        """The core's parameters as configured: the ICD bus's radar is what ``[estimator]``
        says it is; for the keys of :data:`ICD_RADAR_DEFAULTS` it does not set (not in
        ``given``), a real radar's. A radar declared exact (the four at 0, the simulator's:
        ``mode = "auto"``) bypasses the estimator."""
        unset = {k: v for k, v in ICD_RADAR_DEFAULTS.items() if k not in given}
        if not unset:
            return params
        return replace(params, estimator=replace(params.estimator, **unset))  # type: ignore[arg-type]

    def reset(self) -> None:
        """Forget every input (time went backwards: a new run)."""
        self.monitor.reset()
        self.lead_track = EMPTY_TRACK
        self._plausibility = PlausibilityFilter(self._params, self._period_s)

    def reconfigure(
        self,
        plausibility: PlausibilityParams,
        rolling_radius_m: float,
        lead_consistency: LeadConsistencyParams | None = None,
    ) -> None:
        """New plausibility margins, rolling radius and lead-consistency bounds from the
        next cycle on."""
        if lead_consistency is not None:
            self._lead_params = lead_consistency
        self._params = plausibility
        self._radius_m = rolling_radius_m
        self._plausibility = PlausibilityFilter(plausibility, self._period_s)
