"""``aebd run``: open everything, run the chosen clock's loop, shut down cleanly.

Exit codes: 0 clean shutdown (SIGTERM/SIGINT); 1 the bus cannot be opened (no such
device, unknown interface, ...); 2 a usage or configuration problem: bad configuration or
DBC, no interface or no channel given, ``--log`` file that cannot be opened.

Signals: SIGTERM/SIGINT stop the loop at the next cycle; the last frames sent are a zero
command (BRAKE_REQ_ACTIVE 0, mode NONE) and a status. SIGHUP reloads the configuration
file between cycles; a bad new file is logged and the running configuration kept.
"""

from __future__ import annotations

import logging
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from aebd.codec import CodecError, load_database
from aebd.config import AebdConfig, Clock, ConfigError, load_config, with_bus_overrides
from aebd.icd import AEBD_RECEIVE_IDS, fault_names
from aebd.runtime.bus import BusOpenError, open_bus
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.echo import EchoFilter, bus_echoes
from aebd.runtime.logsetup import set_level
from aebd.runtime.recording import FrameRecorder
from aebd.runtime.rt_setup import collect_outside_loop, page_faults, setup_realtime
from aebd.runtime.sd_notify import SdNotify, WatchdogPolicy, watchdog_interval_ns
from aebd.runtime.stop import StopFlag
from aebd.runtime.trigger import monotonic_loop
from aebd.runtime.vehicle_outputs import OutputChannelError
from aebd.runtime.vehicle_setup import is_icd, open_vehicle_buses, vehicle_stages
from aebd.vehicles import ProfileError, VehicleProfile, load_profile
from aebd.vehicles.channels import ChannelMapError, channel_names, parse_channel_map

log = logging.getLogger("aebd")

#: With [runtime] gc_freeze, a full collection between two cycles this often (5 min).
GC_COLLECT_PERIOD_CYCLES = 150_000

EXIT_OK = 0
EXIT_BUS = 1
EXIT_USAGE = 2


@dataclass(frozen=True, slots=True)
class RunOptions:
    """``aebd run``'s command line after parsing; CLI bus settings override the file's."""

    config_path: Path | None = None
    dbc_path: Path | None = None
    interface: str | None = None
    channel: str | None = None
    bus_args: dict[str, object] = field(default_factory=dict)
    clock: Clock | None = None
    log_path: Path | None = None
    #: None: the profile's default (the ICD bus transmits, cars do not); False: shadow mode
    transmit: bool | None = None
    #: a vehicle profile (name or file); None: the ICD bus
    vehicle: str | None = None
    #: ``ROLE=CHANNEL`` for a profile's channel roles
    channel_map: tuple[str, ...] = ()
    #: ``[HOST:]PORT`` of the live telemetry server, an MCAP file to record (aebd.telemetry)
    telemetry: str | None = None
    record_mcap: Path | None = None


def load_effective_config(opts: RunOptions) -> AebdConfig:
    """The file (or the defaults) with the command line's bus overrides; ConfigError."""
    config = load_config(opts.config_path) if opts.config_path is not None else AebdConfig()
    return with_bus_overrides(config, opts.interface, opts.channel, opts.bus_args, opts.clock)


class _Reloader:
    def __init__(self, opts: RunOptions, cycle: ControlCycle) -> None:
        self.requested = False
        self._opts = opts
        self._cycle = cycle

    def request(self) -> None:
        self.requested = True

    def __call__(self) -> None:
        if not self.requested:
            return
        self.requested = False
        if self._opts.config_path is None:
            log.info("SIGHUP: no configuration file to reload")
            return
        try:
            config = load_effective_config(self._opts)
        except ConfigError as err:
            for line in err.errors:
                log.error("reload rejected, keeping the running configuration: %s", line)
            return
        for note in self._cycle.reconfigure(config):
            log.warning("reload: %s", note)
        set_level(config.runtime.log_level)
        collect_outside_loop()
        log.info("configuration reloaded from %s", self._opts.config_path)


def _open_recorder(path: Path, channel: str) -> FrameRecorder:
    from aebd.logs import LogError, open_recorder  # lazily: only with --log

    try:
        return open_recorder(path, channel=channel)
    except LogError as err:
        raise ConfigError([f"--log {path}: {err}"]) from None


