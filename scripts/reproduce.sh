#!/usr/bin/env bash
# Reproduces the paper's Tables 1 and 2 on our simulator (issue 5): trains every system with the
# same budget and seeds, keeps each run's best-validation checkpoint (the paper's model
# selection), evaluates it on the 1000 test episodes, and writes each report as JSON beside its
# weights; then prints the tables (docs/RESULTS.md's source).
#
#   scripts/reproduce.sh                 # everything not done yet, JOBS runs at a time
#   SYSTEMS="ours baseline" SEEDS="1 2" scripts/reproduce.sh
#   EPISODES=24000 CURRICULUM=0.83 scripts/reproduce.sh   # another budget
#   ENCODER=DIR ROOT=runs/other scripts/reproduce.sh   # policies on another frozen encoder
#   TABLES_ONLY=1 scripts/reproduce.sh   # tables, curves and published files of the finished runs
#   SYSTEMS="savn ours-adaptive" SEEDS=1 scripts/reproduce.sh   # the adaptive rows of seed 1
#
# The budget: 48,000 episodes per run, the curriculum on L over the first 40,000, validation
# every 6,000 (8 checks), a cap of 90 minutes per call (concat, 2.4x slower than ours with 3x
# its LSTM input, needs two or three calls). It is the schedule train's defaults gave the first
# shipped agents (curriculum over half of 80,000, stopped by the 70-minute cap at ~49k, last
# validated at 48k); today's shipped agents are this grid's runs (docs/results/reproduce-v4,
# where VAL_EVERY=167 validated every 2,004 episodes). A smaller budget does not learn: at
# 12,000 episodes (curriculum over 6,000) ours collapsed to an early Done in both seeds
# (best validation 5.5; logs docs/results/runs/ours-12k-s*-collapsed.jsonl).
#
# Every run lives in runs/reproduce/<system>-s<seed>/ (checkpoints, log, curve, weights,
# test.json). A finished run (test.json present) is skipped; a run cut off, or stopped by the
# cap before its budget, resumes from its last checkpoint. runs/ does not outlive a checkout:
# `scripts/carry.sh save RUN DEST` copies what a cut run's resume needs into a folder to commit,
# `restore` puts it back.
#
# The adaptive rows are the paper's systems: SAVN (`savn`: the baseline with SAVN's inner steps
# and learned loss), Ours (A2C) (`ours-adaptive`), Ours (A3C) (`ours-a3c`) and Table 2's adaptive
# ablations (`no-target-adaptive`, `no-action-adaptive`, `no-memory-adaptive`, `beta1-adaptive`,
# `mha-adaptive`). Each starts from the same seed's finished non-adaptive run of its model
# (baseline-s<seed>, ours-s<seed>, no-target-s<seed>, ...; trained first when missing) and trains
# on with `--adapt --update rounds` for ADAPT_MINUTES (30) of wall time, no curriculum,
# validating every 900 episodes; its best validation is tested. Ours (A3C) starts from ours-s<seed>
# too, as Ours (A2C) does, and differs from it only in its adaptive phase's runner: 2
# asynchronous workers of 6 episodes each (SAVN's A3C) in place of rounds of 12. A cut run
# resumes with the minutes its checkpoint has left. The encoder is $ENCODER/encoder.*
# (default web/weights), shared by all systems (frozen, as the paper's ResNet18). Random and Oracle need no training.
# JOBS=2 runs two trainings at once, one core each (RAYON_NUM_THREADS=1; A3C's two workers get
# two); JOBS=1 runs one at a time on both cores. On 2 cores two at a time is about twice the
# throughput: on 2026-12-21 the bases of w/o p_a and w/o p_m took 32.9 and 32.0 min side by
# side, and ours seed 1 took 34.0 alone (docs/RESULTS.md).
set -euo pipefail
cd "$(dirname "$0")/.."

EPISODES=${EPISODES:-48000}
CURRICULUM=${CURRICULUM:-0.8333333333333334}   # x 48,000 = the first 40,000 episodes
VAL_EVERY=${VAL_EVERY:-500}                    # updates of 12 episodes: every 6,000
MINUTES=${MINUTES:-90}
ADAPT_MINUTES=${ADAPT_MINUTES:-30}
JOBS=${JOBS:-2}
ROOT=${ROOT:-runs/reproduce}
ENCODER=${ENCODER:-web/weights}                # folder holding the frozen encoder.json + .bpk
# The paper's rows: seeds 1 and 2 for ours, the baseline and their adaptive rows (savn,
# ours-adaptive) and for Table 3's detector setting (org, ours-org: Du et al.'s ORG and ours on
# it, on degraded detections), seed 1 (ABLATION_SEEDS) for Scene Prior, Ours (A3C), concat and
# the adaptive ablations (with the non-adaptive runs they start from). The adaptive runs go one
# at a time on both cores, after the others.
SYSTEMS=${SYSTEMS:-"ours baseline savn ours-adaptive scene-prior no-target-adaptive no-action-adaptive no-memory-adaptive beta1-adaptive mha-adaptive concat org ours-org ours-a3c"}
SEEDS=${SEEDS:-"1 2"}
ABLATION_SEEDS=${ABLATION_SEEDS:-"1"}

