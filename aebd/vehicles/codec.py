"""A car's frames through its profile: decoded into the controller's SI inputs, and the brake
command encoded in the car's terms with the car's counter and checksum.

:class:`ProfileCodec` is built once from a profile and its DBCs; per message it pre-computes
integer bit tables (:mod:`aebd.vehicles.bits`), so that no cantools call happens per frame.
:meth:`ProfileCodec.decode` never raises: whatever the bytes, the answer is a
:class:`DecodedFrame` with a status. Conversions (docs/vehicles.md):

- an input: ``si = mean(signal physical values * unit factor) * scale + offset``; a wheel
  speed in km/h becomes rad/s through ``params.rolling_radius_m``; true/false inputs are
  ``physical != 0`` (inverted with ``invert``);
- a radar track's field: ``si = physical * unit factor * scale`` (the field's ``scale``,
  e.g. -1 for Toyota's LAT_DIST, positive to the right where aebd's lateral is positive
  to the left); :meth:`ProfileCodec.encode_sensor` divides by the same factor;
- the command, from the paper's brake pressure P (MPa): ``pressure`` P; ``force_n``
  F = 4 G P / r (G = ``brake_gain_nm_per_mpa`` per wheel, r = ``rolling_radius_m``);
  ``decel_mps2`` a = F / m (m = ``mass_kg``); the magnitude clamped to the output's
  ``limit``, negative for braking where ``direction = "negative"``, and 0 while no braking
  is requested (``pressure`` sends the command's P as it is, as the ICD encoder does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Final

from aebd.codec.dbc_load import LoadedDbc
from aebd.codec.e2e import Protection, protection_for
from aebd.codec.messages import AebBrakeCmd, AebStatus

from . import units
from .bits import BitField, bit_field
from .check import load_profile_dbcs, signal_range
from .profile import INPUTS, TRACK_FIELDS, OutputSpec, VehicleProfile


class FrameStatus(Enum):
    OK = "ok"
    NOT_USED = "not_used"  # an id the profile does not use on this channel
    BAD_DLC = "bad_dlc"
    BAD_CHECKSUM = "bad_checksum"


@dataclass(frozen=True, slots=True)
class TrackValues:
    """One radar track as the car's radar gave it, SI (selection is the controller's)."""

    index: int
    gap_m: float
    lateral_m: float
    rel_speed_mps: float
    valid: bool
    new_track: bool


@dataclass(frozen=True, slots=True)
class DecodedFrame:
    """``values``: input name -> SI value of the inputs this message carries (only when
    ``status`` is OK); ``counter`` whenever the checksum was good and the message has one."""

    status: FrameStatus
    message: str | None
    counter: int | None = None
    values: Mapping[str, float | bool] = field(default_factory=dict)
    track: TrackValues | None = None
    detail: str = ""


@dataclass(frozen=True, slots=True)
class _Input:
    name: str
    fields: tuple[BitField, ...]
    factor: float  # unit factor to SI
    scale: float
    offset: float
    boolean: bool
    invert: bool


@dataclass(frozen=True, slots=True)
class _RxMessage:
    name: str
    role: str
    frame_id: int
    dlc: int
    protection: Protection
    inputs: tuple[_Input, ...]
    track_index: int | None
    track_fields: Mapping[str, tuple[BitField, float]]  # field -> (bits, unit factor * scale)
    needs_le: bool
    needs_be: bool


@dataclass(frozen=True, slots=True)
class _TxSignal:
    bits: BitField
    lo: int  # raw clamp
    hi: int


@dataclass(frozen=True, slots=True)
class _TxMessage:
    role: str
    name: str
    frame_id: int
    dlc: int
    is_extended: bool
    protection: Protection
    signals: Mapping[str, _TxSignal]


@dataclass(frozen=True, slots=True)
class DecodedCommand:
    """A brake command read back from one output message (the brake system's side):
    ``pressure_mpa`` is the paper's P that the command stands for (the clamped value, not
    the one before the limit), ``mode`` the AEB mode where the message carries one."""

    output: str
    status: FrameStatus
    pressure_mpa: float = 0.0
    active: bool = False
    mode: int | None = None
    counter: int | None = None


@dataclass(frozen=True, slots=True)
class EncodedFrame:
    """A frame to send on channel ``role``."""

    role: str
    message: str
    frame_id: int
    data: bytes
    is_extended: bool = False


_NOT_USED: Final = DecodedFrame(FrameStatus.NOT_USED, None, detail="not used by the profile")


def command_value_si(spec: OutputSpec, profile: VehicleProfile, cmd: AebBrakeCmd) -> float:
    """The command of ``spec``'s kind in SI (signed by ``direction``, clamped to ``limit``)."""
    p = float(cmd.pressure_req_mpa)
    if spec.kind == "pressure":
        value = p
    elif not cmd.brake_req_active:
        return 0.0
    else:
        params = profile.params
        value = params.brake_torque_nm_per_mpa * p / params.rolling_radius_m
        if spec.kind == "decel_mps2":
            value /= params.mass_kg
    value = min(max(value, 0.0), spec.limit)
    return -value if spec.direction == "negative" and value else value


