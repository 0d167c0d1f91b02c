"""What ``aebd monitor`` shows, as plain data and text (no terminal, no clock, no I/O).

Fed from the telemetry stream (:meth:`MonitorModel.on_telemetry`: the cycle, events and
rates channels) or from the ICD bus itself (:meth:`MonitorModel.on_frame`: AEB_STATUS,
AEB_BRAKE_CMD and the inputs, decoded by the codec, rates counted here over the frames'
own times). The app (:mod:`aebd.telemetry.monitor_app`) renders :meth:`lines` and
:attr:`ttc_history` a few times a second.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import Any, Final

from aebd.codec import (
    AebBrakeCmd,
    AebDatabase,
    AebStatus,
    DecodeStatus,
    EgoMotion,
    RadarLead,
    decode,
)
from aebd.icd import TTC_STAR_MAX_S, AebMode, AebState, fault_names
from aebd.telemetry.schemas import CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC

#: TTC* values kept for the sparkline (about 10 s at 50 Hz).
HISTORY: Final = 500
#: The sparkline's top: TTC* above it (and "no collision predicted") is drawn at it.
SPARK_MAX_S: Final = 10.0
#: Events kept on screen.
EVENTS: Final = 12


def _num(x: object, fmt: str, unit: str) -> str:
    return f"{x:{fmt}} {unit}" if isinstance(x, int | float) and math.isfinite(x) else "-"


class MonitorModel:
    """The latest of everything the monitor shows; see the module docstring."""

    def __init__(self, db: AebDatabase | None = None) -> None:
        self._db = db
        self.source = ""
        self.t_s: float | None = None
        self.state = "-"
        self.mode = "-"
        self.ttc_s: float | None = None
        self.ttc_history: deque[float] = deque(maxlen=HISTORY)
        self.lead = "-"
        self.ego = "-"
        self.command = "-"
        self.faults = "none"
        self.fcw = False
        self.events: deque[str] = deque(maxlen=EVENTS)
        self.rates: list[tuple[str, float, int, int]] = []  # name, Hz, frames ok, errors
        self.dropped = 0
        self.overruns = 0
        self.messages = 0
        # bus source: frames per message in the current second, errors so far
        self._window_start: float | None = None
        self._window: Counter[str] = Counter()
        self._totals: Counter[str] = Counter()
        self._errors: Counter[str] = Counter()

    # ---- the telemetry stream ----

    def on_telemetry(self, topic: str, msg: dict[str, Any]) -> None:
        self.messages += 1
        if topic == CYCLE_TOPIC:
            self._cycle(msg)
        elif topic == EVENTS_TOPIC:
            self.events.append(f"{msg['t_s']:9.3f} s  {msg['text']}")
        elif topic == RATES_TOPIC:
            self.rates = [
                (
                    m["name"],
                    float(m["rate_hz"]),
                    int(m["frames_ok"]),
                    int(m["crc_errors"]) + int(m["counter_errors"]) + int(m["dlc_errors"]),
                )
                for m in msg["messages"]
            ]
            self.dropped = int(msg["telemetry_dropped"])
            self.overruns = int(msg["overruns"])

    def _cycle(self, msg: dict[str, Any]) -> None:
        self.t_s = float(msg["t_s"])
        self._set_state(msg["state"], msg["ttc_star_s"])
        self.mode = msg["mode"]
        lead = msg["lead"]
        self.lead = (
            f"gap {_num(lead['gap_m'], '.1f', 'm')}, rel speed "
            f"{_num(lead['rel_speed_mps'], '+.2f', 'm/s')}, rel accel "
            f"{_num(lead['rel_accel_mps2'], '+.2f', 'm/s²')}"
            if lead["valid"]
            else "no lead"
        )
        ego = msg["ego"]
        self.ego = (
            f"{_num(ego['speed_mps'], '.2f', 'm/s')}, {_num(ego['accel_mps2'], '+.2f', 'm/s²')}"
        )
        cmd = msg["command"]
        self.command = (
            f"{_num(cmd['p_cmd_mpa'], '.2f', 'MPa')} ({cmd['mode']})"
            if cmd["brake_req_active"]
            else "no request"
        )
        self.faults = msg["faults"]
        self.fcw = bool(msg["fcw"])

    def _set_state(self, state: str, ttc: float | None) -> None:
        if state != self.state and self.t_s is not None and self._db is not None:
            # the bus has no events channel: the monitor notes AEB_STATUS's state changes
            self.events.append(f"{self.t_s:9.3f} s  state {self.state} -> {state}")
        self.state = state
        self.ttc_s = ttc
        self.ttc_history.append(SPARK_MAX_S if ttc is None else min(ttc, SPARK_MAX_S))

    # ---- the ICD bus ----

    def on_frame(self, arbitration_id: int, data: bytes, t_s: float) -> None:
        """One frame of the ICD bus at ``t_s`` (the receiver's clock)."""
        assert self._db is not None, "a bus monitor needs the DBC"
        self.messages += 1
        res = decode(self._db, arbitration_id, data)
        table = self._db.by_id.get(arbitration_id)
        name = table.name if table is not None else f"0x{arbitration_id:03X}"
        if res.status is not DecodeStatus.OK or res.message is None:
            if table is not None:
                self._errors[name] += 1
            return
        self._count(name, t_s)
        m = res.message
        if isinstance(m, AebStatus):
            self.t_s = t_s
            ttc = None if m.ttc_star_s >= TTC_STAR_MAX_S else m.ttc_star_s
            self._set_state(AebState(m.state).name, ttc)
            self.faults = fault_names(m.fault_flags)
            self.fcw = bool(m.fcw)
            self.overruns = m.cycle_overruns
        elif isinstance(m, AebBrakeCmd):
            self.mode = AebMode(m.mode).name
            self.command = (
                f"{m.pressure_req_mpa:.2f} MPa ({self.mode})"
                if m.brake_req_active
                else "no request"
            )
        elif isinstance(m, RadarLead):
            self.lead = (
                f"gap {m.gap_m:.1f} m, rel speed {m.rel_speed_mps:+.2f} m/s, rel accel "
                f"{m.rel_accel_mps2:+.2f} m/s² (radar)"
                if m.lead_valid
                else "no lead (radar)"
            )
        elif isinstance(m, EgoMotion):
            self.ego = f"{m.speed_mps:.2f} m/s, {m.accel_mps2:+.2f} m/s²"

    def _count(self, name: str, t_s: float) -> None:
        if self._window_start is None:
            self._window_start = t_s
        else:
            self.on_idle(t_s)
        self._window[name] += 1
        self._totals[name] += 1

    def on_idle(self, t_s: float) -> None:
        """Close the rates' window once it spans a second (also when the bus is silent)."""
        start = self._window_start
        if start is None or t_s - start < 1.0:
            return
        span = t_s - start
        self.rates = [
            (n, self._window[n] / span, self._totals[n], self._errors[n])
            for n in sorted(set(self._totals) | set(self._errors))
        ]
        self._window.clear()
        self._window_start = t_s

    # ---- text ----

    def lines(self) -> dict[str, str]:
        ttc = "inf" if self.ttc_s is None else f"{self.ttc_s:.2f} s"
        when = "-" if self.t_s is None else f"{self.t_s:.3f} s"
        rates = "\n".join(
            f"{name:<16} {hz:7.1f} Hz  {ok:8d} ok  {err:5d} errors"
            for name, hz, ok, err in self.rates
        )
        return {
            "state": f"{self.state}   mode {self.mode}   TTC* {ttc}   t {when}"
            + ("   FCW" if self.fcw else ""),
            "lead": f"lead: {self.lead}",
            "ego": f"ego: {self.ego}",
            "command": f"command: {self.command}",
            "faults": f"faults: {self.faults}   overruns: {self.overruns}   "
            f"telemetry dropped: {self.dropped}",
            "events": "\n".join(self.events) or "(no events yet)",
            "rates": rates or "(no rates yet)",
            "source": f"{self.source}   {self.messages} messages",
        }
