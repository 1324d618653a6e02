#!/usr/bin/env bash
# The demo. Until the browser page lands (issue 4) it prints the native evaluator's table for
# the Random and Oracle agents on the 1000 fixed test episodes.
set -euo pipefail
cd "$(dirname "$0")/.."
for agent in random oracle; do
  cargo run --release --quiet --bin eval -- --agent "$agent" --split test
  echo
done
