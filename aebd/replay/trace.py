"""One CSV row per replayed control cycle (``aebd replay LOG --trace FILE.csv``), for study
in pandas or a spreadsheet.

Columns (:data:`TRACE_COLUMNS`; docs/logs.md):

- ``t_s``: the cycle's time on the log's clock, in seconds;
- ``state``, ``mode``: the state machine's state and the command's mode, by name
  (``STANDBY``, ``PARTIAL_RECOVERY``, ... and ``NONE``, ``RECOVERY``, ...);
- ``ttc_star_s``: TTC* as the core computed it (``inf``: no collision predicted);
- ``lead_valid`` (0/1), ``lead_gap_m``, ``lead_rel_speed_mps``, ``lead_rel_accel_mps2``:
  the lead TTC* was computed from (lead minus ego): the lead-state estimator's estimate at
  the cycle where it runs (radar tracks, SCC11, a noisy radar), else the lead as received;
- ``ego_speed_mps``;
- ``p_cmd_mpa``: the pressure requested (0 while the request is not active);
- ``fault_flags``: the FAULT_FLAGS bits as an integer;
- ``fcw``: the forward collision warning (0/1).
"""

from __future__ import annotations

import math
from typing import Final, Protocol, TextIO

from aebd.core.types import Inputs, Outputs
from aebd.icd import AebMode, AebState

TRACE_COLUMNS: Final[tuple[str, ...]] = (
    "t_s",
    "state",
    "mode",
    "ttc_star_s",
    "lead_valid",
    "lead_gap_m",
    "lead_rel_speed_mps",
    "lead_rel_accel_mps2",
    "ego_speed_mps",
    "p_cmd_mpa",
    "fault_flags",
    "fcw",
)


class CycleResults(Protocol):
    """What the trace reads of a control cycle after it ran (``ControlCycle``)."""

    @property
    def core_inputs(self) -> Inputs | None: ...

    @property
    def last_outputs(self) -> Outputs | None: ...


#: Rows held before they are written in one go (about 100 kB).
BUFFER_ROWS: Final = 1024


class TraceWriter:
    """Writes the header, then :meth:`row` per cycle, to an open text file.

    Rows are formatted straight to text (every field is a number or a name: nothing needs
    CSV quoting) and written :data:`BUFFER_ROWS` at a time; :meth:`flush` writes the rest
    (the runner calls it before closing the file, also when the replay stops on an error).
    A drive's values mostly repeat from one 2 ms cycle to the next (the radar reports every
    50 ms), so each float column keeps the text of its last value (:class:`_FloatColumn`).
    """

    __slots__ = (
        "_accel",
        "_cycle",
        "_ego",
        "_file",
        "_gap",
        "_p",
        "_pending",
        "_speed",
        "_ttc",
        "rows",
    )

    def __init__(self, file: TextIO, cycle: CycleResults | None = None) -> None:
        """``cycle``: the control cycle whose results :meth:`after_cycle` writes."""
        self._file = file
        self._cycle = cycle
        self._pending: list[str] = [",".join(TRACE_COLUMNS) + "\n"]
        self._ttc = _FloatColumn(4)
        self._gap = _FloatColumn(3)
        self._speed = _FloatColumn(3)
        self._accel = _FloatColumn(3)
        self._ego = _FloatColumn(3)
        self._p = _FloatColumn(3)
        self.rows = 0

    def row(self, now_s: float, inputs: Inputs, out: Outputs) -> None:
        p_mpa = out.pressure_req_mpa if out.brake_req_active else 0.0
        self._pending.append(
            f"{now_s:.6f},{_STATE_NAMES[out.state]},{_MODE_NAMES[out.mode]},"
            f"{self._ttc.text(out.ttc_star_s)},{1 if inputs.lead_valid else 0},"
            f"{self._gap.text(inputs.gap_m)},{self._speed.text(inputs.rel_speed_mps)},"
            f"{self._accel.text(inputs.rel_accel_mps2)},{self._ego.text(inputs.ego_speed_mps)},"
            f"{self._p.text(p_mpa)},{inputs.fault_flags},{1 if out.fcw else 0}\n"
        )
        self.rows += 1
        if len(self._pending) >= BUFFER_ROWS:
            self.flush()

    def after_cycle(self, now_s: float) -> None:
        """The row of the cycle just run by the ``cycle`` given (the replay's callback)."""
        cycle = self._cycle
        if cycle is not None:
            inputs, out = cycle.core_inputs, cycle.last_outputs
            if inputs is not None and out is not None:
                self.row(now_s, inputs, out)

    def flush(self) -> None:
        """Write the rows held so far."""
        if self._pending:
            self._file.write("".join(self._pending))
            self._pending.clear()


class _FloatColumn:
    """A float column's text with ``digits`` decimals, formatted only for a new value
    (0.0 and -0.0 are told apart: their texts differ)."""

    __slots__ = ("_spec", "_text", "_value")

    def __init__(self, digits: int) -> None:
        self._spec = f".{digits}f"
        self._value = math.nan  # equal to nothing: the first value is formatted
        self._text = ""

    def text(self, value: float) -> str:
        last = self._value
        if value == last and (
            value != 0.0 or math.copysign(1.0, value) == math.copysign(1.0, last)
        ):
            return self._text
        self._value = value
        self._text = format(value, self._spec)
        return self._text


_STATE_NAMES: Final[dict[AebState, str]] = {s: s.name for s in AebState}
_MODE_NAMES: Final[dict[AebMode, str]] = {m: m.name for m in AebMode}
