"""One run, in process: the simulator and the controller plugin on a PairBus, one thread.

:func:`execute_run` never raises for a run's own failure: an exception or the time limit
becomes a row with ``status`` "error" or "timeout" and the traceback. The row holds the
parameters, the seed, every metric of the JSON report (nested tables flattened), the
verdict of each criterion and of the standard's rule, the wall time, the aebd version and the
hash of the sources. The figure (Fig. 11/12 style) and the trace come back only for runs that
failed or when asked for (``keep``).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
import os
import socket
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from aebd.codec import load_database
from aebd.vehicles import VehicleProfile, load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.campaign.controller import Attach, attach_vehicle, close_pump, load_controller
from hil_sim.campaign.runs import RunSpec, column
from hil_sim.campaign.spec import Criterion
from hil_sim.campaign.standards import STANDARDS, Standard, Verdict
from hil_sim.car_channels import pair_channels
from hil_sim.pairbus import PairBus
from hil_sim.report import arrays
from hil_sim.scenario import Scenario
from hil_sim.session import RunResult, run_scenario

KPH = 3.6
#: Columns that differ from one execution to the next (wall times, where it ran).
VOLATILE = (
    "run_wall_s",
    "sim_wall_s",
    "wall_s",
    "x_realtime",
    "startup_s",
    "worker",
    "attempt",
)


class RunTimeLimitError(RuntimeError):
    pass


@dataclass(frozen=True, slots=True)
class Outcome:
    row: dict[str, Any]
    figure_png: bytes | None = None
    trace_npz: bytes | None = None


@cache
def source_hash() -> str:
    """SHA-256 of every Python source of aebd and hil_sim and of the DBC, in path order."""
    import hil_sim

    root = Path(hil_sim.__file__).resolve().parent.parent
    h = hashlib.sha256()
    files = sorted([*root.joinpath("aebd").rglob("*.py"), *root.joinpath("hil_sim").rglob("*.py")])
    dbc = root / "dbc" / "aeb.dbc"
    for path in [*files, dbc] if dbc.is_file() else files:
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


@cache
def standard(name: str) -> Standard:
    """A built-in standard, built once per process (its cells are only read)."""
    return STANDARDS[name]()


@cache
def aebd_version() -> str:
    try:
        return version("aebd")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def flatten_report(rep: dict[str, Any]) -> dict[str, Any]:
    """Scalars as they are, tables of scalars as ``KEY__SUB``, lists and the rest as JSON."""
    out: dict[str, Any] = {}
    for key, value in rep.items():
        if key in ("brake_cmd_hex", "description"):
            continue
        if isinstance(value, dict) and all(
            isinstance(v, bool | int | float | str) for v in value.values()
        ):
            for sub, v in value.items():
                out[f"{key}__{sub}"] = v
        elif isinstance(value, dict | list | tuple):
            out[f"{key}_json"] = json.dumps(value)
        else:
            out[key] = value
    return out


#: [R152] 5.2.1.2: emergency braking is a braking demand of at least 5.0 m/s².
R152_EMERGENCY_DEMAND_MPS2 = 5.0


def brake_demand(result: RunResult) -> tuple[float | None, float]:
    """(the first tick whose brake request asks for at least 5.0 m/s², in any zone, or None;
    the highest deceleration any request asked for). A request's deceleration is its pressure
    through the vehicle's brake gain, 4 G P / (m r) (docs/algorithm.md; no drag, grade or
    slip: what was asked, not what the car did)."""
    veh = result.sim.scenario.plant.vehicle
    per_mpa = veh.brake_torque_nm_per_mpa / (veh.mass_kg * veh.rolling_radius_m)
    demand = np.asarray(result.sim.trace.pressure_cmd_mpa) * per_mpa
    if not demand.size:
        return None, 0.0
    k = np.flatnonzero(demand >= R152_EMERGENCY_DEMAND_MPS2)
    start = round(float(result.sim.trace.t_s[int(k[0])]), 4) if k.size else None
    return start, round(float(demand.max()), 3)


def _after(start: float | None, fcw: float | None) -> float | None:
    return None if fcw is None or start is None else round(start - fcw, 4)


def derived_metrics(
    run: RunSpec, rep: dict[str, Any], emergency_s: float | None = None
) -> dict[str, Any]:
    """Protocol figures from the report: impact and initial relative speed, speed reduction
    (km/h), and the warning's lead on emergency braking, R152's way (``warning_lead_s``: on
    the first request of at least 5.0 m/s², ``emergency_s``; a run with none, on what
    follows) and on FULL braking (``warning_lead_full_s``: FULL, or the first brake request
    when FULL never comes)."""
    sc = run.scenario_doc
    ego = sc.get("ego", {})
    lead = sc.get("lead", {})
    v_ego = float(ego.get("speed_kph", float(ego.get("speed_mps", 0.0)) * KPH))
    v_lead = float(lead.get("speed_kph", float(lead.get("speed_mps", 0.0)) * KPH))
    initial = v_ego - v_lead
    impact = float(rep["impact_speed_mps"]) * KPH if rep["collision"] else 0.0
    fcw = rep.get("first_fcw_s")
    full_start = rep.get("first_full_s")
    if full_start is None:
        full_start = rep.get("first_brake_request_s")
    start = emergency_s if emergency_s is not None else full_start
    return {
        "initial_rel_speed_kph": round(initial, 3),
        "impact_speed_kph": round(impact, 3),
        "speed_reduction_kph": round(initial - impact, 3) if rep["collision"] else initial,
        "warning_lead_s": _after(start, fcw),
        "warning_lead_full_s": _after(full_start, fcw),
    }


def evaluate(run: RunSpec, row: dict[str, Any], criteria: tuple[Criterion, ...]) -> None:
    """Criteria and the standard's rule, into the row; ``passed``: all of them and no error."""
    ok = row["status"] == "ok"
    for c in criteria:
        met = ok and c.check(row.get(c.metric))
        row[column("c_", c.name)] = met
        ok = ok and met
    verdict: Verdict | None = None
    if run.standard is not None and run.cell_index >= 0:
        cell = standard(run.standard).cells[run.cell_index]
        if row["status"] == "ok":
            verdict = cell.judge(row)
        else:
            verdict = Verdict(0.0, False, cell.judge({"impact_speed_kph": math.inf}).rule)
        row["score"] = verdict.score
        row["rule"] = verdict.rule
        row["rule_pass"] = verdict.passed
        ok = ok and verdict.passed
    row["passed"] = ok


