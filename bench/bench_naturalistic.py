"""The naturalistic replay's speed: seconds of driving and episodes per second of CPU, per
vehicle profile and loop, on synthetic episodes (or a folder of yours).

    .venv/bin/python bench/bench_naturalistic.py [EPISODES] [--limit N] [--set S.K=V ...]
        [--runs icd:open,toyota:open,kona:open,icd:closed]

Each episode runs in this process (no Dask), one after another; the CPU time is this
process's (``time.process_time``). Printed per run kind: the driving time, the CPU time,
driving s per CPU s ("x real time per CPU") and episodes per CPU s, and what that makes of
the development set (97 episodes, 4.94 h: ``../shared/carfollowing``) on 2 workers, CPU
bound, as a wall-time estimate. Without EPISODES: the 4 synthetic episodes of
``hil_sim naturalistic synth`` (193 s of driving), written to a temporary folder.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hil_sim.cli.naturalistic_cmd import apply_setting
from hil_sim.naturalistic.campaign import LoopSpec, run_episode
from hil_sim.naturalistic.episode import episode_files
from hil_sim.naturalistic.synth import write_set

SET_S = 4.94 * 3600.0  # the development set's driving time
SET_EPISODES = 97


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episodes", nargs="?", type=Path)
    ap.add_argument("--limit", type=int, default=0, help="the first N episodes only")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--runs", default="icd:open,toyota:open,kona:open,icd:closed")
    args = ap.parse_args()
    doc: dict[str, object] = {}
    for s in args.set:
        apply_setting(doc, s)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.episodes or Path(tmp)
        if args.episodes is None:
            write_set(folder)
        files = episode_files(folder)
        if args.limit:
            files = files[: args.limit]
        print(f"{len(files)} episodes from {folder}; settings {doc or 'defaults'}")
        print(
            "| run | driving s | CPU s | x real time per CPU | episodes per CPU s "
            "| the development set on 2 workers |"
        )
        print("|---|---|---|---|---|---|")
        for item in args.runs.split(","):
            profile, _, loop = item.partition(":")
            spec = LoopSpec(profile=profile, closed=loop == "closed")
            t0 = time.process_time()
            driving = 0.0
            for f in files:
                row = run_episode(f, doc, spec).row
                if row.get("status") != "ok":
                    raise SystemExit(f"{f}: {row.get('error')}")
                driving += float(row["duration_s"])
            cpu = time.process_time() - t0
            x = driving / cpu
            print(
                f"| {profile} {loop} | {driving:.0f} | {cpu:.1f} | {x:.1f} "
                f"| {len(files) / cpu:.3f} | ~{SET_S / x / 2 / 60:.1f} min "
                f"({SET_EPISODES / (SET_S / x):.3f} episodes per CPU s) |"
            )


if __name__ == "__main__":
    main()
