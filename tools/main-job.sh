#!/usr/bin/env bash
# Set up, then run the main job: aebd and hil_sim as two processes on the default bus
# (socketcan vcan0 where it exists, else udp_multicast on loopback), in lockstep, on the
# paper's two scenarios, in the default configuration (OUT/) and with [algorithm] profile =
# "paper", the seed's behaviour (OUT/paper/). Prints the summaries, writes the one-page
# comparison with the paper's numbers to OUT/summary.md and says where the rest is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
out=${1:-out}
mkdir -p "$out/paper"
printf '[algorithm]\nprofile = "paper"\n' > "$out/paper/aebd-paper.toml"
for scenario in paper_partial paper_full; do
    .venv/bin/hil_sim closed-loop --scenario "$scenario" --out "$out"
    .venv/bin/hil_sim closed-loop --scenario "$scenario" --out "$out/paper" \
        --aebd-config "$out/paper/aebd-paper.toml"
done
.venv/bin/python -m tools.paper_summary "$out" > "$out/summary.md"
echo "summary: $out/summary.md (default: $out/*.json, *.png; profile paper: $out/paper/)"
