#!/usr/bin/env bash
# Killed training loses nothing: trains a small A2C run once without interruption, then the same
# run again, stopped by an abort at each of the two points of a checkpoint save (its files
# written; the old folder moved aside, the new one not yet in place) and by SIGKILL at random
# moments, resumed with --resume after every stop. The finished run must equal the uninterrupted
# one bit for bit (checkpoint weights, optimiser state, exported weights) and its log must hold
# every update once, with the same losses, returns and validation figures. Midway the run is
# carried to another folder and back by scripts/carry.sh, as between two sittings.
#   scripts/kill_resume.sh [work-dir]      KILLS=8 for more random kills (default 6)
set -euo pipefail
cd "$(dirname "$0")/.."
root=${1:-target/kill-resume}
kills=${KILLS:-6}
fail() { echo "kill_resume: $*" >&2; exit 1; }

cargo build --release --quiet --bin train
bin=target/release/train
rm -rf "$root"
mkdir -p "$root/ref-weights" "$root/killed-weights"
for d in ref-weights killed-weights; do cp web/weights/encoder.json web/weights/encoder.bpk "$root/$d/"; done
args=(--stage policy --scenes-per-room 1 --episodes 240 --val-every 3 --val-episodes 8)

"$bin" "${args[@]}" --out "$root/ref-weights" --run-dir "$root/ref" >"$root/ref.log" 2>&1 ||
  fail "the uninterrupted run failed: $(tail -3 "$root/ref.log")"

resume=("$bin" "${args[@]}" --out "$root/killed-weights" --run-dir "$root/killed" --resume)
killed() { "${resume[@]}" >>"$root/killed.log" 2>&1; }
stops=0 sigkills=0
# Aborts inside a save: after its files, and between its two renames (the second save: the
# first has no old folder to move aside).
for point in checkpoint-files checkpoint-swap; do
  rc=0
  SPATIAL_NAV_ABORT_AT=$point killed || rc=$?
  # abort(): SIGABRT, status 134, after the line naming the point.
  [ "$rc" = 134 ] || fail "the run did not abort at $point (exit status $rc)"
  grep -q "aborting at $point" "$root/killed.log" || fail "no abort at $point in the log"
  stops=$((stops + 1))
done
[ -d "$root/killed/checkpoint.old" ] || fail "the abort between the renames left no checkpoint.old"
# Carried over as between two sittings (scripts/carry.sh: saved, the folder removed, restored
# elsewhere and moved back), the run goes on from the copy.
sitting=$root/sitting
rm -rf "$sitting" "$root/carried"
mkdir -p "$sitting"
mv "$root/killed" "$sitting/run"
cp "$root/killed.log" "$sitting/train.log"
scripts/carry.sh save "$sitting" "$root/carried" >/dev/null || fail "carry.sh save failed"
rm -rf "$sitting"
scripts/carry.sh restore "$root/carried" "$sitting" >/dev/null || fail "carry.sh restore failed"
mv "$sitting/run" "$root/killed"
# SIGKILL at random moments of training: each time once the log reaches a random update past
# the checkpoint resumed from, after a random delay of up to 0.3 s. The log line of a
# checkpoint's update is written just before its save, so some kills land inside a save.
updates=$(wc -l < "$root/ref/log.jsonl")
for _ in $(seq "$kills"); do
  done_updates=$(wc -l < "$root/killed/log.jsonl" 2>/dev/null || echo 0)
  [ "$done_updates" -lt $((updates - 1)) ] || break
  target=$((done_updates + 1 + RANDOM % (updates - 1 - done_updates)))
  # exec: the background job's pid is the trainer's, so the SIGKILL reaches it.
  (exec "${resume[@]}" >>"$root/killed.log" 2>&1) &
  pid=$!
  while kill -0 "$pid" 2>/dev/null && [ "$(wc -l < "$root/killed/log.jsonl" 2>/dev/null || echo 0)" -lt "$target" ]; do
    sleep 0.05
  done
  sleep "$(awk -v r="$RANDOM" 'BEGIN { printf "%.2f", 0.3 * r / 32767 }')"
  kill -9 "$pid" 2>/dev/null || true
  # Counted by the trainer's exit status: a kill sent after it had finished does not count.
  rc=0
  wait "$pid" 2>/dev/null || rc=$?
  if [ "$rc" = 137 ]; then
    stops=$((stops + 1)) sigkills=$((sigkills + 1))
  elif [ "$rc" != 0 ]; then
    fail "a resumed run failed with exit status $rc: $(tail -3 "$root/killed.log")"
  fi
done
killed || fail "the last resume failed: $(tail -3 "$root/killed.log")"

for f in checkpoint/policy.bpk checkpoint/optimizer.state; do
  cmp -s "$root/ref/$f" "$root/killed/$f" || fail "$f differs from the uninterrupted run's"
done
cmp -s "$root/ref-weights/ours.bpk" "$root/killed-weights/ours.bpk" || fail "the exported weights differ"
cmp -s "$root/ref/best.bpk" "$root/killed/best.bpk" || fail "best.bpk differs"
# shellcheck disable=SC2016  # JavaScript, not shell
node -e '
  const fs = require("fs");
  const read = (p) => fs.readFileSync(p, "utf8").trim().split("\n").map((l) => JSON.parse(l));
  const [ref, got] = [read(process.argv[1]), read(process.argv[2])];
  const updates = got.map((l) => l.update).join(",");
  if (updates !== ref.map((l) => l.update).join(",")) throw new Error(`updates ${updates}`);
  // Timing, memory and the feature cache (rebuilt after each resume) may differ; nothing else.
  const skip = new Set(["elapsed_s", "steps_per_s", "peak_rss_mb", "feature_cache_mb"]);
  ref.forEach((r, i) => {
    for (const k of Object.keys(r)) {
      if (!skip.has(k) && JSON.stringify(r[k]) !== JSON.stringify(got[i][k])) {
        throw new Error(`update ${r.update}: ${k} ${got[i][k]} against ${r[k]}`);
      }
    }
  });
' "$root/ref/log.jsonl" "$root/killed/log.jsonl" || fail "the resumed log differs from the uninterrupted one"
resumes=$(grep -c "resuming at update" "$root/killed.log" || true)
# Every run after the second abort starts from a checkpoint: one per SIGKILL, and the last.
[ "$resumes" -ge $((sigkills + 1)) ] || fail "$resumes resumes from a checkpoint for $sigkills SIGKILLs"
echo "kill_resume: $stops stops (2 aborts inside saves, $sigkills SIGKILLs during training), $resumes resumes from a checkpoint, one carry (scripts/carry.sh); weights, optimiser state and log equal the uninterrupted run's"
