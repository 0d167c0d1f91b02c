"""One run of a campaign, picked by its ``seed`` column, again in process: the row's
figures, to look at one run of a campaign (a collision in traffic hours, say) alone.

    .venv/bin/python -m tools.campaign_run CAMPAIGN SEED

CAMPAIGN is a shipped name or a file; SEED the ``seed`` column of its results. The run is
the campaign's own (its scenario, traffic seed, controller configuration and vehicle,
:func:`hil_sim.campaign.runs.expand`), through the same in-process path as its workers.
"""

from __future__ import annotations

import argparse
import time

from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import CampaignError, load_campaign
from hil_sim.campaign.worker import run_in_process

KEYS = (
    "collision",
    "impact_speed_mps",
    "first_full_s",
    "traffic_distance_km",
    "emergencies",
    "emergencies_avoided",
    "min_ttc_true_s",
    "n_fcw",
    "n_partial",
    "n_full",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign")
    ap.add_argument("seed", type=int)
    args = ap.parse_args(argv)
    try:
        spec = load_campaign(args.campaign)
        runs = [r for r in expand(spec) if r.seed == args.seed]
    except CampaignError as e:
        print(f"campaign_run: {e}")
        return 2
    if not runs:
        print(f"campaign_run: {args.campaign}: no run has seed {args.seed}")
        return 2
    t0 = time.process_time()
    rep = run_in_process(runs[0], spec.controller).report
    print(f"{spec.name} seed {args.seed}: {time.process_time() - t0:.1f} CPU s")
    for k in KEYS:
        if k in rep:
            print(f"  {k} = {rep[k]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
