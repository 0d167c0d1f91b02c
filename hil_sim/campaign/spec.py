"""Campaign files: TOML, validated into a frozen :class:`CampaignSpec` (one-line errors).

```toml
name = "my_study"              # default: file stem
description = "..."
seed = 1                       # every run's seed derives from it (and the run's cell)
controller = "aebd"            # hil_sim.controllers entry point, or "module:function"
vehicle = "toyota_rav4_2017"   # optional car profile (name or file): its frames, channels, plant
standard = "euro_ncap_ccr"     # optional built-in grid: euro_ncap_ccr | un_r152
cells = ["CCRs", "CCRb 12 m -6 m/s2"]  # optional: only these grids or cells of the standard
scenarios = ["paper_full"]     # optional base scenarios (built-in names or files)
samples = 1                    # draws of the random axes per grid point
time_limit_s = 300             # per run (wall time); over it: an error row
keep_traces = "failed"         # figure + trace for: "failed" runs | "all" | "none"

[aebd]                         # controller configuration for every run
algorithm = { ttc_brake_s = 5.0 }

[[axis]]                       # a grid axis: every value
key = "aebd.algorithm.ttc_brake_s"
values = [4.0, 5.0]

[[axis]]                       # a random axis: one draw per sample, seeded
key = "road.friction"
dist = "uniform"               # uniform (low, high) | normal (mean, sd[, low, high])
low = 0.4                      # | choice (values) | randint (low, high inclusive)
high = 1.0

[[criterion]]
metric = "collision"           # any metric of the run's row
op = "=="                      # == != < <= > >=
value = false
name = "no_collision"          # default: metric op value

[report]
heatmaps = [["road.friction", "lead.segments[0].accel_mps2"]]  # axis pairs (default: picked)
```

A key of an axis is a dotted path into the scenario document (``docs.py``); ``aebd.X.Y``
sets the controller's configuration ``[X] Y`` for that run.
"""

from __future__ import annotations

import math
import operator
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from aebd.vehicles import ProfileError, load_profile
from hil_sim.campaign.docs import check_path
from hil_sim.campaign.standards import STANDARDS
from hil_sim.toml_fields import ScenarioError, check_keys, read_num, read_str

Dist = Literal["grid", "uniform", "normal", "choice", "randint"]
Scalar = bool | int | float | str
_COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}
OPS = tuple(_COMPARE)
KEEP = ("failed", "all", "none")


class CampaignError(ValueError):
    """One line: ``FILE: KEY: REASON``."""


@dataclass(frozen=True, slots=True)
class Axis:
    key: str
    dist: Dist
    values: tuple[Scalar, ...] = ()
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    sd: float = 0.0

    @property
    def random(self) -> bool:
        return self.dist != "grid"


@dataclass(frozen=True, slots=True)
class Criterion:
    name: str
    metric: str
    op: str
    value: Scalar

    def check(self, actual: object) -> bool:
        if actual is None:
            return False
        try:
            return bool(_COMPARE[self.op](actual, self.value))
        except TypeError:
            return False


@dataclass(frozen=True, slots=True)
class CampaignSpec:
    name: str
    description: str
    seed: int
    controller: str
    standard: str | None
    cells: tuple[str, ...]
    scenarios: tuple[str, ...]
    samples: int
    time_limit_s: float
    keep_traces: str
    aebd: dict[str, Any]
    axes: tuple[Axis, ...]
    criteria: tuple[Criterion, ...]
    source: str = ""
    base_dir: str = "."
    #: a car profile (its frames on its channels, the plant on its parameters); None: ICD bus
    vehicle: str | None = None


def _scalar(v: object, where: str) -> Scalar:
    if isinstance(v, bool | int | str) or (isinstance(v, float) and math.isfinite(v)):
        return v
    raise ScenarioError(f"{where}: must be a number, bool or string, got {v!r}")


