"""Cut a naturalistic set into windows around a seed run's warnings (docs/results.md).

    .venv/bin/python bench/naturalistic_windows.py EPISODES SEED_OUT [SEED_OUT ...] WINDOWS
    .venv/bin/hil_sim naturalistic run WINDOWS --workers 2 --out OUT

A configuration that only removes zone starts (the activation gate: a start needs its TTC*
threshold and the gate) can start an event, in open loop, only where TTC* < ttc_fcw_s, which
is inside one of the seed's warnings. Each episode of EPISODES is cut from ``--before`` s
(8) before to ``--after`` s (3) after each FCW event of the seed's ``events.parquet``,
overlapping windows merged, and written to WINDOWS (a temporary folder: the data never goes
into the repository). Replaying WINDOWS counts the same events as the whole set at a tenth
of the cost; rates are then taken over the whole set's hours and km (the seed's summary).
Prints the number of episodes and hours of windows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pyarrow.parquet as pq  # type: ignore[import-untyped]

from hil_sim.naturalistic.episode import Episode, episode_files, read_episode
from hil_sim.naturalistic.synth import write_episode


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("episodes", type=Path)
    p.add_argument("seed_out", type=Path, nargs="+")
    p.add_argument("--before", type=float, default=8.0)
    p.add_argument("--after", type=float, default=3.0)
    args = p.parse_args()
    *outs, dst = args.seed_out
    dst.mkdir(parents=True, exist_ok=True)
    spans: dict[str, list[tuple[float, float]]] = {}
    for out in outs:
        for e in pq.read_table(out / "events.parquet").to_pylist():
            if e["kind"] == "FCW":
                end = e["t_s"] + e["duration_s"] + args.after
                spans.setdefault(e["episode"], []).append((e["t_s"] - args.before, end))
    files = {
        f.name.removesuffix(".gz").removesuffix(".csv"): f for f in episode_files(args.episodes)
    }
    total_s = 0.0
    for name, found in spans.items():
        ep = read_episode(files[name])
        merged: list[list[float]] = []
        for a, b in sorted(found):
            if merged and a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        t = ep.t_s - ep.t_s[0]
        for i, (a, b) in enumerate(merged):
            m = (t >= max(a, 0.0)) & (t <= b)
            if m.sum() < 2:
                continue
            w = Episode(
                f"{name}_w{i}",
                ep.t_s[m],
                ep.gap_m[m],
                ep.ego_speed_mps[m],
                ep.ego_accel_mps2[m],
                ep.lead_speed_mps[m],
                ep.lead_accel_mps2[m],
            )
            write_episode(dst / f"{name}_w{i}.csv.gz", w)
            total_s += w.duration_s
    print(f"{len(spans)} episodes, {total_s / 3600:.3f} h of windows in {dst}")


if __name__ == "__main__":
    main()
