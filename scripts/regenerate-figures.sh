#!/usr/bin/env bash
# Regenerates the figures the README shows (docs/figures/) with the orrery CLI:
# the paper's Fig. 2 (take-off), Fig. 3 (4th → 5th shift), the full-throttle run
# the 5th-gear power flow (Fig. 4) from the simulated steady state, and the
# 4 → 5 calibration sweep's trade-off figure and shift-time heat map.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/orrery
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for scenario in take-off shift-4-5 full-throttle; do
    "$bin" simulate --scenario "$scenario" --out "$work/$scenario" >/dev/null
    cp "$work/$scenario/$scenario.png" "docs/figures/$scenario.png"
done
"$bin" powerflow --gear 5 --svg docs/figures/powerflow-5.svg --dot "$work/powerflow-5.dot" >/dev/null
"$bin" sweep sweeps/shift-4-5-ramps.toml --out "$work/sweep" >/dev/null
cp "$work/sweep/fig-tradeoff-s1.png" docs/figures/sweep-tradeoff.png
cp "$work/sweep/fig-s1_shift_time_s.png" docs/figures/sweep-shift-time.png
echo "figures written to docs/figures/"
