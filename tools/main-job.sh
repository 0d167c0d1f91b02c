#!/usr/bin/env bash
# Set up, then run the main job: aebd and hil_sim as two processes on the default bus
# (socketcan vcan0 where it exists, else udp_multicast on loopback), in lockstep, on the
# paper's two scenarios. Prints the summaries and where the reports and figures are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
out=${1:-out}
mkdir -p "$out"
for scenario in paper_partial paper_full; do
    .venv/bin/hil_sim closed-loop --scenario "$scenario" --out "$out"
done
