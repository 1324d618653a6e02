#!/usr/bin/env bash
# Redraws docs/results/budget5x/validation_by_episodes.png: the 5x budget runs' validation
# Success against episodes trained, beside the grid's seed-1 runs they continue (docs/RESULTS.md,
# "The 5x budget runs"). Runs that are not published yet are left out. EVAL names the eval binary
# (default: cargo run --release --bin eval).
set -euo pipefail
cd "$(dirname "$0")/.."
grid=docs/results/reproduce-v4 five=docs/results/budget5x
logs=()
add() {  # label log
  if [ -s "$2" ]; then logs+=(--log "$1=$2"); fi
}
add "ours (grid)" "$grid/ours-s1/run/log.jsonl"
add "ours (A2C) (grid)" "$grid/ours-adaptive-s1/run/log.jsonl"
add "baseline (grid)" "$grid/baseline-s1/run/log.jsonl"
add "SAVN (grid)" "$grid/savn-s1/run/log.jsonl"
add "ours 5x" "$five/ours-s1/run/log.jsonl"
add "ours (A2C) 5x" "$five/ours-adaptive-s1/run/log.jsonl"
add "baseline 5x" "$five/baseline-s1/run/log.jsonl"
add "SAVN 5x" "$five/savn-s1/run/log.jsonl"
if [ -n "${EVAL:-}" ]; then eval_cmd=("$EVAL"); else eval_cmd=(cargo run --release --quiet --bin eval --); fi
"${eval_cmd[@]}" episodes-chart "$five/validation_by_episodes.png" "${logs[@]}" \
  --title "Validation Success: the grid (seed 1) and the 5x runs"
