"""``--mcap FILE``: the plant's truth beside what aebd believed, in one MCAP file.

The truth channel (``/hil_sim/truth``) comes from the run's per-tick trace, decimated to
50 Hz like aebd's cycle channel (the first tick of each 20 ms of sim time). ``hil_sim
closed-loop`` spawns aebd with ``--record-mcap`` and merges that file's channels (cycle,
events, tracks, rates, raw frames: aebd's own) in time order; ``hil_sim run`` has no aebd
recording of its own to merge, so it writes the raw frames as the simulator saw them.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Final

from aebd.logs import open_log
from aebd.telemetry.schemas import CAN_TOPIC, TRUTH_TOPIC, log_time_ns
from aebd.telemetry.sinks import McapSink, TelemetryError
from hil_sim.trace import Trace

TRUTH_PERIOD_US: Final = 20_000

#: (log time ns, topic, schema (name, data), payload)
Message = tuple[int, str, tuple[str, bytes] | None, bytes]


def truth_message(trace: Trace, i: int) -> bytes:
    """Row ``i`` of the trace as a truth message (ego, lead, gap, pressures)."""
    ego = trace.ego_speed_mps[i]
    lead = trace.lead_speed_mps[i]
    msg = {
        "t_s": trace.t_s[i],
        "ego_speed_mps": ego,
        "ego_accel_mps2": trace.ego_accel_mps2[i],
        "lead_speed_mps": lead,
        "gap_m": trace.gap_m[i],
        "rel_speed_mps": lead - ego,
        "lead_visible": bool(trace.lead_visible[i]),
        "pressure_mpa": trace.pressure_mpa[i],
        "pressure_cmd_mpa": trace.pressure_cmd_mpa[i],
    }
    return json.dumps(msg).encode()


def truth_messages(trace: Trace) -> Iterator[Message]:
    """The truth channel: 50 Hz of the trace."""
    last = -1
    for i, t_s in enumerate(trace.t_s):
        k = round(t_s * 1e6) // TRUTH_PERIOD_US
        if k != last:
            last = k
            yield log_time_ns(t_s), TRUTH_TOPIC, None, truth_message(trace, i)


def recorded_messages(path: Path) -> Iterator[Message]:
    """Every message of an MCAP file (aebd's recording) with its channel's schema."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            sch = (schema.name, schema.data) if schema is not None else None
            yield message.log_time, channel.topic, sch, message.data


def log_frames(path: Path) -> Iterator[Message]:
    """The raw frames of a CAN log the simulator recorded (.asc: with their direction)."""
    for f in open_log(path):
        msg = {
            "t_s": f.t_s,
            "id": f.arbitration_id,
            "data": bytes(f.data).hex(),
            "dir": "tx" if f.is_rx is False else "rx",
            "channel": f.channel or "",
        }
        yield log_time_ns(f.t_s), CAN_TOPIC, None, json.dumps(msg).encode()


def write_mcap(path: Path, *streams: Iterable[Message]) -> int:
    """The streams (each in time order) merged in time order into ``path``; the number of
    messages. :class:`TelemetryError` (one line) if it cannot be written."""
    sink = McapSink(path, topics=())
    n = 0
    try:
        for t_ns, topic, schema, data in heapq.merge(*streams, key=lambda m: m[0]):
            sink.channel(topic, schema)
            sink.write(topic, t_ns, data)
            n += 1
    except OSError as exc:
        raise TelemetryError(f"{path}: write error: {exc.strerror or exc}") from None
    finally:
        sink.close()
    return n
