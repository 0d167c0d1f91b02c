"""A fuzz campaign on a car profile (issue 23): aebd in lockstep in process
(:class:`tests.runtime.vehicle_bench.CarBench`, a steady following: no threat) with a
:class:`hil_sim.hostile_vehicle.CarHostileNode` putting an invalid frame before one genuine
frame in five and foreign ids at 2,000/s on every channel. Shared by
``tests/fuzz/test_hostile_vehicle.py`` and ``bench/bench_fuzz.py --vehicle``."""

from __future__ import annotations

from aebd.config import AebdConfig
from aebd.runtime.vehicle_inputs import VehicleInputStage
from aebd.vehicles.codec import ProfileCodec
from hil_sim.hostile_vehicle import CarHostileNode
from tests.runtime.vehicle_bench import CarBench

RATE = 0.2  # an invalid frame before one genuine frame in five, aimed at its message
FOREIGN_PER_TICK = 4  # foreign ids per channel per tick: 2,000/s on each


class Campaign:
    """The car (CarBench) with a hostile node following its genuine frames."""

    def __init__(
        self, car: str, seed: int, config: AebdConfig | None = None, rate: float = RATE
    ) -> None:
        self.bench = CarBench(car, config)
        self.node = CarHostileNode(ProfileCodec(self.bench.profile), seed, rate)
        self.hostile = self.answered = self.brakes = self.lead_lost = 0
        self.flags_seen = 0
        self.on = False

    def _tamper(self, role: str, frame_id: int, data: bytes) -> list[tuple[str, int, bytes]]:
        bad = self.node.precede(role, frame_id, data) if self.on else []
        self.hostile += len(bad)
        return [*bad, (role, frame_id, data)]

    def _inject(self, _k: int) -> list[tuple[str, int, bytes]]:
        if not self.on:
            return []
        roles = self.bench.profile.channels
        frames = [self.node.foreign(r) for r in roles for _ in range(FOREIGN_PER_TICK)]
        self.hostile += len(frames)
        return frames

    def run(self, seconds: float, on: bool) -> None:
        b = self.bench
        b.tamper, b.inject, self.on = self._tamper, self._inject, on
        for _ in range(round(seconds / 0.002)):
            a = b.step()
            self.answered += bool(a.commands)
            self.brakes += sum(1 for c in a.commands if c.active or c.pressure_mpa > 0.0)
            self.flags_seen |= b.cycle.fault_flags
            inputs = b.cycle.last_inputs
            self.lead_lost += on and inputs is not None and not inputs.lead_valid

    def rejected(self) -> int:
        """Samples the lead-consistency rule did not take (the lead's, and each slot's)."""
        stage = self.bench.cycle._in
        assert isinstance(stage, VehicleInputStage)
        return stage.lead_track.rejected + sum(t.rejected for t in stage.slot_tracks.values())