def _install_signals(stop: StopFlag, reload: Callable[[], None]) -> None:
    def on_stop(signum: int, _frame: FrameType | None) -> None:
        stop.set()

    def on_hup(signum: int, _frame: FrameType | None) -> None:
        reload()

    signal.signal(signal.SIGTERM, on_stop)
    signal.signal(signal.SIGINT, on_stop)
    signal.signal(signal.SIGHUP, on_hup)


def run_daemon(opts: RunOptions, stop: StopFlag | None = None) -> int:
    """Run the daemon until stopped; return the exit code (see the module docstring)."""
    try:
        config = load_effective_config(opts)
        db = load_database(opts.dbc_path)
    except ConfigError as err:
        for line in err.errors:
            log.error("%s", line)
        return EXIT_USAGE
    except CodecError as err:
        log.error("%s", err)
        return EXIT_USAGE
    set_level(config.runtime.log_level)
    bus_cfg = config.bus
    try:
        car, names = _vehicle(opts, bus_cfg.channel or "")
    except (ProfileError, ChannelMapError) as err:
        for line in err.errors if isinstance(err, ProfileError) else [str(err)]:
            log.error("%s", line)
        return EXIT_USAGE
    if not bus_cfg.interface or (car is None and not bus_cfg.channel):
        what = "interface" if not bus_cfg.interface else "channel"
        log.error(
            "no CAN %s given: use --%s or set [bus] %s in the configuration", what, what, what
        )
        return EXIT_USAGE
    default_transmit = car.transmit_default if car is not None else True
    transmit = opts.transmit if opts.transmit is not None else default_transmit
    recorder: Any = None
    if opts.log_path is not None:
        try:
            recorder = _open_recorder(opts.log_path, bus_cfg.channel or "can0")
        except ConfigError as err:
            log.error("%s", err.errors[0])
            return EXIT_USAGE
    telemetry = _open_telemetry(opts)
    if telemetry is False:
        if recorder is not None:
            recorder.close()
        return EXIT_USAGE
    try:
        if car is None:
            stages = None
            bus = open_bus(bus_cfg.interface, bus_cfg.channel, bus_cfg.bus_args, AEBD_RECEIVE_IDS)
            where = f"{bus_cfg.interface} channel {bus_cfg.channel}"
        else:
            stages = vehicle_stages(
                config, db, car, transmitting=transmit, bus_clock=bus_cfg.clock == "bus"
            )
            bus = open_vehicle_buses(
                stages[0].codec,
                bus_cfg.interface,
                names,
                bus_cfg.bus_args,
                stages[1].role,
                transmit,
            )
            channels = ", ".join(f"{role}={name}" for role, name in names.items())
            where = f"vehicle {car.name}: {bus_cfg.interface} channels {channels}"
    except (BusOpenError, OutputChannelError) as err:
        log.error("%s", err)
        if recorder is not None:
            recorder.close()
        if telemetry is not None:
            telemetry.close()
        return EXIT_BUS if isinstance(err, BusOpenError) else EXIT_USAGE
    stop = stop or StopFlag()
    cycle = ControlCycle(config, db, stages=stages)
    if telemetry is not None:
        recorder = telemetry.attach(cycle, recorder)
        log.info("%s", telemetry.describe())
    reloader = _Reloader(opts, cycle)
    _install_signals(stop, reloader.request)
    echo = EchoFilter(bus_echoes(bus_cfg.interface, dict(bus_cfg.bus_args)))
    notifier = SdNotify.from_environment()
    interval = watchdog_interval_ns()
    watchdog = WatchdogPolicy(notifier, interval) if interval and notifier.enabled else None
    rt = config.runtime
    for warning in setup_realtime(rt.realtime_priority, rt.mlock, rt.gc_freeze):
        log.warning("%s", warning)
    log.info(
        "aebd started: %s, clock %s%s, dbc %s%s",
        where,
        bus_cfg.clock,
        f" (trigger {rt.trigger})" if bus_cfg.clock == "monotonic" else "",
        db.path,
        f", recording to {opts.log_path}" if opts.log_path else "",
    )
    if not transmit:
        log.warning(
            "shadow mode (listen only): nothing is transmitted; the frames aebd would send "
            "are only recorded%s",
            f" to {opts.log_path}" if opts.log_path else " (no --log given)",
        )
    notifier.ready(f"running on {where} ({bus_cfg.clock} clock)")
    faults_at_start = page_faults()
    try:
        if bus_cfg.clock == "bus":
            _serve_bus_clock(cycle, bus, echo, recorder, stop, reloader, watchdog, transmit)
        else:
            _serve_monotonic(
                cycle, bus, echo, recorder, stop, reloader, watchdog, notifier, transmit
            )
    finally:
        notifier.stopping("shutting down")
        counters = cycle.counters()
        if telemetry is not None:
            telemetry.close()  # the tap is the recorder's second half: close it first
        if recorder is not None:
            recorder.close()
            if getattr(recorder, "dropped", 0):
                log.warning("recorder dropped %d frames", recorder.dropped)
            if getattr(recorder, "error", None):
                log.error("recorder: %s", recorder.error)
        bus.shutdown()
        notifier.close()
    log.info(
        "aebd stopped: %d cycles, %d overruns, %d frames in, %d page faults while running, "
        "last command zero",
        counters.cycles,
        counters.overruns,
        counters.frames_in,
        page_faults() - faults_at_start,
    )
    return EXIT_OK