def _figure(result: RunResult) -> bytes:
    from hil_sim.plot import plot_run

    with tempfile.TemporaryDirectory(prefix="hil_sim-fig-") as tmp:
        path = Path(tmp) / "run.png"
        plot_run(result.sim, result.log, path)
        return path.read_bytes()


def _trace(result: RunResult) -> bytes:
    buf = io.BytesIO()
    payload: dict[str, Any] = dict(arrays(result.sim.trace))
    payload["brake_cmd_hex"] = np.array(result.log.cmd_hex)
    np.savez_compressed(buf, **payload)
    return buf.getvalue()


def quiet_logs() -> None:
    """No log lines from runs: a controller's events (state changes, faults) are data in
    the row, not lines on a worker's stderr. Python's last-resort handler prints WARNING
    records of loggers without handlers; a NullHandler on the root logger stops that, and
    handlers a program configured itself are left alone."""
    root = logging.getLogger()
    if not root.handlers:
        root.addHandler(logging.NullHandler())


def run_in_process(run: RunSpec, controller: str, time_limit_s: float = math.inf) -> RunResult:
    """The run itself (raises on failure; :func:`execute_run` turns that into a row). With
    ``run.vehicle`` (a car profile): one bus pair per channel role, the car's frames, the
    plant on the car's parameters, and the plugin called with ``vehicle=``."""
    quiet_logs()
    attach = load_controller(controller)
    sc = run.scenario()
    if run.vehicle is not None:
        return _run_vehicle(run, attach, sc, time_limit_s)
    sim_bus, ctl_bus = PairBus.pair(f"run-{run.run_id}")
    try:
        pump = attach(ctl_bus, run.controller_doc)
        return run_scenario(
            sc,
            sim_bus,
            "lockstep",
            bus_name="pair",
            db=load_database(),  # parsed once per process (load_database's cache)
            after_clock=pump,
            progress=_time_check(time_limit_s),
        )
    finally:
        sim_bus.shutdown()
        ctl_bus.shutdown()


