"""A hostile or faulty node on a car's buses (issue 23): seeded invalid frames for a profile.

The car-path counterpart of :mod:`hil_sim.hostile` (the ICD bus's). :class:`CarHostileNode`
is told of every genuine frame of the car's profile (``precede``) and answers, with
probability ``rate``, one invalid frame aimed at that message, to be sent just before it:

===================  ======================================================================
kind                 frame
===================  ======================================================================
``garbage_radar``    (radar messages only: a track slot, or the one-object lead message
                     such as SCC11) random payload, the genuine frame's counter and a
                     correct checksum: the receiver accepts it, and the genuine frame after
                     it is a counter error, so it replaces that real sample
``truncated``        the genuine frame cut to a shorter DLC
``counter_jump``     the genuine frame with its counter 2 or more ahead (checksum redone)
===================  ======================================================================

and ``foreign(role)`` is a frame with an id the profile neither reads nor sends on that
channel (nor SIM_CLOCK), random payload: the bench sends those at a fixed rate.

``garbage_radar`` frames pass every receiver check and carry values a consistent world could
not produce (random positions and speeds each sample): only the lead-consistency rule stands
between them and a brake command. With a steady following (no threat) any brake request is
caused by invalid frames (``bench/bench_fuzz.py --vehicle``,
``tests/fuzz/test_hostile_vehicle.py``). Kept below one per genuine frame, the receiver's
error counts stay mostly below the five-strike limit, so most garbage is accepted and
reaches the rule.

Shared by the test suite and the benchmark; ``hil_sim`` never imports the controller.
"""

from __future__ import annotations

import random
from typing import Final

from aebd.vehicles.codec import ProfileCodec

CAR_KINDS: Final[tuple[str, ...]] = ("garbage_radar", "truncated", "counter_jump")
#: SIM_CLOCK's id, on every channel (never a foreign frame)
_SIM_CLOCK_ID: Final = 0x7F0


class CarHostileNode:
    """Seeded generator of invalid frames for one profile; see the module docstring."""

    def __init__(self, codec: ProfileCodec, seed: int, rate: float = 0.2) -> None:
        self._codec = codec
        self._rng = random.Random(seed)
        self._rate = rate
        profile = codec.profile
        received = codec.received_messages()  # (role, id) -> name
        radar: set[str] = set()
        if profile.radar_tracks is not None:
            radar.update(profile.radar_tracks.message_names())
        lead = profile.inputs.get("lead_gap_m")
        if lead is not None and lead.message is not None:
            radar.add(lead.message)
        self._radar = frozenset(k for k, n in received.items() if n in radar)
        self._roles = sorted(profile.channels)
        taken = set(received) | set(codec.output_ids())
        self._taken = {role: {i for r, i in taken if r == role} | {_SIM_CLOCK_ID}
                       for role in self._roles}  # fmt: skip
        self._received = frozenset(received)
        self.made: dict[str, int] = {k: 0 for k in (*CAR_KINDS, "foreign_id")}

    def foreign(self, role: str) -> tuple[str, int, bytes]:
        """A frame with an id the profile neither reads nor sends on ``role``."""
        rng = self._rng
        taken = self._taken[role]
        frame_id = rng.randrange(0x800)
        while frame_id in taken:
            frame_id = rng.randrange(0x800)
        self.made["foreign_id"] += 1
        return role, frame_id, rng.randbytes(rng.randint(0, 8))

    def precede(self, role: str, frame_id: int, data: bytes) -> list[tuple[str, int, bytes]]:
        """Before the genuine frame ``data`` of (``role``, ``frame_id``): no frame, or (with
        probability ``rate``) one invalid frame aimed at that message."""
        rng = self._rng
        key = (role, frame_id)
        if key not in self._received or not rng.random() < self._rate:
            return []
        protection = self._codec.protection_of(role, frame_id)
        modulo = protection.counter_modulo if protection is not None else None
        kinds = ["truncated"]
        if modulo is not None and modulo > 2:
            kinds.append("counter_jump")
        if key in self._radar:
            kinds += ["garbage_radar"] * 3
        kind = rng.choice(kinds)
        self.made[kind] += 1
        if kind == "truncated":
            return [(role, frame_id, data[: rng.randrange(len(data))] if data else b"")]
        ahead = 0 if kind == "garbage_radar" else rng.randint(2, (modulo or 3) - 1)
        body = rng.randbytes(len(data)) if kind == "garbage_radar" else data
        return [(role, frame_id, self._sealed(key, body, data, ahead))]

    def _sealed(self, key: tuple[str, int], body: bytes, last: bytes, ahead: int) -> bytes:
        """``body`` with the counter ``ahead`` of ``last``'s and a correct checksum, where
        the message has them."""
        protection = self._codec.protection_of(*key)
        if protection is None:
            return body
        modulo = protection.counter_modulo
        counter = 0
        if modulo is not None:
            counter = ((protection.counter(last) or 0) + ahead) % modulo
        return protection.fill(key[1], body, counter)