def _open_telemetry(opts: RunOptions) -> Any:
    """``--telemetry`` / ``--record-mcap``: None (neither), False (an error, logged in
    one line), else the :class:`aebd.telemetry.live.Telemetry` (the `view` extra)."""
    if opts.telemetry is None and opts.record_mcap is None:
        return None
    from aebd.telemetry.live import Telemetry
    from aebd.telemetry.sinks import TelemetryError

    try:
        return Telemetry(opts.telemetry, opts.record_mcap)
    except TelemetryError as err:
        log.error("%s", err)
        return False


def _vehicle(opts: RunOptions, channel: str) -> tuple[VehicleProfile | None, dict[str, str]]:
    """The car profile (None: the ICD bus) and its role -> channel names. With a profile of
    one channel role, ``--channel`` names that channel."""
    if opts.vehicle is None:
        return None, {}
    profile = load_profile(opts.vehicle)
    cmap = parse_channel_map(opts.channel_map, profile)
    if is_icd(profile):
        return None, {}
    if len(profile.channels) == 1 and channel and not cmap:
        cmap = {next(iter(profile.channels)): channel}
    return profile, channel_names(profile, cmap)


def _serve_bus_clock(
    cycle: ControlCycle,
    bus: Any,
    echo: EchoFilter,
    recorder: Any,
    stop: StopFlag,
    reloader: _Reloader,
    watchdog: WatchdogPolicy | None,
    transmit: bool,
) -> None:
    server = BusClockServer(cycle, bus, echo=echo, recorder=recorder, transmit=transmit)

    def between() -> None:
        reloader()
        if watchdog is not None:
            watchdog.update(time.monotonic_ns(), server.ticks_served + 1, 0)

    try:
        server.serve(stop, between)
    finally:
        server.shutdown()
    log.info(
        "bus clock: %d ticks served, %d repeats answered",
        server.ticks_served,
        server.repeats_answered,
    )


def _serve_monotonic(
    cycle: ControlCycle,
    bus: Any,
    echo: EchoFilter,
    recorder: Any,
    stop: StopFlag,
    reloader: _Reloader,
    watchdog: WatchdogPolicy | None,
    notifier: SdNotify,
    transmit: bool,
) -> None:
    last_status = [""]
    collect_every = GC_COLLECT_PERIOD_CYCLES if cycle.config.runtime.gc_freeze else 0

    def on_cycle(cycles: int, overruns: int) -> None:
        reloader()
        if collect_every and cycles % collect_every == 0:
            collect_outside_loop()  # between cycles; see rt.freeze_gc
        if watchdog is not None:
            watchdog.update(time.monotonic_ns(), cycles, overruns)
        if notifier.enabled and cycles % 500 == 0:
            out = cycle.last_outputs
            text = (
                f"state {out.state.name if out else '?'}, faults "
                f"{fault_names(cycle.fault_flags)}, overruns {overruns}"
            )
            if text != last_status[0]:
                last_status[0] = text
                notifier.status(text)

    loop = monotonic_loop(
        cycle, bus, echo=echo, recorder=recorder, on_cycle=on_cycle, transmit=transmit
    )
    try:
        loop.run(stop)
    except BaseException:
        loop.shutdown()
        raise
