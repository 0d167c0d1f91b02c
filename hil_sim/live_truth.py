"""``hil_sim run|closed-loop --telemetry [HOST:]PORT``: the plant's truth, live, on a Foxglove
WebSocket server of the simulator's own (``/hil_sim/truth`` at 50 Hz of sim time), beside
aebd's server (``aebd run --telemetry``): a bench shows truth and belief side by side."""

from __future__ import annotations

from typing import Final

from aebd.telemetry.schemas import TRUTH_TOPIC, log_time_ns
from aebd.telemetry.sinks import FoxgloveSink, parse_endpoint
from hil_sim.mcap_out import TRUTH_PERIOD_US, truth_message
from hil_sim.simulation import Simulation

#: sim ticks (2 ms) between two truth messages
_EVERY: Final = TRUTH_PERIOD_US // 2000


class TruthFeed:
    """Publishes the newest trace row every 20 ms of sim time (``progress`` of a run)."""

    def __init__(self, endpoint: str) -> None:
        host, port = parse_endpoint(endpoint)
        self.server = FoxgloveSink(host, port, name="hil_sim")
        self.server.advertise((TRUTH_TOPIC,))
        self.sim: Simulation | None = None
        self.published = 0

    def on_start(self, sim: Simulation) -> None:
        self.sim = sim

    def progress(self, k: int) -> None:
        sim = self.sim
        if sim is None or k % _EVERY:
            return
        trace = sim.trace
        if trace.t_s:
            i = len(trace.t_s) - 1
            self.server.write(TRUTH_TOPIC, log_time_ns(trace.t_s[i]), truth_message(trace, i))
            self.published += 1

    def close(self) -> None:
        self.server.close()
