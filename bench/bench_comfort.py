"""Comfort and safety under radar noise, low rates and latency (issue 15): the acceptance grid.

Closed loop in process (hil_sim's lockstep runner + aebd's BusClockServer on the PairBus, bit
for bit the two-process result), one row per (scenario, noise, radar rate, latency):

- noise: 0, 1x and 2x the issue's one-sigma white noise (gap 0.05 m, relative speed
  0.05 m/s, relative acceleration 0.1 m/s^2), seeded; aebd's estimator is always told the
  1x figures (a datasheet does not change with the weather) and the true latency;
- radar rate 500, 50, 20 Hz (aebd told ``inputs.radar_period_s``); latency 0, 20, 50 ms.

The reference for each scenario is its clean run with the default configuration (500 Hz,
exact, estimator bypassed: the paper's path). Acceptance:

- paper_partial: no FULL, partial braking within 0.2 s of the clean run's, peak jerk
  <= 2.5 m/s^3 at 1x, <= 5 at 2x (every seed);
- paper_full, lead_brake_hard_close: no collision, FULL no later than 50 ms after the clean
  run's FULL plus the added latency.

``--following`` adds steady following (100 km/h, 30 m) for ``--minutes`` of simulated time at
1x and 2x noise, 500 Hz with the radar's acceleration and 20 Hz / 50 ms without it (track-like):
any braking or FULL is a false activation.

    PYTHONPATH=. .venv/bin/python bench/bench_comfort.py [--seeds N] [--quick] [--markdown]
    PYTHONPATH=. .venv/bin/python bench/bench_comfort.py --following [--minutes 10]

``--scenario NAME`` (repeatable) runs only those; ``--set estimator.KEY=VALUE`` (repeatable,
VALUE as TOML) adds an ``[estimator]`` key to aebd's configuration of every noisy run, e.g.
``--set estimator.partial_max_jerk_mps3=0`` for the filtered path without the jerk budget.
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from dataclasses import replace
from typing import Any

from hil_sim.scenario import load_scenario
from tests.closed_loop.harness import run_in_process

SIGMA = (0.05, 0.05, 0.1)  # gap m, rel speed m/s, rel accel m/s^2 (one sigma, 1x)
EST_1X = {"gap_std_m": SIGMA[0], "rel_speed_std_mps": SIGMA[1], "rel_accel_std_mps2": SIGMA[2]}
SCENARIOS = ("paper_partial", "paper_full", "lead_brake_hard_close")
#: extra ``[estimator]`` keys for every noisy run (``--set``)
EXTRA_ESTIMATOR: dict[str, Any] = {}
#: every radar rate (500, 50, 20 Hz) with every latency (0, 20, 50 ms) at 1x noise, and the
#: fastest and two slow-and-late radars at 2x
CONDITIONS = (  # (noise scale, rate Hz, latency s)
    (1.0, 500.0, 0.0),
    (1.0, 500.0, 0.02),
    (1.0, 500.0, 0.05),
    (1.0, 50.0, 0.0),
    (1.0, 50.0, 0.02),
    (1.0, 50.0, 0.05),
    (1.0, 20.0, 0.0),
    (1.0, 20.0, 0.02),
    (1.0, 20.0, 0.05),
    (2.0, 500.0, 0.0),
    (2.0, 50.0, 0.02),
    (2.0, 20.0, 0.05),
)
QUICK = ((1.0, 500.0, 0.0), (2.0, 500.0, 0.0), (1.0, 20.0, 0.05))


def noisy_run(
    name: str,
    scale: float,
    rate_hz: float,
    latency_s: float,
    seed: int,
    duration_s: float | None = None,
    gap_m: float | None = None,
    accel_reported: bool = True,
) -> dict[str, Any]:
    """One closed-loop run; returns its report."""
    sc = load_scenario(name)
    radar = replace(
        sc.radar,
        rate_hz=rate_hz,
        latency_s=latency_s,
        noise_gap_m=SIGMA[0] * scale,
        noise_rel_speed_mps=SIGMA[1] * scale,
        noise_rel_accel_mps2=SIGMA[2] * scale,
        seed=seed,
    )
    sc = replace(sc, radar=radar)
    if duration_s is not None:
        sc = replace(sc, duration_s=duration_s)
    if gap_m is not None:
        sc = replace(sc, gap_m=gap_m)
    est: dict[str, Any] = dict(EST_1X, latency_s=latency_s, **EXTRA_ESTIMATOR)
    if not accel_reported:
        est = {k: v for k, v in est.items() if k != "rel_accel_std_mps2"}
        est["accel_reported"] = False
    doc: dict[str, Any] = {"estimator": est}
    if rate_hz != 500.0:
        doc["inputs"] = {"radar_period_s": 1.0 / rate_hz}
    return run_in_process(sc, doc).report


def _verdict(
    name: str, scale: float, latency_s: float, rep: dict[str, Any], clean: dict[str, Any]
) -> str:
    if name == "paper_partial":
        ok = rep["first_full_s"] is None and not rep["collision"]
        c0, c1 = clean["first_partial_s"], rep["first_partial_s"]
        ok = ok and c1 is not None and abs(c1 - c0) <= 0.2
        limit = 2.5 if scale <= 1.0 else 5.0
        jerk_ok = rep["peak_jerk_mps3"] <= limit
        return ("ok" if ok else "FAIL") + (f", jerk <= {limit}" if jerk_ok else f", jerk > {limit}")
    f0, f1 = clean["first_full_s"], rep["first_full_s"]
    ok = not rep["collision"] and f1 is not None and f1 <= f0 + 0.05 + latency_s + 1e-9
    return "ok" if ok else "FAIL"


def grid(
    seeds: int,
    conditions: tuple[tuple[float, float, float], ...],
    scenarios: tuple[str, ...] = SCENARIOS,
) -> list[list[str]]:
    rows: list[list[str]] = []
    for name in scenarios:
        clean = run_in_process(name).report
        rows.append(_row(name, "clean (bypass)", clean, clean, "-"))
        for scale, rate, lat in conditions:
            reps = [noisy_run(name, scale, rate, lat, seed) for seed in range(1, seeds + 1)]
            worst = max(reps, key=lambda r: (r["collision"], r["peak_jerk_mps3"] or 0.0))
            verdicts = {_verdict(name, scale, lat, r, clean) for r in reps}
            label = f"{scale:g}x, {rate:g} Hz, {lat * 1e3:g} ms"
            row = _row(name, label, worst, clean, " / ".join(sorted(verdicts)))
            fulls = [r["first_full_s"] for r in reps if r["first_full_s"] is not None]
            if fulls:
                row[7] = f"{max(fulls):.3f}"
            rows.append(row)
    return rows


def _row(
    name: str, label: str, rep: dict[str, Any], clean: dict[str, Any], verdict: str
) -> list[str]:
    def f(x: Any, nd: int = 3) -> str:
        return "-" if x is None else (f"{x:.{nd}g}" if isinstance(x, float) else str(x))

    d_partial = (
        None
        if rep["first_partial_s"] is None or clean["first_partial_s"] is None
        else rep["first_partial_s"] - clean["first_partial_s"]
    )
    return [
        name,
        label,
        f(rep["peak_jerk_mps3"]),
        f(rep["rms_jerk_mps3"]),
        f(rep["peak_decel_mps2"]),
        str(rep["pressure_rate_reversals"]),
        f(d_partial, 2),
        f(rep["first_full_s"], 4),
        "yes" if rep["collision"] else "no",
        f(rep["min_gap_m"]),
        verdict,
    ]


HEADER = [
    "scenario",
    "noise, rate, latency",
    "peak jerk [m/s³]",
    "RMS jerk [m/s³]",
    "peak decel [m/s²]",
    "dP/dt reversals",
    "partial start vs clean [s]",
    "FULL from [s] (latest seed)",
    "collision",
    "min gap [m]",
    "acceptance",
]


def render(rows: list[list[str]], markdown: bool) -> str:
    if markdown:
        out = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
        return "\n".join(out + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADER)]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    return "\n".join([fmt.format(*HEADER)] + [fmt.format(*r) for r in rows])


def following(minutes: float) -> list[str]:
    lines = []
    for scale in (1.0, 2.0):
        for rate, lat, acc in ((500.0, 0.0, True), (20.0, 0.05, False)):
            t0 = time.perf_counter()
            rep = noisy_run(
                "steady_following", scale, rate, lat, 21, 60.0 * minutes, 30.0, accel_reported=acc
            )
            braked = rep["first_brake_request_s"] is not None
            lines.append(
                f"steady following 100 km/h, 30 m, {minutes:g} min, {scale:g}x noise, "
                f"{rate:g} Hz, {lat * 1e3:g} ms, accel {'reported' if acc else 'estimated'}: "
                f"first brake {rep['first_brake_request_s']}, FULL {rep['first_full_s']}, "
                f"min TTC* reported {rep['min_ttc_star_reported_s']} s, false activation "
                f"{'YES' if braked else 'no'} ({time.perf_counter() - t0:.0f} s wall)"
            )
            print(lines[-1], flush=True)
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="three conditions only")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--following", action="store_true", help="the steady-following runs only")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these")
    ap.add_argument("--set", action="append", default=[], metavar="estimator.KEY=VALUE")
    args = ap.parse_args()
    for item in args.set:
        key, sep, value = item.partition("=")
        if not (sep and key.startswith("estimator.")):
            ap.error(f"--set {item!r}: expected estimator.KEY=VALUE")
        try:
            EXTRA_ESTIMATOR[key.removeprefix("estimator.")] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError as exc:
            ap.error(f"--set {item!r}: {exc}")
    if args.following:
        lines = following(args.minutes)
        return 1 if any("YES" in line for line in lines) else 0
    scenarios = tuple(args.scenario) if args.scenario else SCENARIOS
    rows = grid(args.seeds, QUICK if args.quick else CONDITIONS, scenarios)
    print(render(rows, args.markdown))
    return 1 if any("FAIL" in r[-1] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
