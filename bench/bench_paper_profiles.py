"""The paper's two scenarios in the default configuration, the seed's (``profile = "paper"``)
and the variants between them (issue 26; docs/algorithm.md 10.6): one row per variant.

Closed loop in process (hil_sim's lockstep runner + aebd's BusClockServer on the PairBus, bit
for bit the two-process result), exact ICD radar. Columns: paper_full's partial start to
first pressure, brake pressure when FULL starts, FULL start and release, gap lost during
FULL, minimum gap; paper_partial's peak jerk (10 Hz low-pass), FULL, partial start.

    PYTHONPATH=. .venv/bin/python bench/bench_paper_profiles.py [--markdown]
"""

from __future__ import annotations

import argparse
from typing import Any

import aebd.core.recovery as recovery
from tests.closed_loop.harness import run_in_process

NO_BUDGET_NO_RULE = {"partial_max_jerk_mps3": 0.0, "partial_max_decel_mps2": 0.0}
#: (label, aebd configuration document, budget start-rate ratio)
VARIANTS: tuple[tuple[str, dict[str, Any], float], ...] = (
    ("default", {}, 0.5),
    ('profile = "paper" (the seed)', {"algorithm": {"profile": "paper"}}, 0.5),
    ("default, lead_braking_ramp = false", {"algorithm": {"lead_braking_ramp": False}}, 0.5),
    ("default, budget from rest at rate 0", {}, 0.0),
    ("default, budget from rest at 3/4 of its rate", {}, 0.75),
    (
        "default, drive_torque_feedforward = false",
        {"estimator": {"drive_torque_feedforward": False}},
        0.5,
    ),
    ("default, no jerk budget, no partial_max rule", {"estimator": NO_BUDGET_NO_RULE}, 0.5),
    ("default, activation gate off", {"activation": {"enabled": False}}, 0.5),
    (
        "default, activation on the present lead acceleration",
        {"activation": {"predicted_lead": False}},
        0.5,
    ),
)
HEADER = [
    "variant",
    "full: partial to pressure [s]",
    "full: pressure at FULL [MPa]",
    "full: FULL from / off [s]",
    "full: gap lost in FULL [m]",
    "full: min gap [m]",
    "partial: peak jerk [m/s³]",
    "partial: FULL",
    "partial: partial from [s]",
]


def _f(x: Any) -> str:
    if x is None:
        return "-"
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def row(label: str, doc: dict[str, Any], ratio: float) -> list[str]:
    recovery.BUDGET_START_RATE_RATIO = ratio  # type: ignore[misc]  # read at every plan
    try:
        full = run_in_process("paper_full", doc).report
        part = run_in_process("paper_partial", doc).report
    finally:
        recovery.BUDGET_START_RATE_RATIO = 0.5  # type: ignore[misc]
    return [
        label,
        _f(full["partial_first_pressure_s"]),
        _f(full["pressure_at_full_mpa"]),
        f"{_f(full['first_full_s'])} / {_f(full['full_release_s'])}",
        _f(full["gap_lost_full_m"]),
        _f(full["min_gap_m"]) + (" (collision)" if full["collision"] else ""),
        _f(part["peak_jerk_mps3"]),
        _f(part["first_full_s"]),
        _f(part["first_partial_s"]),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    rows = [row(*v) for v in VARIANTS]
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + "---|" * len(HEADER))
        for r in rows:
            print("| " + " | ".join(r) + " |")
        return
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADER)]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    print(fmt.format(*HEADER))
    for r in rows:
        print(fmt.format(*r))


if __name__ == "__main__":
    main()