def _axis(t: object, i: int) -> Axis:
    p = f"axis[{i}]."
    if not isinstance(t, dict):
        raise ScenarioError(f"axis[{i}]: must be a table ([[axis]])")
    key = read_str(t, "key", p)
    try:
        check_path(key)
    except ScenarioError as e:
        raise ScenarioError(f"{p}key: {e}") from None
    dist = read_str(t, "dist", p, "grid" if "values" in t else "")
    allowed = {
        "grid": {"values"},
        "choice": {"values"},
        "uniform": {"low", "high"},
        "randint": {"low", "high"},
        "normal": {"mean", "sd", "low", "high"},
    }
    if dist not in allowed:
        raise ScenarioError(f"{p}dist: {dist!r} is not one of {', '.join(allowed)} (or values)")
    check_keys(t, p, {"key", "dist"} | allowed[dist])
    if dist in ("grid", "choice"):
        raw = t.get("values")
        if not isinstance(raw, list) or not raw:
            raise ScenarioError(f"{p}values: must be a non-empty list")
        vals = tuple(_scalar(v, f"{p}values[{j}]") for j, v in enumerate(raw))
        return Axis(key, dist, vals)  # type: ignore[arg-type]
    if dist == "normal":
        sd = read_num(t, "sd", p, lo=0.0)
        return Axis(
            key,
            "normal",
            mean=read_num(t, "mean", p),
            sd=sd,
            low=read_num(t, "low", p, -math.inf),
            high=read_num(t, "high", p, math.inf),
        )
    low = read_num(t, "low", p)
    high = read_num(t, "high", p, lo=low)
    if dist == "randint" and (low != int(low) or high != int(high)):
        raise ScenarioError(f"{p}low: randint takes whole numbers")
    return Axis(key, dist, low=low, high=high)  # type: ignore[arg-type]


def _criterion(t: object, i: int) -> Criterion:
    p = f"criterion[{i}]."
    if not isinstance(t, dict):
        raise ScenarioError(f"criterion[{i}]: must be a table ([[criterion]])")
    check_keys(t, p, {"name", "metric", "op", "value"})
    metric = read_str(t, "metric", p)
    op = read_str(t, "op", p, "==")
    if op not in OPS:
        raise ScenarioError(f"{p}op: {op!r} is not one of {' '.join(OPS)}")
    if "value" not in t:
        raise ScenarioError(f"{p}value: missing")
    value = _scalar(t["value"], f"{p}value")
    name = read_str(t, "name", p, f"{metric} {op} {value}")
    return Criterion(name, metric, op, value)


def _check_report(t: object, axis_keys: list[str]) -> None:
    if not isinstance(t, dict):
        raise ScenarioError("report: must be a table ([report])")
    check_keys(t, "report.", {"heatmaps"})
    maps = t.get("heatmaps", [])
    if not isinstance(maps, list):
        raise ScenarioError("report.heatmaps: must be a list of [x_key, y_key] pairs")
    for i, pair in enumerate(maps):
        if not (isinstance(pair, list) and len(pair) == 2 and all(k in axis_keys for k in pair)):
            raise ScenarioError(
                f"report.heatmaps[{i}]: must be a pair of axis keys (axes: {', '.join(axis_keys)})"
            )


