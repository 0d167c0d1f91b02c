"""Reaction-time cost of the lead motion-consistency check; prints a table.

    .venv/bin/python bench/bench_lead_consistency.py [--only NAME ...]

Each scenario runs twice in closed loop, in process (hil_sim's lockstep runner and aebd's
BusClockServer on one PairBus, deterministic): with ``[lead_consistency] enabled = false``
and with the defaults. Printed per scenario: the first brake request and the first FULL
command (s of simulated time) of both runs, their difference in ms and in radar samples,
the minimum gap and whether the AEB_BRAKE_CMD sequence is identical bit for bit.

Scenarios: the paper's full-braking ones and the hard-braking ones of ``hil_sim list``,
the same at a 20 Hz radar, and the two where a *new* lead appears (cut_in,
stationary_target) plus a lead appearing 12 m ahead closing at 30 km/h (TTC* 1.4 s: FULL
at once), which is where the confirmation costs.
"""

from __future__ import annotations

import argparse
import tomllib
from importlib import resources
from typing import Any

from aebd.codec import load_database
from aebd.config import parse_config
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from hil_sim.pairbus import PairBus
from hil_sim.scenario import Scenario, parse_scenario
from hil_sim.session import run_scenario
from hil_sim.spawn import controller_config

DB = load_database()

BUILTIN = [
    "paper_full",
    "paper_full_grippy_tyre",
    "lead_brake_hard_close",
    "lead_brake_medium",
    "cut_in",
    "stationary_target",
]


def _builtin(name: str) -> dict[str, Any]:
    res = resources.files("hil_sim") / "scenarios" / f"{name}.toml"
    return tomllib.loads(res.read_text(encoding="utf-8"))


def _at_20_hz(data: dict[str, Any]) -> dict[str, Any]:
    out = dict(data)
    out["radar"] = dict(data.get("radar", {}), rate_hz=20.0)
    aebd = dict(data.get("aebd", {}))
    aebd["inputs"] = dict(aebd.get("inputs", {}), radar_period_s=0.05)
    out["aebd"] = aebd
    out.pop("expect", None)
    return out


CLOSE_NEW_LEAD: dict[str, Any] = {
    "duration_s": 4.0,
    "ego": {"speed_kph": 60.0},
    "lead": {"speed_kph": 30.0, "gap_m": 200.0, "cut_in": {"time_s": 1.0, "gap_m": 12.0}},
}


def scenarios(only: list[str]) -> list[tuple[str, Scenario, float]]:
    """(label, scenario, radar period in s)."""
    out: list[tuple[str, Scenario, float]] = []
    for name in BUILTIN:
        out.append((name, parse_scenario(_builtin(name), name, name), 0.002))
    for name in ("paper_full", "lead_brake_hard_close", "cut_in"):
        label = f"{name}@20Hz"
        out.append((label, parse_scenario(_at_20_hz(_builtin(name)), label, label), 0.05))
    out.append(("new_lead_12m_ttc1.4", parse_scenario(CLOSE_NEW_LEAD, "new_lead", "new"), 0.002))
    slow = _at_20_hz(CLOSE_NEW_LEAD)
    out.append(("new_lead_12m_ttc1.4@20Hz", parse_scenario(slow, "new_lead", "new@20Hz"), 0.05))
    return [s for s in out if not only or s[0] in only]


def run(sc: Scenario, enabled: bool) -> dict[str, Any]:
    doc = controller_config(sc, {"lead_consistency": {"enabled": enabled}})
    config = parse_config(doc, source="<bench>")
    sim_bus, aebd_bus = PairBus.pair("bench")
    try:
        server = BusClockServer(ControlCycle(config, DB), aebd_bus)
        res = run_scenario(
            sc, sim_bus, "lockstep", bus_name="pair", db=DB, after_clock=lambda: server.poll(0.0)
        )
    finally:
        sim_bus.shutdown()
        aebd_bus.shutdown()
    return res.report


def _ms(a: float | None, b: float | None) -> str:
    if a is None or b is None:
        return "-" if a is None and b is None else "n/a"
    return f"{(b - a) * 1e3:+.0f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=[], metavar="NAME")
    args = ap.parse_args()
    print(
        f"{'scenario':26} {'brake off/on s':>15} {'d ms':>5} {'FULL off/on s':>15} "
        f"{'d ms':>5} {'d samples':>9} {'min gap off/on m':>17} {'same cmds':>9}"
    )
    for label, sc, period in scenarios(args.only):
        off, on = run(sc, False), run(sc, True)
        b0, b1 = off["first_brake_request_s"], on["first_brake_request_s"]
        f0, f1 = off["first_full_s"], on["first_full_s"]
        d_full = _ms(f0, f1)
        samples = "-" if f0 is None or f1 is None else f"{(f1 - f0) / period:.1f}"
        same = off["brake_cmd_sha256"] == on["brake_cmd_sha256"]
        print(
            f"{label:26} {b0!s:>7}/{b1!s:<7} {_ms(b0, b1):>5} {f0!s:>7}/{f1!s:<7} "
            f"{d_full:>5} {samples:>9} {off['min_gap_m']!s:>8}/{on['min_gap_m']!s:<8} "
            f"{'yes' if same else 'no':>9}"
            + ("  COLLISION" if on["collision"] or off["collision"] else "")
        )


if __name__ == "__main__":
    main()