test -s "$ENCODER/encoder.bpk" || { echo "$ENCODER/encoder.bpk is missing: run 'cargo run --release --bin train -- --stage encoder --out $ENCODER' first" >&2; exit 1; }
cargo build --release --quiet --bin train --bin eval
mkdir -p "$ROOT/bin"
# Runs use a copy of the binaries, so a rebuild while they train cannot change later runs
# (copied then renamed: a running binary cannot be overwritten in place).
for b in train eval; do cp "target/release/$b" "$ROOT/bin/$b.new" && mv "$ROOT/bin/$b.new" "$ROOT/bin/$b"; done
train_bin=$ROOT/bin/train eval_bin=$ROOT/bin/eval

for scripted in random oracle; do
  [ -s "$ROOT/$scripted.json" ] || "$eval_bin" --agent $scripted --split test --json "$ROOT/$scripted.json" >/dev/null
done

trained_episodes() {  # run-dir: the episodes its last checkpoint has trained (0 if none)
  local p=$1/checkpoint/progress.json
  [ -e "$p" ] || p=$1/progress.json   # runs saved before the checkpoint folder
  grep -o '"episodes": *[0-9]*' "$p" 2>/dev/null | grep -o '[0-9]*$' || echo 0
}

one_run() {  # system seed
  local system=$1 seed=$2 dir="$ROOT/$1-s$2" model=$1 threads=$((JOBS > 1 ? 1 : 2))
  if [ -s "$dir/test.json" ]; then echo "$system seed $seed: done ($dir/test.json)"; return 0; fi
  mkdir -p "$dir/weights"
  cp "$ENCODER/encoder.json" "$ENCODER/encoder.bpk" "$dir/weights/"
  local resume=()
  if [ -e "$dir/run/checkpoint" ] || [ -e "$dir/run/checkpoint.old" ] || [ -s "$dir/run/checkpoint.bpk" ]; then resume=(--resume); fi
  echo "$system seed $seed: training (log $dir/train.log)"
  RAYON_NUM_THREADS=$threads "$train_bin" --stage policy --model "$model" --seed "$seed" \
    --episodes "$EPISODES" --curriculum "$CURRICULUM" --val-every "$VAL_EVERY" \
    --max-minutes "$MINUTES" --out "$dir/weights" --run-dir "$dir/run" \
    "${resume[@]}" >>"$dir/train.log" 2>&1
  # A run the time cap stopped short of the budget is not tested yet: the next call resumes it.
  local trained
  trained=$(trained_episodes "$dir/run")
  if [ "$trained" -lt "$EPISODES" ]; then
    echo "$system seed $seed: stopped by the $MINUTES-minute cap at $trained of $EPISODES episodes; run scripts/reproduce.sh again to resume it"
    return 0
  fi
  test_run "$dir" "$model"
}

test_run() {  # dir model-name: the run's exported weights on the 1000 test episodes
  local dir=$1 name=$2
  "$eval_bin" --agent model --weights "$dir/weights/$name.json" \
    --split test --json "$dir/test.json.tmp" >"$dir/test.md" || return 1
  mv "$dir/test.json.tmp" "$dir/test.json" || return 1
  echo "$(basename "$dir"): $(grep -m1 -i 'overall' "$dir/test.md" || true)"
}

elapsed_minutes() {  # run-dir: the wall minutes its last checkpoint has trained (0 if none)
  local s
  s=$(grep -o '"elapsed_s": *[0-9.]*' "$1/checkpoint/progress.json" 2>/dev/null | grep -o '[0-9.]*$') || s=0
  awk -v s="$s" 'BEGIN { printf "%.3f", s / 60 }'
}

is_adaptive() {  # system: whether it is one of the adaptive rows
  case $1 in savn|ours-a3c|*-adaptive) return 0 ;; *) return 1 ;; esac
}

one_adaptive_run() {  # system (savn | ours-a3c | <model>-adaptive) seed
  local system=$1 seed=$2 dir="$ROOT/$1-s$2" model base threads=2 runner=() exported=$1  # one at a time
  case $system in
    savn) model=baseline ;;
    ours-a3c) model=ours; runner=(--workers 2 --envs 6); exported=ours-adaptive ;;
    *) model=${system%-adaptive} ;;
  esac
  base="$ROOT/$model-s$seed"
  if [ -s "$dir/test.json" ]; then echo "$system seed $seed: done ($dir/test.json)"; return 0; fi
  if [ ! -s "$base/test.json" ]; then
    one_run "$model" "$seed" || return 1
    [ -s "$base/test.json" ] || { echo "$system seed $seed: waits for $base to finish"; return 0; }
  fi
  mkdir -p "$dir/weights"
  cp "$ENCODER/encoder.json" "$ENCODER/encoder.bpk" "$dir/weights/"
  local start=(--init "$base/weights/$model.bpk") left
  if [ -e "$dir/run/checkpoint" ] || [ -e "$dir/run/checkpoint.old" ]; then start=(--resume); fi
  left=$(awk -v m="$ADAPT_MINUTES" -v e="$(elapsed_minutes "$dir/run")" 'BEGIN { printf "%.3f", m - e }')
  if awk -v l="$left" 'BEGIN { exit !(l > 0.05) }'; then
    echo "$system seed $seed: training $left minutes from ${start[*]} (log $dir/train.log)"
    RAYON_NUM_THREADS=$threads "$train_bin" --stage policy --model "$model" --seed "$seed" \
      --adapt --update rounds --curriculum 0 --val-every 75 --episodes 1000000 \
      --max-minutes "$left" --out "$dir/weights" --run-dir "$dir/run" "${start[@]}" \
      "${runner[@]}" >>"$dir/train.log" 2>&1 || return 1
  fi
  test_run "$dir" "$exported"
}