def parse_campaign(data: dict[str, Any], stem: str, base_dir: Path, source: str) -> CampaignSpec:
    check_keys(
        data,
        "",
        {
            "name",
            "description",
            "seed",
            "controller",
            "vehicle",
            "standard",
            "cells",
            "scenarios",
            "samples",
            "time_limit_s",
            "keep_traces",
            "aebd",
            "axis",
            "criterion",
            "report",
        },
    )
    seed = data.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed: must be a non-negative integer, got {seed!r}")
    standard = data.get("standard")
    if standard is not None and standard not in STANDARDS:
        raise ScenarioError(f"standard: {standard!r} is not one of {', '.join(STANDARDS)}")
    cells = data.get("cells", [])
    if not isinstance(cells, list) or not all(isinstance(c, str) for c in cells):
        raise ScenarioError("cells: must be a list of grid names or cell labels")
    if cells and standard is None:
        raise ScenarioError("cells: only with a standard")
    if cells and isinstance(standard, str):
        std = STANDARDS[standard]()
        names = {c.grid for c in std.cells} | {c.label for c in std.cells}
        for c in cells:
            if c not in names:
                raise ScenarioError(f"cells: {c!r} is not a grid or cell of {standard}")
    scen = data.get("scenarios", [])
    if not isinstance(scen, list) or not all(isinstance(s, str) for s in scen):
        raise ScenarioError("scenarios: must be a list of scenario names or files")
    if not scen and standard is None:
        raise ScenarioError("scenarios: give base scenarios, a standard, or both")
    samples = data.get("samples", 1)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 10**6:
        raise ScenarioError(f"samples: must be an integer in [1, 1000000], got {samples!r}")
    keep = read_str(data, "keep_traces", "", "failed")
    if keep not in KEEP:
        raise ScenarioError(f"keep_traces: {keep!r} is not one of {', '.join(KEEP)}")
    aebd = data.get("aebd", {})
    if not isinstance(aebd, dict) or not all(isinstance(v, dict) for v in aebd.values()):
        raise ScenarioError("aebd: must be tables of the controller's configuration")
    axes_raw = data.get("axis", [])
    crit_raw = data.get("criterion", [])
    if not isinstance(axes_raw, list):
        raise ScenarioError("axis: must be an array of tables ([[axis]])")
    if not isinstance(crit_raw, list):
        raise ScenarioError("criterion: must be an array of tables ([[criterion]])")
    axes = tuple(_axis(t, i) for i, t in enumerate(axes_raw))
    keys = [a.key for a in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise ScenarioError(f"axis: key {k!r} appears twice")
    _check_report(data.get("report", {}), keys)
    vehicle = _vehicle(data, base_dir)
    return CampaignSpec(
        name=read_str(data, "name", "", stem),
        description=read_str(data, "description", "", ""),
        seed=seed,
        controller=read_str(data, "controller", "", "aebd"),
        standard=standard,
        cells=tuple(cells),
        scenarios=tuple(scen),
        samples=samples if any(a.random for a in axes) else 1,
        time_limit_s=read_num(data, "time_limit_s", "", 300.0, lo=0.001, hi=86400.0),
        keep_traces=keep,
        aebd=aebd,
        axes=axes,
        criteria=tuple(_criterion(t, i) for i, t in enumerate(crit_raw)),
        source=source,
        base_dir=str(base_dir),
        vehicle=vehicle,
    )


def _vehicle(data: dict[str, Any], base_dir: Path) -> str | None:
    """``vehicle``: a shipped car profile's name or a profile file (relative to the campaign
    file); ``"icd"`` or absent: None (the ICD bus). A bad one: one line."""
    name = read_str(data, "vehicle", "", "icd")
    if name == "icd":
        return None
    if name.endswith(".toml") and not Path(name).is_absolute():
        name = str(base_dir / name)
    try:
        load_profile(name)
    except ProfileError as e:
        raise ScenarioError(f"vehicle: {e.errors[0] if e.errors else e}") from None
    return name


def load_campaign(name_or_file: str) -> CampaignSpec:
    """A shipped campaign by name (``hil_sim/campaigns/NAME.toml``) or a file."""
    from importlib import resources

    path = Path(name_or_file)
    if not name_or_file.endswith(".toml") and not path.exists():
        res = resources.files("hil_sim") / "campaigns" / f"{name_or_file}.toml"
        if not res.is_file():
            raise CampaignError(f"{name_or_file}: no such campaign file or shipped campaign")
        path = Path(str(res))
    if not path.is_file():
        raise CampaignError(f"{name_or_file}: no such campaign file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8", errors="replace"))
    except tomllib.TOMLDecodeError as e:
        raise CampaignError(f"{path}: not valid TOML: {e}") from None
    try:
        return parse_campaign(data, path.stem, path.parent, str(path))
    except ScenarioError as e:
        raise CampaignError(f"{path}: {e}") from None
