"""The daemon's TOML configuration, read once into a validated frozen :class:`AebdConfig`.

Sections (``etc/aebd.toml`` lists every key with its default and meaning):

* ``[bus]`` interface, channel, clock (``"monotonic"`` or ``"bus"``), ``[bus.bus_args]``
  (keywords passed to :class:`can.Bus`);
* ``[inputs]`` radar_period_s;
* ``[plausibility]`` the fields of :class:`aebd.core.plausibility.PlausibilityParams`;
* ``[lead_consistency]`` the fields of
  :class:`aebd.core.lead_consistency.LeadConsistencyParams` (FULL only on a confirmed lead);
* ``[runtime]`` status_period_cycles, spin_margin_us, realtime_priority, mlock, gc_freeze,
  log_level, drain_max_frames, drain_max_us, trigger;
* ``[vehicle]``, ``[tyre]``, ``[algorithm]``, ``[estimator]``: the fields of
  :mod:`aebd.core.params`'s dataclasses, by name (built from :func:`dataclasses.fields`, so
  a new core field needs no change here);
* ``[activation]`` the fields of :class:`aebd.core.activation.ActivationParams` (the
  activation gate; ``enabled = false``: the seed's activation).

Unknown sections or keys, wrong types and bad values are all reported, one line each
(``FILE: section.key = value: reason``), by :class:`ConfigError`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal, TypeVar

from aebd.config_profiles import DEFAULT_PROFILE, PROFILES, with_profile
from aebd.core.activation import ActivationParams
from aebd.core.lead_consistency import LeadConsistencyParams
from aebd.core.params import AlgorithmParams, ControllerParams, LeadEstimatorParams
from aebd.core.plausibility import PlausibilityParams
from aebd.physics.params import ParameterError, TyreParams, VehicleParams

Clock = Literal["monotonic", "bus"]
LogLevel = Literal["debug", "info", "warning", "error"]
#: ``[runtime] trigger``: "tick", a cycle on each 2 ms deadline; "radar", a cycle as soon as
#: a radar sample is complete, and on the deadline when 2 ms passed without one
#: (:mod:`aebd.runtime.trigger`)
Trigger = Literal["tick", "radar"]

#: ICD: AEB_STATUS every 20 ms or faster.
MAX_STATUS_PERIOD_S = 0.020


class ConfigError(ValueError):
    """The configuration is not usable; ``errors`` holds one line per problem."""

    def __init__(self, errors: list[str]) -> None:
        super().__init__("\n".join(errors))
        self.errors = list(errors)


@dataclass(frozen=True, slots=True)
class BusConfig:
    """``[bus]``: which python-can bus to open and which clock drives the control cycle."""

    interface: str | None = None
    channel: str | None = None
    bus_args: Mapping[str, object] = field(default_factory=dict)
    clock: Clock = "monotonic"


@dataclass(frozen=True, slots=True)
class InputsConfig:
    """``[inputs]``: expected period of RADAR_LEAD (2 ms default; real radars 10-50 ms)."""

    radar_period_s: float = 0.002


@dataclass(frozen=True, slots=True)
class RuntimeConfig:
    """``[runtime]``: pacing, real-time setup and logging of the daemon."""

    status_period_cycles: int = 10  # AEB_STATUS every N control cycles (ICD: <= 20 ms)
    spin_margin_us: int = 200  # busy-wait this long before each deadline (CPU vs jitter)
    realtime_priority: int = 0  # SCHED_FIFO priority 1..99; 0 = leave the scheduler alone
    mlock: bool = False  # mlockall(MCL_CURRENT | MCL_FUTURE)
    gc_freeze: bool = False  # gc.collect(); gc.freeze(); gc.disable() around the loop
    log_level: LogLevel = "info"
    drain_max_frames: int = 64  # frames taken off the bus per monotonic cycle at most
    drain_max_us: int = 1000  # microseconds of draining per monotonic cycle at most
    trigger: Trigger = "radar"  # monotonic clock: "radar" (+ a cycle per radar sample) or "tick"


@dataclass(frozen=True, slots=True)
class AebdConfig:
    """Everything the daemon reads from its configuration file."""

    bus: BusConfig = field(default_factory=BusConfig)
    inputs: InputsConfig = field(default_factory=InputsConfig)
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)
    plausibility: PlausibilityParams = field(default_factory=PlausibilityParams)
    lead_consistency: LeadConsistencyParams = field(default_factory=LeadConsistencyParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    source: str = "<defaults>"
    #: ``[algorithm] profile``: the named configuration the file starts from
    #: (:mod:`aebd.config_profiles`; ``"default"``: the built-in defaults)
    profile: str = DEFAULT_PROFILE
    #: the ``[estimator]`` keys the configuration gave (a car profile's input stage fills
    #: in its own defaults for the others: aebd.runtime.vehicle_inputs)
    estimator_keys: frozenset[str] = frozenset()


_T = TypeVar("_T")


def _fmt(value: object) -> str:
    return repr(value) if not isinstance(value, dict) else "{...}"


def _default_of(f: Any) -> object:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return None


def _coerce(section: str, key: str, value: object, default: object, errors: list[str]) -> object:
    """Check ``value`` against the type of the field's default; return it typed or MISSING."""
    where = f"{section}.{key} = {_fmt(value)}"
    if isinstance(default, bool):
        if not isinstance(value, bool):
            errors.append(f"{where}: must be true or false")
            return MISSING
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            errors.append(f"{where}: must be an integer")
            return MISSING
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            errors.append(f"{where}: must be a number")
            return MISSING
        if not math.isfinite(value):
            errors.append(f"{where}: must be a finite number")
            return MISSING
        return float(value)
    if isinstance(default, str) or default is None:
        if not isinstance(value, str):
            errors.append(f"{where}: must be a string")
            return MISSING
        return value
    if isinstance(default, Mapping):
        if not isinstance(value, dict):
            errors.append(f"{where}: must be a table")
            return MISSING
        return dict(value)
    errors.append(f"{where}: unsupported setting")  # pragma: no cover - new field type
    return MISSING


