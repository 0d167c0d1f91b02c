"""Replay one log file: open it, pick the clock, drive a fresh :class:`ControlCycle`,
optionally write the replayed frames and compare them with the logged outputs."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import Any, TextIO

from aebd.codec import AebDatabase
from aebd.config import AebdConfig
from aebd.icd import AEBD_TX_IDS, SIM_CLOCK_ID
from aebd.logs import LogError, LogFrame, LogReader, SyncWriter, open_log, open_writer
from aebd.replay.compare import Comparator, Comparison
from aebd.replay.engine import (
    ClockMode,
    FrameSink,
    LogKind,
    Replay,
    ReplayStats,
    detect_log,
)
from aebd.replay.trace import TraceWriter
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.vehicle_setup import is_icd, vehicle_stages
from aebd.vehicles import VehicleProfile
from aebd.vehicles.channels import roles_of_channels


@dataclass(frozen=True, slots=True)
class ReplayOutcome:
    """Everything a replay found: its stats, the reader's report, the comparison."""

    path: Path
    stats: ReplayStats
    frames_read: int
    lines_read: int
    skipped: int
    issues: tuple[str, ...]
    skipped_by_reason: dict[str, int]
    stopped_early: str | None
    comparison: Comparison | None

    def report_lines(self) -> list[str]:
        s = self.stats
        side = "recorded by aebd, " if s.aebd_side else ""
        head = (
            f"{self.path}: {self.frames_read} frames ({self.lines_read} lines), {side}"
            f"clock {s.clock}, {s.cycles} cycles over {s.span_s:.3f} s of log"
        )
        counts = (
            f"{s.inputs_fed} inputs fed, {s.outputs_logged} logged outputs, "
            f"{s.repeated_ticks} repeated ticks, "
            f"{s.unknown_id_frames} frames with unknown ids skipped"
            + (
                f", {s.unmapped_frames} frames of unmapped channels skipped"
                if s.unmapped_frames
                else ""
            )
        )
        lines = [f"{head}, {counts}"]
        if self.skipped:
            reasons = ", ".join(f"{k}: {v}" for k, v in sorted(self.skipped_by_reason.items()))
            lines.append(f"{self.skipped} lines/frames skipped ({reasons})")
        lines.extend(self.issues)
        lines.extend(f"{self.path}: {note}" for note in s.notes)
        if self.stopped_early:
            lines.append(self.stopped_early)
        return lines


def _reader(path: Path, max_reported: int) -> LogReader:
    return open_log(path, max_reported)


def _peek_sim_clock(
    frames: Iterator[LogFrame], within: int = 20_000
) -> tuple[bool, Iterator[LogFrame]]:
    """Whether a SIM_CLOCK comes among the first ``within`` frames (a lockstep log), read
    once: the answer, and the same frames from the first (the ones looked at are held, at
    most ``within`` + 1)."""
    seen: list[LogFrame] = []
    found = False
    for frame in frames:
        seen.append(frame)
        if frame.arbitration_id == SIM_CLOCK_ID:
            found = True
            break
        if len(seen) > within:
            break
    return found, chain(seen, frames)


def _open_trace(
    path: Path | None, cycle: ControlCycle
) -> tuple[TextIO | None, TraceWriter | None, Callable[[float], None] | None]:
    """The open ``--trace`` file, its writer, and the callback that writes a row after
    each cycle."""
    if path is None:
        return None, None, None
    try:
        file = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115 (closed by caller)
    except OSError as exc:
        raise LogError(f"{path}: cannot write the trace: {exc.strerror or exc}") from None
    writer = TraceWriter(file, cycle)
    return file, writer, writer.after_cycle


def _open_mcap(
    path: Path,
    cycle: ControlCycle,
    writer: FrameSink | None,
    after_cycle: Callable[[float], None] | None,
) -> tuple[Any, FrameSink, Callable[[float], None]]:
    """``--mcap``: the recording, the frame sink that also records the raw frames, and the
    per-cycle callback that also publishes (after the trace's, if any)."""
    from aebd.telemetry.live import ReplayRecording  # the `view` extra
    from aebd.telemetry.sinks import TelemetryError

    try:
        recording = ReplayRecording(path)
    except TelemetryError as exc:
        raise LogError(str(exc)) from None
    cycle.observer = recording.tap
    publish = recording.publisher.after_cycle
    if after_cycle is None:
        return recording, recording.frames(writer), publish
    trace_row = after_cycle

    def both(now_s: float) -> None:
        trace_row(now_s)
        publish(now_s)

    return recording, recording.frames(writer), both


