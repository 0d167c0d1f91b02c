"""The control cycle: input stage + ``core.step`` + output stage. No I/O, no clock.

``on_frame(frame, now_s, role)`` feeds a received frame (stamped by the caller, from the
channel ``role``) to the input stage; ``run(now_s, send_status, overruns)`` builds the
core's inputs, calls :func:`aebd.core.step` and encodes the command (always) and the status
(when asked) through the output stage. The stages are the ICD bus's
(:mod:`aebd.runtime.inputs`, :mod:`aebd.runtime.outputs`: AEB_BRAKE_CMD and AEB_STATUS),
or a real car's through its profile (:mod:`aebd.runtime.vehicle_inputs`,
:mod:`aebd.runtime.vehicle_outputs`; :func:`vehicle_stages`). State and fault-flag
changes are kept as events (:mod:`aebd.runtime.events`) for the loop to log. Live, lockstep
and replay runs use it alike: the same frames at the same times give the same output
frames, byte for byte.

The stages and the core count time from the first time the cycle is given, in whole
microseconds (:meth:`ControlCycle.core_time_s`), not in the caller's clock: the daemon's
monotonic clock is an epoch time near 1.8e9 s, whose doubles are 0.24 us apart, and a log
that stores times relative to its start (.asc) would otherwise replay with time differences
0.2 us off the live run's, enough to move a commanded pressure across a 0.01 MPa step now
and then. Counted from the run's own start, the same frames give the same outputs whatever
the clock's origin. Events and the observer keep the caller's clock.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Final, Protocol

from aebd.codec import AebDatabase, CanFrame, RxMonitor
from aebd.config import AebdConfig
from aebd.core import ControllerParams, ControllerState, initial_state, step
from aebd.core.lead_consistency import LeadConsistencyParams
from aebd.core.plausibility import PlausibilityParams
from aebd.core.types import Inputs, Outputs
from aebd.icd import AebMode, AebState, FaultFlags
from aebd.runtime.events import CycleEvent, FaultChange, StateChange
from aebd.runtime.inputs import Frame, InputStage
from aebd.runtime.outputs import OutputStage

_IMPLAUSIBLE: Final = int(FaultFlags.IMPLAUSIBLE)

#: The control core's signature: (params, state, inputs, now_s) -> (state, outputs).
CoreStep = Callable[
    [ControllerParams, ControllerState, Inputs, float], tuple[ControllerState, Outputs]
]

#: Events kept for :meth:`ControlCycle.pop_events` if nobody pops them (replay).
MAX_PENDING_EVENTS: Final = 1024


class InputStageLike(Protocol):
    """What the cycle needs of an input stage (the ICD's, or a car profile's)."""

    @property
    def implausible_reason(self) -> str | None: ...

    @property
    def frames_accepted(self) -> int: ...

    @property
    def radar_samples(self) -> int: ...

    def on_frame(self, frame: Frame, now_s: float, role: str) -> object: ...

    def inputs(self, now_s: float) -> Inputs: ...

    def reset(self) -> None: ...

    def core_params(
        self, params: ControllerParams, given: frozenset[str] = frozenset()
    ) -> ControllerParams: ...

    def reconfigure(
        self,
        plausibility: PlausibilityParams,
        rolling_radius_m: float,
        lead_consistency: LeadConsistencyParams | None = None,
    ) -> None: ...


class OutputStageLike(Protocol):
    """What the cycle needs of an output stage (the ICD's, or a car profile's)."""

    bad_outputs: int
    role: str  # the channel role the outputs go on ("": the ICD bus, one channel)

    def command_frames(self, out: Outputs) -> list[CanFrame]: ...

    def status(self, out: Outputs, fault_flags: int, overruns: int) -> CanFrame | None: ...

    def zero_frames(self) -> list[CanFrame]: ...


@dataclass(frozen=True, slots=True)
class CycleCounters:
    cycles: int
    frames_in: int
    frames_accepted: int
    tx_frames: int
    overruns: int
    core_errors: int


class ControlCycle:
    """Input stage, core and output stage of one daemon; see the module docstring."""

    def __init__(
        self,
        config: AebdConfig,
        db: AebDatabase,
        core_step: CoreStep = step,
        *,
        stages: tuple[InputStageLike, OutputStageLike] | None = None,
    ) -> None:
        """``core_step``: the control core, :func:`aebd.core.step` (a test may give a
        misbehaving one: the cycle must survive it). ``stages``: a car profile's input and
        output stages (:func:`vehicle_stages`); None, the ICD bus's."""
        self._db = db
        self._step = core_step
        self._config = config
        if stages is None:
            self._in: InputStageLike = InputStage(
                db,
                config.inputs.radar_period_s,
                config.plausibility,
                config.controller.vehicle.rolling_radius_m,
                config.lead_consistency,
                config.controller.algorithm.control_period_s,
            )
            self._out: OutputStageLike = OutputStage(db)
        else:
            self._in, self._out = stages
        self._params = self._in.core_params(config.controller, config.estimator_keys)
        self._state = initial_state(self._params)
        self.last_outputs: Outputs | None = None
        self.last_inputs: Inputs | None = None
        self.fault_flags = 0
        self._overruns = 0
        self._events: deque[CycleEvent] = deque(maxlen=MAX_PENDING_EVENTS)
        self._cycles = self._frames_in = self._tx = self._core_errors = 0
        #: called as ``observer(now_s, cycle)`` after every cycle (telemetry; None: nothing)
        self.observer: Callable[[float, ControlCycle], None] | None = None
        #: the caller's time the core's clock counts from (the first one given; None: none yet)
        self._origin_s: float | None = None

    def core_time_s(self, now_s: float) -> float:
        """``now_s`` (the caller's clock) as the stages and the core see it: seconds since
        the first time given to this cycle, rounded to the microsecond (see the module
        docstring). The first call sets the origin; :meth:`reset` clears it."""
        origin = self._origin_s
        if origin is None:
            self._origin_s = origin = now_s
        return round((now_s - origin) * 1_000_000) / 1_000_000

    @property
    def config(self) -> AebdConfig:
        return self._config

    @property
    def params(self) -> ControllerParams:
        """The core's parameters as the input stage made them from the configuration (the
        radar's defaults filled in: ``[estimator]``, docs/algorithm.md 10)."""
        return self._params

    @property
    def db(self) -> AebDatabase:
        return self._db

    @property
    def monitor(self) -> RxMonitor:
        """The ICD receiver's monitor (statistics and tests; the cycle owns it)."""
        stage = self._in
        if not isinstance(stage, InputStage):
            raise AttributeError("a vehicle profile's cycle has no ICD monitor (see .inputs)")
        return stage.monitor

    @property
    def core_inputs(self) -> Inputs | None:
        """The last cycle's inputs as the core used them: with the lead-state estimator's
        lead (gap, relative speed and acceleration at the cycle) where it ran, else
        :attr:`last_inputs` (traces: the values TTC* was computed from)."""
        used = self._state.lead_inputs
        return used if used is not None else self.last_inputs

    @property
    def tx_role(self) -> str:
        """The channel role the outputs go on (a car profile's command channel; ``""`` on
        the ICD bus, which is one channel)."""
        return self._out.role

    @property
    def inputs(self) -> InputStageLike:
        """The input stage (statistics and tests; the cycle owns it)."""
        return self._in

    @property
    def radar_samples(self) -> int:
        """Radar samples the input stage has completed so far (a RADAR_LEAD, a track scan,
        an SCC11): the event-triggered loop runs a cycle when this moves."""
        return self._in.radar_samples

    @property
    def has_events(self) -> bool:
        """Whether :meth:`pop_events` has something (cheap check for the hot loop)."""
        return bool(self._events)

    def on_frame(self, frame: Frame, now_s: float, role: str = "") -> object:
        """Give one received frame (stamped ``now_s``, the caller's clock; from channel
        ``role``, which the ICD bus does not need) to the input stage."""
        self._frames_in += 1
        return self._in.on_frame(frame, self.core_time_s(now_s), role)

    def run(self, now_s: float, send_status: bool, overruns: int) -> list[CanFrame]:
        """One control cycle at ``now_s``; AEB_BRAKE_CMD, then AEB_STATUS if ``send_status``
        (reporting ``overruns``, the loop's missed deadlines so far)."""
        t_s = self.core_time_s(now_s)
        inputs = self._in.inputs(t_s)
        flags = inputs.fault_flags
        try:
            state, out = self._step(self._params, self._state, inputs, t_s)
        except Exception as err:
            self._core_errors += 1
            state = self._state
            out = Outputs(
                0.0,
                False,
                AebMode.NONE,
                AebState.FAULT,
                math.inf,
                False,
                f"fault:core_error:{type(err).__name__}",
            )
        self._state = state
        self._note_changes(now_s, out, flags)
        self.last_outputs = out
        self.last_inputs = inputs
        self.fault_flags = flags
        self._overruns = overruns
        self._cycles += 1
        stage = self._out
        bad_before = stage.bad_outputs
        frames = stage.command_frames(out)
        self._core_errors += stage.bad_outputs - bad_before
        if send_status:
            status = stage.status(out, flags, overruns)
            if status is not None:
                frames.append(status)
        self._tx += len(frames)
        if self.observer is not None:
            self.observer(now_s, self)
        return frames

    def _note_changes(self, now_s: float, out: Outputs, flags: int) -> None:
        prev = self.last_outputs
        reason = self._in.implausible_reason
        detail = f"implausible={reason}" if flags & _IMPLAUSIBLE and reason else ""
        if prev is not None and flags != self.fault_flags:
            self._events.append(FaultChange(now_s, self.fault_flags, flags, detail))
        if prev is None or prev.state is not out.state:
            previous = prev.state if prev is not None else None
            self._events.append(
                StateChange(now_s, previous, out.state, out.ttc_star_s, out.reason, flags, detail)
            )

    def shutdown_frames(self, overruns: int | None = None) -> list[CanFrame]:
        """The last words: a zero command (BRAKE_REQ_ACTIVE 0, mode NONE) and a status
        (reporting ``overruns``; None: those of the last cycle)."""
        if overruns is not None:
            self._overruns = overruns
        frames = self._out.zero_frames()
        if self.last_outputs is not None:
            status = self._out.status(self.last_outputs, self.fault_flags, self._overruns)
            if status is not None:
                frames.append(status)
        self._tx += len(frames)
        return frames

    def reset(self) -> None:
        """Forget all inputs and the controller state (time went backwards: a new run).

        The transmit counters carry on, as a receiver of our frames expects.
        """
        self._in.reset()
        self._state = initial_state(self._params)
        self.last_outputs = None
        self.last_inputs = None
        self.fault_flags = 0
        self._origin_s = None

    def pop_events(self) -> list[CycleEvent]:
        """State and fault-flag changes since the last call, oldest first (at most the
        last :data:`MAX_PENDING_EVENTS`)."""
        events = list(self._events)
        self._events.clear()
        return events

    def counters(self) -> CycleCounters:
        return CycleCounters(
            self._cycles,
            self._frames_in,
            self._in.frames_accepted,
            self._tx,
            self._overruns,
            self._core_errors,
        )

    def reconfigure(self, config: AebdConfig) -> list[str]:
        """Adopt a reloaded configuration between cycles; return what needs a restart.

        Controller parameters and plausibility margins take effect at the next cycle (the
        controller state is kept); the bus section, the radar period and the monotonic loop's
        trigger need a restart.
        """
        notes: list[str] = []
        if config.bus != self._config.bus:
            notes.append("[bus] changes take effect after a restart")
        running = self._config.runtime.trigger
        if config.runtime.trigger != running:
            notes.append("[runtime] trigger takes effect after a restart")
            config = replace(config, runtime=replace(config.runtime, trigger=running))
        if config.inputs != self._config.inputs:
            notes.append("[inputs] changes take effect after a restart")
            config = replace(config, inputs=self._config.inputs)
        self._config = config
        self._params = self._in.core_params(config.controller, config.estimator_keys)
        self._in.reconfigure(
            config.plausibility,
            config.controller.vehicle.rolling_radius_m,
            config.lead_consistency,
        )
        return notes
