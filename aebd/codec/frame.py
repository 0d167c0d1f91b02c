"""A CAN frame as plain data (like opendbc's ``CanData``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True, init=False)
class CanFrame:
    """A classic CAN frame: 11-bit ``arbitration_id`` and its payload ``data`` (8 bytes here)."""

    arbitration_id: int
    data: bytes

    def __init__(self, arbitration_id: int, data: bytes) -> None:
        object.__setattr__(self, "arbitration_id", arbitration_id)
        object.__setattr__(self, "data", data)