def _build(
    cls: type[_T], section: str, table: object, errors: list[str], skip: tuple[str, ...] = ()
) -> _T | None:
    """Build ``cls`` from a TOML table: unknown keys, types and the dataclass's own checks."""
    if table is None:
        table = {}
    if not isinstance(table, dict):
        errors.append(f"{section} = {_fmt(table)}: must be a table ([{section}])")
        return None
    known = {f.name: f for f in fields(cls) if f.name not in skip}  # type: ignore[arg-type]
    kwargs: dict[str, object] = {}
    for key, value in table.items():
        f = known.get(key)
        if f is None:
            hint = ", ".join(sorted(known))
            errors.append(f"{section}.{key} = {_fmt(value)}: unknown key (known: {hint})")
            continue
        typed = _coerce(section, key, value, _default_of(f), errors)
        if typed is not MISSING:
            kwargs[key] = typed
    try:
        built = cls(**kwargs)
    except ParameterError as err:
        errors.append(str(err))
        return None
    except (TypeError, ValueError) as err:
        errors.append(f"{section}: {err}")
        return None
    return built  # also with errors in ``errors``: later checks still see the rest


def _check_bus(bus: BusConfig, errors: list[str]) -> None:
    if bus.clock not in ("monotonic", "bus"):
        errors.append(f"bus.clock = {bus.clock!r}: must be 'monotonic' or 'bus'")
    for key, value in bus.bus_args.items():
        if not isinstance(value, str | int | float | bool):
            errors.append(f"bus.bus_args.{key} = {_fmt(value)}: must be a string, number or bool")
    for name in ("interface", "channel"):
        value = getattr(bus, name)
        if value is not None and not value.strip():
            errors.append(f"bus.{name} = {value!r}: must not be empty")


def _check_runtime(rt: RuntimeConfig, control_period_s: float, errors: list[str]) -> None:
    status_period_s = rt.status_period_cycles * control_period_s
    if rt.status_period_cycles < 1 or status_period_s > MAX_STATUS_PERIOD_S + 1e-12:
        errors.append(
            f"runtime.status_period_cycles = {rt.status_period_cycles}: must be >= 1 and make "
            f"AEB_STATUS at least every 20 ms ({status_period_s * 1e3:g} ms at "
            f"algorithm.control_period_s = {control_period_s})"
        )
    if not 0 <= rt.spin_margin_us <= 5000:
        errors.append(f"runtime.spin_margin_us = {rt.spin_margin_us}: must be in [0, 5000]")
    if not 0 <= rt.realtime_priority <= 99:
        errors.append(
            f"runtime.realtime_priority = {rt.realtime_priority}: must be 0 (off) or 1..99"
        )
    if not 1 <= rt.drain_max_frames <= 4096:
        errors.append(f"runtime.drain_max_frames = {rt.drain_max_frames}: must be in [1, 4096]")
    if not 1 <= rt.drain_max_us <= 1_000_000:
        errors.append(f"runtime.drain_max_us = {rt.drain_max_us}: must be in [1, 1000000]")
    if rt.trigger not in ("tick", "radar"):
        errors.append(f"runtime.trigger = {rt.trigger!r}: must be 'tick' or 'radar'")
    if rt.log_level not in ("debug", "info", "warning", "error"):
        errors.append(
            f"runtime.log_level = {rt.log_level!r}: must be debug, info, warning or error"
        )