@cache
def _profile(name: str) -> VehicleProfile:
    return load_profile(name)


def _time_check(time_limit_s: float) -> Callable[[int], None]:
    deadline = time.monotonic() + time_limit_s

    def check_time(tick: int) -> None:
        if tick % 256 == 0 and time.monotonic() > deadline:
            raise RunTimeLimitError(
                f"run exceeded its time limit of {time_limit_s:g} s at tick {tick}"
            )

    return check_time


def _run_vehicle(run: RunSpec, attach: Attach, sc: Scenario, time_limit_s: float) -> RunResult:
    assert run.vehicle is not None
    profile = _profile(run.vehicle)
    codec = ProfileCodec(profile)
    channels, ctl_side = pair_channels(profile, codec, f"run-{run.run_id}")
    pump: Callable[[], None] | None = None
    try:
        pump = attach_vehicle(attach, ctl_side, run.controller_doc, run.vehicle)
        return run_scenario(
            sc,
            channels,
            "lockstep",
            bus_name="pair:" + ",".join(profile.channels),
            db=load_database(),
            after_clock=pump,
            progress=_time_check(time_limit_s),
            vehicle=profile,
            codec=codec,
        )
    finally:
        if pump is not None:
            close_pump(pump)
        channels.shutdown()
        for bus in ctl_side.values():
            bus.shutdown()


def identity_columns(run: RunSpec, controller: str) -> dict[str, Any]:
    """The first columns of every row (a run's own or a lost run's): what ran, with what."""
    return {
        "run_id": run.run_id,
        "index": run.index,
        "grid": run.grid,
        "cell": run.cell,
        "sample": run.sample,
        "seed": run.seed,
        "params_json": json.dumps(dict(run.params), sort_keys=True),
        "grid_params_json": json.dumps(dict(run.grid_params), sort_keys=True),
        "scenario_json": json.dumps(run.scenario_doc, sort_keys=True),
        "controller_json": json.dumps(run.controller_doc, sort_keys=True),
        "controller": controller,
        "vehicle": run.vehicle or "icd",
    }


def execute_run(
    run: RunSpec,
    controller: str,
    criteria: tuple[Criterion, ...],
    time_limit_s: float,
    keep: str,
    attempt: int = 1,
) -> Outcome:
    row = identity_columns(run, controller)
    row.update({column("p_", k): v for k, v in run.params})
    t0 = time.perf_counter()
    result: RunResult | None = None
    try:
        result = run_in_process(run, controller, time_limit_s)
        row["sim_wall_s"] = round(time.perf_counter() - t0, 4)  # the bare run, for comparison
        rep = dict(result.report)
        row["status"] = "ok" if not rep["error"] else "error"
        row["error"] = rep["error"]
        row["traceback"] = None
        row.update(flatten_report(rep))
        emergency_s, peak_demand = brake_demand(result)
        row["emergency_demand_start_s"] = emergency_s
        row["peak_brake_demand_mps2"] = peak_demand
        row.update(derived_metrics(run, rep, emergency_s))
        # Euro NCAP's Vimpact (CCRs, CCRb): the VUT's own speed at impact, not the closing speed.
        vut = result.sim.ego.speed_mps * KPH if rep["collision"] else 0.0
        row["impact_vut_speed_kph"] = round(vut, 3)
    except RunTimeLimitError as e:
        row.update(status="timeout", error=str(e), traceback=traceback.format_exc())
    except Exception as e:
        row.update(
            status="error", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc()
        )
    row["run_wall_s"] = round(time.perf_counter() - t0, 4)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["attempt"] = attempt
    row["aebd_version"] = aebd_version()
    row["source_hash"] = source_hash()
    evaluate(run, row, criteria)
    png = npz = None
    if result is not None and (keep == "all" or (keep == "failed" and not row["passed"])):
        png, npz = _figure(result), _trace(result)
    return Outcome(row, png, npz)
