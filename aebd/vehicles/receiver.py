"""The receiver's bookkeeping for a profile's messages, with the ICD's rules per message.

Per message the profile reads (docs/icd.md "End-to-end protection", aebd.codec.monitor):
a frame with a wrong checksum or length is discarded and is one error; counters are checked
by :class:`aebd.codec.e2e.CounterTrack` (sequence modulo the message's own modulo, error
count capped at ten, invalid at five until back at zero); a message is stale after
``min(10 * period_s, 100 ms)`` without an accepted frame. What a scheme cannot check (no
checksum, no counter) is accepted: docs/e2e.md lists, per message, what stays undetectable.

**Radar tracks are one group.** The messages of ``[radar_tracks]`` (Toyota's 16 TRACK_A)
are the slots of one track list, sent as a burst per scan. Each slot keeps the rules above
on its own (its counter, its error count, invalid at five: bit 5), but staleness is the
group's: the radar is stale when no slot of it has had an accepted frame for
``min(10 * period_s, 100 ms)``. A slot missing from a scan (a lost frame; or the next
frame of that slot, whose counter then jumps: a counter error, its values not used) only
means that slot has no track in that scan; :meth:`ProfileReceiver.tracks` leaves a slot
out once its own timeout has passed.

``fault_flags`` sets the ICD's FAULT_FLAGS bits from the messages behind each input group:
bit 0 lead (the radar-track group, or the lead's message, stale), bit 1 wheel speeds,
bit 2 ego motion (speed, acceleration, brake pressure, grade), bit 3 powertrain (torque,
pedal), bit 4 driver input (brake pedal, AEB switch), bit 5 any message invalid, bit 7 a
frame with the id of one of our outputs that we did not send (only when transmitting; in
shadow mode the car's own ECU sends those ids). Start-up (ICD, Receiver): an input never
received is "not yet received", not stale, until its timeout has passed since the first
``fault_flags`` query (the runtime's first control cycle). Time is passed in, never read.

**Per cycle it is cheap.** The bookkeeping is done as frames arrive: each stale timer (a
message with a stale bit, or the track group) is refreshed by its accepted frames, the
number of invalid messages is kept up to date, and ``fault_flags`` walks the timers only
once the earliest deadline has passed (or a stale timer has been refreshed); otherwise it
is a comparison. :meth:`ProfileReceiver.inputs` is a live view (a ``Mapping``, read-only by
its type), not a copy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

from aebd.codec.e2e import CounterTrack, Verdict
from aebd.icd import STALE_CAP_S, STALE_PERIODS

from .codec import DecodedFrame, FrameStatus, ProfileCodec, TrackValues
from .profile import INPUTS

_TOL_S: Final = 1e-9
#: A timer's deadline for the cheap check is this much early: the exact check
#: ``now - last < timeout - tol`` decides, the early deadline only skips it safely.
_EARLY_S: Final = 1e-6
_INF: Final = float("inf")
_IMPERSONATION_BIT: Final = 1 << 7
_INVALID_BIT: Final = 1 << 5
#: FAULT_FLAGS stale bit of each input (the ICD message that carries it on the ICD bus).
STALE_BIT_OF_INPUT: Final[dict[str, int]] = {
    "lead_valid": 1 << 0,
    "lead_gap_m": 1 << 0,
    "lead_rel_speed_mps": 1 << 0,
    "lead_rel_accel_mps2": 1 << 0,
    "wheel_speed_fl_radps": 1 << 1,
    "wheel_speed_fr_radps": 1 << 1,
    "wheel_speed_rl_radps": 1 << 1,
    "wheel_speed_rr_radps": 1 << 1,
    "ego_speed_mps": 1 << 2,
    "ego_accel_mps2": 1 << 2,
    "brake_pressure_mpa": 1 << 2,
    "road_grade_pct": 1 << 2,
    "drive_torque_nm": 1 << 3,
    "accel_pedal_pct": 1 << 3,
    "brake_pedal": 1 << 4,
    "aeb_switch_on": 1 << 4,
}


@dataclass(frozen=True, slots=True)
class Received:
    """What became of one frame: ``accepted`` when its values were used."""

    frame: DecodedFrame
    verdict: Verdict | None  # None: not a message of the profile
    accepted: bool


class _Timer:
    """One stale timer: a message with a stale bit, or the radar-track group."""

    __slots__ = ("bits", "flagged", "last_s", "since_s", "timeout_s")

    def __init__(self, timeout_s: float, bits: int) -> None:
        self.timeout_s = timeout_s
        self.bits = bits
        self.last_s: float | None = None
        self.since_s: float | None = None  # the first cycle: "not yet received" is aged from it
        self.flagged = True  # stale in the flags last computed (nothing received yet)

    def ref_s(self) -> float | None:
        """The time its age counts from: the last accepted frame, else the first cycle."""
        t = self.last_s
        return self.since_s if t is None else t

    def stale(self, now_s: float) -> bool:
        t = self.ref_s()
        return t is None or not now_s - t < self.timeout_s - _TOL_S  # NaN: stale


class _Message:
    __slots__ = ("dlc_errors", "frames_ok", "last_s", "name", "timeout_s", "timer", "track")

    def __init__(
        self, name: str, timeout_s: float, modulo: int | None, timer: _Timer | None
    ) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.timer = timer  # the stale timer its accepted frames refresh, if any
        self.track = CounterTrack(modulo)
        self.last_s: float | None = None
        self.frames_ok = 0
        self.dlc_errors = 0

    def stale(self, now_s: float, start_s: float | None = None) -> bool:
        """Stale at ``now_s``; never received, it is aged from ``start_s`` (None: stale)."""
        t = self.last_s
        if t is None:
            t = start_s
        return t is None or not now_s - t < self.timeout_s - _TOL_S  # NaN: stale


class ProfileReceiver:
    """Receiver state of every message a profile reads; see the module docstring."""

    def __init__(
        self, codec: ProfileCodec, transmitting: bool = False, impersonation_hold_s: float = 1.0
    ) -> None:
        self.codec = codec
        profile = codec.profile
        bits_of: dict[str, int] = {}
        for name, spec in profile.inputs.items():
            if spec.message is not None:
                bits_of[spec.message] = bits_of.get(spec.message, 0) | STALE_BIT_OF_INPUT.get(
                    name, 0
                )
        tracks = profile.radar_tracks
        slots = frozenset(tracks.message_names()) if tracks is not None else frozenset()
        group: _Timer | None = None
        self._timers: list[_Timer] = []
        self._by_name: dict[str, _Message] = {}
        for key, name in codec.received_messages().items():
            period_s = profile.messages[name].period_s
            protection = codec.protection_of(*key)
            modulo = None if protection is None else protection.counter_modulo
            timeout_s = min(STALE_PERIODS * period_s, STALE_CAP_S)
            timer: _Timer | None = None
            if name in slots:
                if group is None:  # the group's timeout: its slots share one period
                    group = _Timer(timeout_s, 1 | bits_of.get(name, 0))
                    self._timers.append(group)
                timer = group
            elif bits_of.get(name, 0):
                timer = _Timer(timeout_s, bits_of[name])
                self._timers.append(timer)
            self._by_name[name] = _Message(name, timeout_s, modulo, timer)
        self._group = group
        self._own = codec.output_ids() if transmitting else frozenset()
        self._hold_s = impersonation_hold_s
        self._last_impersonation_s: float | None = None
        self._inputs: dict[str, float | bool] = {
            n: (bool(s.constant) if INPUTS[n].kind == "bool" else s.constant)
            for n, s in profile.inputs.items()
            if s.constant is not None
        }
        self._tracks: dict[int, tuple[TrackValues, _Message]] = {}
        self.accepted = 0  # frames accepted so far (inputs() changes only with it)
        self._invalid = 0  # messages invalid now
        self._stale_flags = 0  # of the timers, when last walked
        self._walk_s = _INF  # the time of the last walk: the flags hold from then ...
        self._check_s = -_INF  # ... until this (no timer can be stale before it)
        self._start_s: float | None = None  # the first fault_flags query: the first cycle

    def on_frame(self, role: str, frame_id: object, data: object, now_s: float) -> Received:
        """Check one received frame and do the bookkeeping; never raises."""
        frame = self.codec.decode(role, frame_id, data)
        if frame.status is FrameStatus.NOT_USED:
            if (role, frame_id) in self._own:
                self._last_impersonation_s = now_s
            return Received(frame, None, False)
        name = frame.message
        if name is None:  # unreachable: only a NOT_USED frame has no message
            return Received(frame, None, False)
        m = self._by_name[name]  # the codec found the message: no second (role, id) lookup
        ct = m.track
        was_valid = ct.valid
        if frame.status is FrameStatus.BAD_DLC:
            m.dlc_errors += 1
            verdict = ct.on_frame(False, None)
        else:
            verdict = ct.on_frame(frame.status is FrameStatus.OK, frame.counter)
        if ct.valid is not was_valid:
            self._invalid += -1 if ct.valid else 1
        if verdict is not Verdict.OK:
            return Received(frame, verdict, False)
        m.frames_ok += 1
        self.accepted += 1
        m.last_s = now_s
        timer = m.timer
        if timer is not None:
            timer.last_s = now_s
            if timer.flagged:
                self._check_s = -_INF  # it was stale: the flags must be walked again
            else:
                deadline = now_s + timer.timeout_s - _TOL_S - _EARLY_S
                if not deadline >= self._check_s:  # time went back (NaN: walk next time)
                    self._check_s = deadline if deadline == deadline else -_INF
        self._inputs.update(frame.values)
        if frame.track is not None:
            self._tracks[frame.track.index] = (frame.track, m)
        return Received(frame, verdict, True)

    def inputs(self) -> Mapping[str, float | bool]:
        """The latest accepted value of every input (constants from the start): a live
        view, updated by every accepted frame, not a copy; read-only by its type."""
        return self._inputs

    def tracks(self, now_s: float) -> list[TrackValues]:
        """The latest accepted frame of each radar track whose own slot is not stale."""
        return [t for _i, (t, m) in sorted(self._tracks.items()) if not m.stale(now_s)]

    def is_stale(self, message: str, now_s: float) -> bool:
        return self._by_name[message].stale(now_s, self._start_s)

    def tracks_stale(self, now_s: float) -> bool:
        """Whether the radar-track group is stale (no slot's frame within the timeout);
        False for a profile without tracks."""
        return self._group is not None and self._group.stale(now_s)

    def is_valid(self, message: str) -> bool:
        return self._by_name[message].track.valid

    def timeout_s(self, message: str) -> float:
        return self._by_name[message].timeout_s

    def fault_flags(self, now_s: float) -> int:
        if self._start_s is None and now_s == now_s and abs(now_s) < _INF:
            self._start_s = now_s  # the first cycle: the start-up window begins
            for timer in self._timers:
                timer.since_s = now_s
            self._check_s = -_INF
        if not self._walk_s <= now_s < self._check_s:  # a deadline passed, time went
            self._walk(now_s)  # back, or NaN: walk the timers
        flags = self._stale_flags
        if self._invalid:
            flags |= _INVALID_BIT
        t = self._last_impersonation_s
        if t is not None and not now_s - t >= self._hold_s:
            flags |= _IMPERSONATION_BIT
        return flags

    def _walk(self, now_s: float) -> None:
        flags = 0
        check_s = _INF
        for timer in self._timers:
            if timer.stale(now_s):
                timer.flagged = True
                flags |= timer.bits
            else:
                timer.flagged = False
                t = timer.ref_s()
                assert t is not None  # not stale
                deadline = t + timer.timeout_s - _TOL_S - _EARLY_S
                if deadline < check_s:
                    check_s = deadline
        self._stale_flags = flags
        self._walk_s = now_s
        self._check_s = check_s if now_s == now_s else -_INF  # NaN: walk again next time

    def counts(self, message: str) -> dict[str, int]:
        """frames_ok, checksum_errors, counter_errors, dlc_errors, error_count of a message."""
        m = self._by_name[message]
        return {
            "frames_ok": m.frames_ok,
            "checksum_errors": m.track.checksum_errors - m.dlc_errors,
            "counter_errors": m.track.counter_errors,
            "dlc_errors": m.dlc_errors,
            "error_count": m.track.error_count,
        }