# A run tested before its budget was reached (an older script tested what the cap had stopped)
# is not a row: it resumes.
for dir in "$ROOT"/*/; do
  name=$(basename "$dir")
  if is_adaptive "${name%-s*}"; then continue; fi  # trained by minutes
  if [ -s "$dir/test.json" ] && [ "$(trained_episodes "$dir/run")" -lt "$EPISODES" ]; then
    echo "$(basename "$dir"): tested at $(trained_episodes "$dir/run") of $EPISODES episodes; dropped, to resume"
    rm -f "$dir/test.json" "$dir/test.md"
  fi
done

runs=()
[ "${TABLES_ONLY:-0}" = 1 ] && SYSTEMS=""
seeds_of() {  # system: the seeds it runs with
  case $1 in ours|baseline|savn|ours-adaptive|org|ours-org) echo "$SEEDS" ;; *) echo "$ABLATION_SEEDS" ;; esac
}
for system in $SYSTEMS; do
  if is_adaptive "$system"; then continue; fi
  for seed in $(seeds_of "$system"); do runs+=("$system $seed"); done
done
# Failed runs are counted and named; the tables are still written from the others, and the script
# then exits non-zero.
failed=()
declare -A run_of=() reaped=()
for r in "${runs[@]}"; do
  # shellcheck disable=SC2086
  one_run $r &
  run_of[$!]=$r
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do
    done_pid=
    wait -n -p done_pid || failed+=("${run_of[$done_pid]}")
    reaped[$done_pid]=1
  done
done
for pid in "${!run_of[@]}"; do
  [ -n "${reaped[$pid]:-}" ] && continue
  wait "$pid" || failed+=("${run_of[$pid]}")
done
# The adaptive rows after the runs they start from, one at a time on both cores.
for system in $SYSTEMS; do
  is_adaptive "$system" || continue
  for seed in $(seeds_of "$system"); do one_adaptive_run "$system" "$seed" || failed+=("$system $seed"); done
done

"$eval_bin" --tables "$ROOT" --curves "$ROOT/validation_curves.svg" | tee "$ROOT/tables.md"

# The small files of every finished run, in the same layout (so `eval --tables` reads them
# too), for docs/RESULTS.md: reports, manifests, progress, logs and curves. The weights stay in
# runs/, except those of the systems in PUBLISH_WEIGHTS (the page's agents, ~30 MB each), which
# are published too so that a later session can ship them (runs/ does not outlive a checkout).
PUBLISH=${PUBLISH:-docs/results/reproduce}
PUBLISH_WEIGHTS=${PUBLISH_WEIGHTS:-"ours baseline ours-adaptive"}
mkdir -p "$PUBLISH"
cp "$ROOT/random.json" "$ROOT/oracle.json" "$ROOT/tables.md" "$ROOT/validation_curves.svg" "$PUBLISH/"
for dir in "$ROOT"/*/; do
  name=$(basename "$dir")
  [ -s "$dir/test.json" ] || continue
  mkdir -p "$PUBLISH/$name/weights" "$PUBLISH/$name/run"
  cp "$dir/test.json" "$dir/test.md" "$PUBLISH/$name/" 2>/dev/null || cp "$dir/test.json" "$PUBLISH/$name/"
  for f in "$dir"/weights/*.json; do
    case $(basename "$f") in encoder.json) ;; *) cp "$f" "$PUBLISH/$name/weights/" ;; esac
  done
  case " $PUBLISH_WEIGHTS " in
    *" ${name%-s*} "*)
      for f in "$dir"/weights/*.bpk; do
        [ -e "$f" ] || continue   # a run restored from its published files has no weights
        case $(basename "$f") in encoder.bpk) ;; *) cmp -s "$f" "$PUBLISH/$name/weights/$(basename "$f")" || cp "$f" "$PUBLISH/$name/weights/" ;; esac
      done ;;
  esac
  for f in checkpoint/progress.json progress.json log.jsonl curve.svg; do
    if [ -e "$dir/run/$f" ]; then cp "$dir/run/$f" "$PUBLISH/$name/run/"; fi
  done
done
echo "published to $PUBLISH"
if [ "${#failed[@]}" -gt 0 ]; then
  printf 'failed run (system seed): %s; see its train.log\n' "${failed[@]}" >&2
  exit 1
fi