def parse_config(doc: Mapping[str, object], source: str = "<string>") -> AebdConfig:
    """Validate a parsed TOML document; raise :class:`ConfigError` listing every problem.

    ``[algorithm] profile`` names the configuration the other keys start from
    (:mod:`aebd.config_profiles`): its keys fill in what the document does not set.
    """
    errors: list[str] = []
    profile, doc = _resolve_profile(doc, errors)
    sections = (
        "bus",
        "inputs",
        "plausibility",
        "lead_consistency",
        "runtime",
        "vehicle",
        "tyre",
        "algorithm",
        "estimator",
        "activation",
    )
    for name, value in doc.items():
        if name not in sections:
            errors.append(
                f"{name} = {_fmt(value)}: unknown section or key (known: {', '.join(sections)})"
            )
    bus = _build(BusConfig, "bus", doc.get("bus"), errors)
    inputs = _build(InputsConfig, "inputs", doc.get("inputs"), errors)
    plaus = _build(PlausibilityParams, "plausibility", doc.get("plausibility"), errors)
    lead = _build(LeadConsistencyParams, "lead_consistency", doc.get("lead_consistency"), errors)
    runtime = _build(RuntimeConfig, "runtime", doc.get("runtime"), errors)
    vehicle = _build(VehicleParams, "vehicle", doc.get("vehicle"), errors)
    tyre = _build(TyreParams, "tyre", doc.get("tyre"), errors)
    algorithm = _build(AlgorithmParams, "algorithm", doc.get("algorithm"), errors)
    est_doc = doc.get("estimator")
    estimator = _build(LeadEstimatorParams, "estimator", est_doc, errors)
    activation = _build(ActivationParams, "activation", doc.get("activation"), errors)
    if bus is not None:
        _check_bus(bus, errors)
    if inputs is not None and inputs.radar_period_s <= 0.0:
        errors.append(f"inputs.radar_period_s = {inputs.radar_period_s}: must be > 0")
    if inputs is not None and inputs.radar_period_s > 0.1:
        errors.append(f"inputs.radar_period_s = {inputs.radar_period_s}: must be <= 0.1 s")
    if runtime is not None:
        period_s = (algorithm or AlgorithmParams()).control_period_s
        _check_runtime(runtime, period_s, errors)
    if errors:
        raise ConfigError([f"{source}: {line}" for line in errors])
    assert bus and inputs and plaus and lead and runtime and vehicle and tyre and algorithm
    assert estimator and activation
    return AebdConfig(
        bus=bus,
        inputs=inputs,
        runtime=runtime,
        plausibility=plaus,
        lead_consistency=lead,
        controller=ControllerParams(
            vehicle=vehicle,
            tyre=tyre,
            algorithm=algorithm,
            estimator=estimator,
            activation=activation,
        ),
        source=source,
        profile=profile,
        estimator_keys=frozenset(est_doc) if isinstance(est_doc, Mapping) else frozenset(),
    )


def _resolve_profile(
    doc: Mapping[str, object], errors: list[str]
) -> tuple[str, Mapping[str, object]]:
    """(profile name, the document without ``algorithm.profile``, the profile filled in)."""
    alg = doc.get("algorithm")
    if not isinstance(alg, Mapping) or "profile" not in alg:
        return DEFAULT_PROFILE, doc
    name = alg["profile"]
    rest = {k: v for k, v in alg.items() if k != "profile"}
    doc = {**doc, "algorithm": rest}
    if not isinstance(name, str) or name not in PROFILES:
        known = ", ".join(PROFILES)
        errors.append(f"algorithm.profile = {_fmt(name)}: unknown profile (known: {known})")
        return DEFAULT_PROFILE, doc
    return name, with_profile(doc, name)


def profile_config(name: str) -> AebdConfig:
    """The built-in configuration of a named profile (``[algorithm] profile = name`` alone)."""
    return parse_config({"algorithm": {"profile": name}}, source=f"<profile {name}>")


def load_config(path: Path) -> AebdConfig:
    """Read and validate a TOML file; :class:`ConfigError` (one line per problem) otherwise."""
    try:
        text = path.read_bytes()
    except OSError as err:
        raise ConfigError([f"{path}: cannot read: {err.strerror or err}"]) from None
    try:
        doc = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise ConfigError([f"{path}: not UTF-8 text: {err.reason}"]) from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError([f"{path}: TOML syntax error: {err}"]) from None
    return parse_config(doc, source=str(path))


def with_bus_overrides(
    config: AebdConfig,
    interface: str | None = None,
    channel: str | None = None,
    bus_args: Mapping[str, object] | None = None,
    clock: Clock | None = None,
) -> AebdConfig:
    """The command line overrides the file's ``[bus]`` section (bus_args merge, CLI wins)."""
    from dataclasses import replace

    merged = dict(config.bus.bus_args)
    merged.update(bus_args or {})
    bus = BusConfig(
        interface=interface if interface is not None else config.bus.interface,
        channel=channel if channel is not None else config.bus.channel,
        bus_args=merged,
        clock=clock if clock is not None else config.bus.clock,
    )
    return replace(config, bus=bus)
