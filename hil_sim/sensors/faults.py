"""Per-scenario fault injection on the sensor frames, through the codec's ``encode_raw``.

Kinds, each active for ``start_s <= t < end_s`` on one message:

- ``silence``: the message is not sent;
- ``crc``: CRC corrupted (byte 0 xor 0xFF);
- ``frozen_counter``: every frame repeats the counter of the first frame of the window;
- ``jump_counter``: every frame skips one counter value;
- ``value``: one field is sent as ``value`` (unclamped: implausible values reach the bus).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from aebd.codec import CanFrame, Encoder, Message, message_name

FaultKind = Literal["silence", "crc", "frozen_counter", "jump_counter", "value"]
FAULT_KINDS: tuple[str, ...] = ("silence", "crc", "frozen_counter", "jump_counter", "value")


@dataclass(frozen=True, slots=True)
class FaultSpec:
    kind: FaultKind
    message: str  # DBC message name, e.g. "RADAR_LEAD"
    start_s: float
    end_s: float
    field: str | None = None  # for "value": the dataclass field name
    value: float | None = None


class FaultInjector:
    """Encodes sensor messages, applying the faults active at ``t_s``."""

    def __init__(self, encoder: Encoder, faults: tuple[FaultSpec, ...]) -> None:
        self._enc = encoder
        self._faults = faults
        self._frozen: dict[int, int] = {}  # fault index -> frozen counter
        self.injected = 0  # frames altered or suppressed

    def encode(self, msg: Message, t_s: float) -> CanFrame | None:
        if not self._faults:
            return self._enc.encode(msg)
        name = message_name(type(msg))
        counter: int | None = None
        corrupt = False
        advance = True
        hit = False
        for i, f in enumerate(self._faults):
            if f.message != name or not f.start_s <= t_s < f.end_s:
                continue
            hit = True
            if f.kind == "silence":
                self.injected += 1
                return None
            if f.kind == "crc":
                corrupt = True
            elif f.kind == "frozen_counter":
                if i not in self._frozen:
                    self._frozen[i] = self._enc.next_counter(type(msg))
                counter = self._frozen[i]
                advance = False
            elif f.kind == "jump_counter":
                counter = (self._enc.next_counter(type(msg)) + 1) % 15
            elif f.kind == "value" and f.field is not None and f.value is not None:
                msg = dataclasses.replace(msg, **{f.field: f.value})  # type: ignore[arg-type]
        if not hit:
            return self._enc.encode(msg)
        self.injected += 1
        return self._enc.encode_raw(msg, counter=counter, corrupt_crc=corrupt, advance=advance)
