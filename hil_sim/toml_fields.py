"""Typed readers of TOML values for the scenario schema: each error is one line, KEY: REASON."""

from __future__ import annotations

import math
from typing import Any

KPH = 1.0 / 3.6


class ScenarioError(ValueError):
    """One line: ``KEY: REASON``."""


def check_keys(table: dict[str, Any], prefix: str, allowed: set[str]) -> None:
    for key in table:
        if key not in allowed:
            raise ScenarioError(
                f"{prefix}{key}: unknown key (allowed: {', '.join(sorted(allowed))})"
            )


def read_table(data: dict[str, Any], key: str, prefix: str = "") -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ScenarioError(f"{prefix}{key}: must be a table")
    return value


def read_num(
    t: dict[str, Any],
    key: str,
    prefix: str,
    default: float | None = None,
    lo: float = -math.inf,
    hi: float = math.inf,
) -> float:
    if key not in t:
        if default is None:
            raise ScenarioError(f"{prefix}{key}: missing (a number is required)")
        return default
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(f"{prefix}{key}: must be a finite number, got {v!r}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{prefix}{key}: {v!r} out of range [{lo}, {hi}]")
    return float(v)


def read_opt_num(
    t: dict[str, Any], key: str, prefix: str, lo: float = -math.inf, hi: float = math.inf
) -> float | None:
    return read_num(t, key, prefix, 0.0, lo, hi) if key in t else None


def read_bool(t: dict[str, Any], key: str, prefix: str, default: bool | None = None) -> bool:
    if key not in t:
        if default is None:
            raise ScenarioError(f"{prefix}{key}: missing (true or false is required)")
        return default
    v = t[key]
    if not isinstance(v, bool):
        raise ScenarioError(f"{prefix}{key}: must be true or false, got {v!r}")
    return v


def read_str(t: dict[str, Any], key: str, prefix: str, default: str | None = None) -> str:
    if key not in t:
        if default is None:
            raise ScenarioError(f"{prefix}{key}: missing (a string is required)")
        return default
    v = t[key]
    if not isinstance(v, str):
        raise ScenarioError(f"{prefix}{key}: must be a string, got {v!r}")
    return v


def read_speed(t: dict[str, Any], base: str, prefix: str, default: float | None = None) -> float:
    """``BASE_kph`` or ``BASE_mps`` (exactly one), in m/s."""
    kph, mps = f"{base}_kph", f"{base}_mps"
    if kph in t and mps in t:
        raise ScenarioError(f"{prefix}{kph}: give {kph} or {mps}, not both")
    if kph in t:
        return read_num(t, kph, prefix, lo=0.0, hi=360.0) * KPH
    if mps in t or default is None:
        return read_num(t, mps, prefix, default, lo=0.0, hi=100.0)
    return default


def read_events(t: dict[str, Any], key: str, prefix: str) -> tuple[tuple[float, float], ...]:
    raw = t.get(key, [])
    if not isinstance(raw, list):
        raise ScenarioError(f"{prefix}{key}: must be a list of [time_s, value] pairs")
    out: list[tuple[float, float]] = []
    for i, item in enumerate(raw):
        if (
            not isinstance(item, list)
            or len(item) != 2
            or not all(isinstance(x, int | float) for x in item)
        ):
            raise ScenarioError(f"{prefix}{key}[{i}]: must be a [time_s, value] pair of numbers")
        out.append((float(item[0]), float(item[1])))
    if [e[0] for e in out] != sorted(e[0] for e in out):
        raise ScenarioError(f"{prefix}{key}: events must be in time order")
    return tuple(out)