class ProfileCodec:
    """Decoding and encoding through one profile; counters of the sent messages inside."""

    def __init__(
        self, profile: VehicleProfile, dbcs: Mapping[str, LoadedDbc] | None = None
    ) -> None:
        self.profile = profile
        self.dbcs = dict(dbcs) if dbcs is not None else load_profile_dbcs(profile)
        self._rx: dict[tuple[str, int], _RxMessage] = {}
        # the same, per role then id: the per-frame lookups build no (role, id) tuple
        self._rx_by_role: dict[str, dict[int, _RxMessage]] = {}
        self._tx: dict[str, _TxMessage] = {}
        self._next_counter: dict[str, int] = {}
        self._sensor_tx: dict[str, _TxMessage] = {}  # the car's side (a simulator)
        self._sensor_counter: dict[str, int] = {}
        self._cmd_key: tuple[float, bool, int] | None = None  # the last command's payloads
        self._cmd_payloads: list[tuple[_TxMessage, bytes]] = []
        self._build_rx()
        for spec in profile.outputs.values():
            self._tx_message(spec.message)
        if profile.status is not None:
            self._tx_message(profile.status.message)

    # -- tables -------------------------------------------------------------------------

    def _dbc_message(self, name: str) -> Any:
        spec = self.profile.messages[name]
        return self.dbcs[spec.channel].db.get_message_by_name(name)

    def _fields(self, msg: Any, names: tuple[str, ...]) -> tuple[BitField, ...]:
        by_name = {s.name: s for s in msg.signals}
        return tuple(bit_field(by_name[n], msg.length) for n in names)

    def _build_rx(self) -> None:
        profile = self.profile
        radius = profile.params.rolling_radius_m
        per_message: dict[str, list[_Input]] = {}
        for name, spec in profile.inputs.items():
            if spec.message is None:
                continue
            definition = INPUTS[name]
            msg = self._dbc_message(spec.message)
            factor = units.to_si_factor(spec.unit, definition.dimension, radius)
            per_message.setdefault(spec.message, []).append(
                _Input(
                    name,
                    self._fields(msg, spec.signals),
                    factor,
                    spec.scale,
                    spec.offset,
                    definition.kind == "bool",
                    spec.invert,
                )
            )
        tracks = profile.radar_tracks
        track_index = {}
        if tracks is not None:
            track_index = dict(zip(tracks.message_names(), tracks.indices, strict=True))
        for name, mspec in profile.messages.items():
            inputs = tuple(per_message.get(name, ()))
            index = track_index.get(name)
            if not inputs and index is None:
                continue  # declared for sending only (an output) or unused
            msg = self._dbc_message(name)
            tfields: dict[str, tuple[BitField, float]] = {}
            if tracks is not None and index is not None:
                for fname, ref in tracks.fields.items():
                    (bits,) = self._fields(msg, (ref.signal,))
                    dim = TRACK_FIELDS[fname][0]
                    factor = units.to_si_factor(ref.unit, dim, radius) * ref.scale
                    tfields[fname] = (bits, factor)
            all_bits = [b for i in inputs for b in i.fields] + [b for b, _ in tfields.values()]
            rx = self._rx[(mspec.channel, msg.frame_id)] = _RxMessage(
                name=name,
                role=mspec.channel,
                frame_id=msg.frame_id,
                dlc=msg.length,
                protection=protection_for(mspec.protection, name, msg.frame_id, msg.length),
                inputs=inputs,
                track_index=index,
                track_fields=tfields,
                needs_le=any(b.little for b in all_bits),
                needs_be=any(not b.little for b in all_bits),
            )
            self._rx_by_role.setdefault(mspec.channel, {})[msg.frame_id] = rx

    def _tx_message(self, name: str) -> None:
        if name not in self._tx:
            self._tx[name] = self._tx_table(name)
            self._next_counter[name] = 0

    def _tx_table(self, name: str) -> _TxMessage:
        spec = self.profile.messages[name]
        msg = self._dbc_message(name)
        force_bits = {
            o.signal
            for o in self.profile.outputs.values()
            if o.message == name and o.dbc_range == "bits"
        }
        signals: dict[str, _TxSignal] = {}
        for sig in msg.signals:
            if sig.multiplexer_ids:
                continue
            bits = bit_field(sig, msg.length)
            lo_p, hi_p = signal_range(sig, force_bits=sig.name in force_bits)
            cap_lo, cap_hi = bits.raw_limits()
            a, b = (lo_p - bits.offset) / bits.scale, (hi_p - bits.offset) / bits.scale
            lo = max(cap_lo, math.ceil(min(a, b) - 1e-9))
            hi = min(cap_hi, math.floor(max(a, b) + 1e-9))
            signals[sig.name] = _TxSignal(bits, min(lo, hi), max(lo, hi))
        return _TxMessage(
            role=spec.channel,
            name=name,
            frame_id=msg.frame_id,
            dlc=msg.length,
            is_extended=bool(msg.is_extended_frame),
            protection=protection_for(spec.protection, name, msg.frame_id, msg.length),
            signals=signals,
        )

    # -- receive ------------------------------------------------------------------------

    def uses(self, role: str, frame_id: int) -> bool:
        """Whether the profile reads frames with this id on this channel role."""
        ids = self._rx_by_role.get(role)
        return ids is not None and frame_id in ids

    def message_of(self, role: str, frame_id: int) -> str | None:
        rx = self._rx.get((role, frame_id))
        return None if rx is None else rx.name

    def decode(self, role: str, frame_id: object, data: object) -> DecodedFrame:
        """Decode one received frame; never raises (see :class:`DecodedFrame`)."""
        if not isinstance(frame_id, int):
            return _NOT_USED
        ids = self._rx_by_role.get(role)
        rx = ids.get(frame_id) if ids is not None else None
        if rx is None:
            return _NOT_USED
        if type(data) is not bytes:
            if not isinstance(data, bytearray | memoryview):
                return DecodedFrame(FrameStatus.BAD_DLC, rx.name, detail="data is not bytes")
            data = bytes(data)
        if len(data) != rx.dlc:
            return DecodedFrame(
                FrameStatus.BAD_DLC,
                rx.name,
                detail=f"{rx.name}: DLC {len(data)}, expected {rx.dlc}",
            )
        if not rx.protection.check(frame_id, data):
            return DecodedFrame(
                FrameStatus.BAD_CHECKSUM,
                rx.name,
                detail=f"{rx.name}: bad {rx.protection.scheme} checksum",
            )
        counter = rx.protection.counter(data)
        le = int.from_bytes(data, "little") if rx.needs_le else 0
        be = int.from_bytes(data, "big") if rx.needs_be else 0
        values: dict[str, float | bool] = {}
        for inp in rx.inputs:
            total = 0.0
            for bits in inp.fields:
                total += bits.physical(le if bits.little else be)
            phys = total / len(inp.fields)
            if inp.boolean:
                values[inp.name] = (phys != 0.0) != inp.invert
            else:
                values[inp.name] = phys * inp.factor * inp.scale + inp.offset
        track = None
        if rx.track_index is not None:
            t: dict[str, float] = {}
            for fname, (bits, factor) in rx.track_fields.items():
                t[fname] = bits.physical(le if bits.little else be) * factor
            track = TrackValues(
                index=rx.track_index,
                gap_m=t["gap_m"],
                lateral_m=t["lateral_m"],
                rel_speed_mps=t["rel_speed_mps"],
                valid=t["valid"] != 0.0,
                new_track=t.get("new_track", 0.0) != 0.0,
            )
        return DecodedFrame(FrameStatus.OK, rx.name, counter, values, track)

    # -- send ---------------------------------------------------------------------------

    def _pack(self, tx: _TxMessage, values: Mapping[str, float]) -> bytes:
        le = be = 0
        for name, value in values.items():
            s = tx.signals[name]
            raw = round((value - s.bits.offset) / s.bits.scale)
            raw = s.lo if raw < s.lo else s.hi if raw > s.hi else raw
            if s.bits.little:
                le = s.bits.put(le, raw)
            else:
                be = s.bits.put(be, raw)
        merged = int.from_bytes(le.to_bytes(tx.dlc, "little"), "big") | be
        return merged.to_bytes(tx.dlc, "big")

    def _finish(
        self, tx: _TxMessage, payload: bytes, counters: dict[str, int] | None = None
    ) -> EncodedFrame:
        counters = self._next_counter if counters is None else counters
        counter = counters[tx.name]
        data = tx.protection.fill(tx.frame_id, payload, counter)
        modulo = tx.protection.counter_modulo
        counters[tx.name] = (counter + 1) % modulo if modulo else 0
        return EncodedFrame(tx.role, tx.name, tx.frame_id, data, tx.is_extended)

    def encode_command(self, cmd: AebBrakeCmd) -> list[EncodedFrame]:
        """Every output message for ``cmd``, in the profile's order, counters advanced.

        The payloads of the last command are kept: a control loop sends the same command
        cycle after cycle (standby, a held pressure), and then only the counters and
        checksums are filled in again."""
        key = (float(cmd.pressure_req_mpa), bool(cmd.brake_req_active), int(cmd.mode))
        if key != self._cmd_key:
            self._cmd_key = key
            self._cmd_payloads = [
                (self._tx[spec.message], self._command_payload(spec, cmd))
                for spec in self.profile.outputs.values()
            ]
        return [self._finish(tx, payload) for tx, payload in self._cmd_payloads]

    def _command_payload(self, spec: OutputSpec, cmd: AebBrakeCmd) -> bytes:
        tx = self._tx[spec.message]
        value_si = command_value_si(spec, self.profile, cmd)
        value = value_si / units.factor(spec.unit)
        values: dict[str, float] = dict(spec.constant)
        values.update(spec.active if cmd.brake_req_active else spec.inactive)
        values[spec.signal] = value
        for mirror in spec.mirror:
            values[mirror] = value
        if spec.mode_signal is not None:
            values[spec.mode_signal] = float(cmd.mode)
        return self._pack(tx, values)

    def encode_status(self, status: AebStatus) -> EncodedFrame | None:
        """The status message (ICD AEB_STATUS) if the profile has one."""
        spec = self.profile.status
        if spec is None:
            return None
        tx = self._tx[spec.message]
        values = {sig: float(getattr(status, fname)) for fname, sig in spec.signals.items()}
        if "cycle_overruns" in spec.signals:
            values[spec.signals["cycle_overruns"]] = float(int(status.cycle_overruns) % 256)
        return self._finish(tx, self._pack(tx, values))

    def encode_sensor(
        self,
        message: str,
        values: Mapping[str, float | bool],
        track: TrackValues | None = None,
    ) -> EncodedFrame:
        """The car's side (a simulator): ``message`` carrying these SI input values (or this
        radar track), with the message's next counter and its checksum. Signals of inputs
        that ``values`` lacks are raw 0; an input read as the mean of several signals is
        written to each of them, and an input of one of those signals then overrides it."""
        rx = next((r for r in self._rx.values() if r.name == message), None)
        if rx is None:
            raise KeyError(f"{message} is not a message the profile reads")
        tx = self._sensor_tx.get(message)
        if tx is None:
            tx = self._sensor_tx[message] = self._tx_table(message)
            self._sensor_counter[message] = 0
        signals: dict[str, float] = {}
        for inp in sorted(rx.inputs, key=lambda i: len(i.fields), reverse=True):
            if inp.name not in values:
                continue
            si = values[inp.name]
            if inp.boolean:
                phys = float(bool(si) != inp.invert)
            else:
                phys = (float(si) - inp.offset) / inp.scale / inp.factor
            for bits in inp.fields:
                signals[bits.name] = phys
        if track is not None:
            for fname, (bits, factor) in rx.track_fields.items():
                signals[bits.name] = float(getattr(track, fname)) / factor
        return self._finish(tx, self._pack(tx, signals), self._sensor_counter)

    def decode_command(self, role: str, frame_id: int, data: bytes) -> DecodedCommand | None:
        """The command in one of the profile's output frames (None: not an output here);
        the inverse of :meth:`encode_command`. Never raises on bad bytes."""
        spec = next(
            (
                o
                for o in self.profile.outputs.values()
                if (self._tx[o.message].role, self._tx[o.message].frame_id) == (role, frame_id)
            ),
            None,
        )
        if spec is None:
            return None
        tx = self._tx[spec.message]
        if not isinstance(data, bytes | bytearray) or len(data) != tx.dlc:
            return DecodedCommand(spec.name, FrameStatus.BAD_DLC)
        data = bytes(data)
        if not tx.protection.check(frame_id, data):
            return DecodedCommand(spec.name, FrameStatus.BAD_CHECKSUM)
        le, be = int.from_bytes(data, "little"), int.from_bytes(data, "big")

        def phys(name: str) -> float:
            bits = tx.signals[name].bits
            return bits.physical(le if bits.little else be)

        value = phys(spec.signal) * units.factor(spec.unit)
        magnitude = -value if spec.direction == "negative" else value
        params = self.profile.params
        if spec.kind == "pressure":
            pressure = magnitude
        else:
            force_n = magnitude * params.mass_kg if spec.kind == "decel_mps2" else magnitude
            pressure = force_n * params.rolling_radius_m / params.brake_torque_nm_per_mpa
        if spec.active:
            active = all(abs(phys(k) - v) < 1e-9 for k, v in spec.active.items())
        else:
            active = magnitude > 0.0
        mode = None if spec.mode_signal is None else round(phys(spec.mode_signal))
        counter = tx.protection.counter(data)
        return DecodedCommand(spec.name, FrameStatus.OK, max(pressure, 0.0), active, mode, counter)

    def output_ids(self) -> frozenset[tuple[str, int]]:
        """(role, frame id) of every message this codec sends (outputs and status)."""
        return frozenset((tx.role, tx.frame_id) for tx in self._tx.values())

    def output_protection(self, message: str) -> Protection:
        """The protection of a message this codec sends."""
        return self._tx[message].protection

    def next_counter(self, message: str) -> int:
        return self._next_counter[message]

    def received_messages(self) -> dict[tuple[str, int], str]:
        """(role, frame id) -> message name of everything the profile reads."""
        return {key: rx.name for key, rx in self._rx.items()}

    def protection_of(self, role: str, frame_id: int) -> Protection | None:
        rx = self._rx.get((role, frame_id))
        return None if rx is None else rx.protection