def replay_file(
    path: Path,
    config: AebdConfig,
    db: AebDatabase,
    *,
    clock: ClockMode | None = None,
    out: Path | None = None,
    compare: bool = False,
    max_reported: int = 5,
    ignore_e2e: bool = False,
    trace: Path | None = None,
    vehicle: VehicleProfile | None = None,
    channel_map: Mapping[str, str] | None = None,
    mcap: Path | None = None,
) -> ReplayOutcome:
    """Replay ``path``; :class:`LogError` (one line) if the log is unusable.

    ``ignore_e2e``: compare without CRC and COUNTER (a log that does not start with the
    daemon has its counters out of step).

    A first streaming pass (:func:`detect_log`, which stops at the first AEB_BRAKE_CMD) finds
    the clock, unless given, and whether aebd recorded the log itself. ``out`` gets the fed
    input frames and the replayed outputs; ``trace`` one CSV row per cycle
    (:mod:`aebd.replay.trace`); ``mcap`` the telemetry channels and the raw frames
    (:mod:`aebd.telemetry`).

    ``vehicle``: a car profile (not ``icd``): the log's channels are its roles (the
    profile's default channel names, or ``channel_map`` role -> name), the car's frames go
    through the profile's input stage, and the clock is the fixed control period unless
    the log has SIM_CLOCK (hil_sim's lockstep). Nothing is compared: a car's log holds no
    AEBD outputs to compare with.
    """
    path = Path(path)
    car = vehicle if not is_icd(vehicle) else None
    if car is not None and compare:
        raise LogError(
            f"{path}: --compare needs the ICD bus's outputs; not with profile {car.name}"
        )
    reader = _reader(path, max_reported)
    frames: Iterator[LogFrame] = iter(reader)
    if car is None:
        kind = detect_log(_reader(path, 0))
    else:  # a car's bus may carry 0x200 of its own: only SIM_CLOCK decides (read once)
        lockstep, frames = _peek_sim_clock(frames)
        kind = LogKind("lockstep" if lockstep else "fixed", False)
    ignore = frozenset({"CRC", "COUNTER"}) if ignore_e2e else frozenset()
    comparator = Comparator(db.dbc, AEBD_TX_IDS, ignore=ignore) if compare else None
    roles = None if car is None else roles_of_channels(car, channel_map or {})
    stages = (
        None
        if car is None
        else vehicle_stages(
            config, db, car, transmitting=False, bus_clock=(clock or kind.clock) == "lockstep"
        )
    )
    cycle = ControlCycle(config, db, stages=stages)
    trace_file, trace_writer, after_cycle = _open_trace(trace, cycle)
    writer = SyncWriter(open_writer(out)) if out is not None else None
    frames_out: FrameSink | None = writer
    recording = None
    if mcap is not None:
        recording, frames_out, after_cycle = _open_mcap(mcap, cycle, writer, after_cycle)
    engine = Replay(
        db,
        cycle,
        clock or kind.clock,
        status_period_cycles=config.runtime.status_period_cycles,
        period_s=config.controller.algorithm.control_period_s,
        out=frames_out,
        comparator=comparator,
        aebd_side=kind.aebd_side,
        after_cycle=after_cycle,
        roles=roles,
        uses=None if stages is None else stages[0].codec.uses,
    )
    try:
        stats = engine.run(frames)
    except OSError as exc:  # reading errors are LogError already: this is --out or --trace
        raise LogError(f"{out or trace}: write error: {exc.strerror or exc}") from None
    finally:
        if recording is not None:
            try:
                recording.close()
            except OSError as exc:
                raise LogError(f"{mcap}: write error: {exc.strerror or exc}") from None
        if writer is not None:
            try:
                writer.close()
            except OSError as exc:
                raise LogError(f"{out}: write error: {exc.strerror or exc}") from None
        if trace_file is not None and trace_writer is not None:
            try:
                try:
                    trace_writer.flush()  # the rows so far, also when the replay failed
                finally:
                    trace_file.close()
            except OSError as exc:
                raise LogError(f"{trace}: write error: {exc.strerror or exc}") from None
    if reader.frames == 0:
        first = reader.stopped_early or (reader.issues[0] if reader.issues else None)
        detail = f" (first problem: {first})" if first else ""
        raise LogError(f"{path}: no usable frames in {reader.lines} lines{detail}")
    return ReplayOutcome(
        path=path,
        stats=stats,
        frames_read=reader.frames,
        lines_read=reader.lines,
        skipped=reader.skipped,
        issues=tuple(reader.issues),
        skipped_by_reason=dict(reader.skipped_by_reason),
        stopped_early=reader.stopped_early,
        comparison=comparator.result() if comparator is not None else None,
    )
