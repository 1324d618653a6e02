#!/usr/bin/env bash
# Carries a training run cut by a sitting's end over to the next sitting: `runs/` does not
# outlive a checkout, so what a resume needs is committed instead (issue 16 item 5).
#
#   scripts/carry.sh save RUN DEST      # RUN: a reproduce.sh run folder (runs/reproduce-v4/scene-prior-s1)
#   scripts/carry.sh restore DEST RUN   # puts it back; then rerun the same reproduce.sh command
#
# `save` copies the last checkpoint (policy, AMSGrad state, progress) and, where they exist, the
# best-so-far policy, the run's log and its train.log into DEST, with SHA256SUMS. A save cut
# between its two renames left only run/checkpoint.old/, which `train --resume` would take: that
# one is carried then. Files over 45 MB (the AMSGrad state: 3x the parameters, 131 MB for Scene
# Prior) are split into 45 MB pieces, under GitHub's 100 MB limit per file. `restore` checks every
# piece against PIECES, joins them and checks each whole file against SHA256SUMS, so a truncated
# or altered copy is refused, not resumed from. scripts/kill_resume.sh carries a run midway and
# checks that it still ends bit for bit where the uninterrupted run does.
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "carry.sh: $*" >&2; exit 1; }
PIECE_BYTES=$((45 * 1024 * 1024))
usage="usage: scripts/carry.sh save RUN DEST | scripts/carry.sh restore DEST RUN"
checkpoint_files=(policy.bpk policy.json progress.json optimizer.state)
optional=(run/best.bpk run/best.json run/log.jsonl train.log)

save() {  # run dest
  local run=$1 dest=$2 from f target
  from=$run/run/checkpoint
  [ -d "$from" ] || from=$run/run/checkpoint.old
  [ -d "$from" ] || fail "$run/run/checkpoint/ is missing: nothing to carry"
  local pairs=()  # source:carried-name
  for f in "${checkpoint_files[@]}"; do
    [ -s "$from/$f" ] || fail "$from/$f is missing"
    pairs+=("$from/$f:run/checkpoint/$f")
  done
  for f in "${optional[@]}"; do
    if [ -s "$run/$f" ]; then pairs+=("$run/$f:$f"); fi
  done
  rm -rf "$dest"
  mkdir -p "$dest"
  # A checkpoint swapped in while it is copied would mix two saves: the progress file must be
  # the same before and after.
  local before
  before=$(sha256sum < "$from/progress.json")
  for pair in "${pairs[@]}"; do
    f=${pair%%:*} target=$dest/${pair#*:}
    mkdir -p "$(dirname "$target")"
    if [ "$(stat -c %s "$f")" -gt "$PIECE_BYTES" ]; then
      split -b "$PIECE_BYTES" -d -a 2 "$f" "$target.part-"
    else
      cp "$f" "$target"
    fi
  done
  if [ ! -s "$from/progress.json" ] || [ "$before" != "$(sha256sum < "$from/progress.json")" ]; then
    fail "a checkpoint was written while copying; run it again"
  fi
  # Sums of what was copied (the log grows while a run trains; a resume trims it to the
  # checkpoint's updates).
  for pair in "${pairs[@]}"; do
    f=${pair#*:}
    if [ -e "$dest/$f" ]; then
      (cd "$dest" && sha256sum "$f")
    else
      echo "$(cat "$dest/$f".part-* | sha256sum | cut -d' ' -f1)  $f"
    fi
  done > "$dest/SHA256SUMS"
  (cd "$dest" && find . -type f ! -name SHA256SUMS ! -name PIECES | sort | xargs sha256sum) > "$dest/PIECES"
  echo "carried $from to $dest ($(du -sh "$dest" | cut -f1)): $(grep -o '"episodes": *[0-9]*' "$dest/run/checkpoint/progress.json")"
}

restore() {  # dest run
  local dest=$1 run=$2 f sums
  for f in SHA256SUMS PIECES; do [ -s "$dest/$f" ] || fail "$dest/$f is missing: $dest holds no carried run"; done
  (cd "$dest" && sha256sum --quiet -c PIECES) || fail "a piece under $dest does not match PIECES"
  for f in checkpoint checkpoint.old checkpoint.next; do
    if [ -e "$run/run/$f" ]; then fail "$run/run/$f already exists: remove it first to restore over it"; fi
  done
  while read -r _ f; do
    mkdir -p "$run/$(dirname "$f")"
    if [ -e "$dest/$f" ]; then
      cp "$dest/$f" "$run/$f"
    else
      compgen -G "$dest/$f.part-*" >/dev/null || fail "$dest/$f is missing"
      cat "$dest/$f".part-* > "$run/$f"
    fi
  done < "$dest/SHA256SUMS"
  sums=$(realpath "$dest/SHA256SUMS")
  (cd "$run" && sha256sum --quiet -c "$sums") || fail "a joined file under $run does not match $dest/SHA256SUMS"
  echo "restored $run from $dest: $(grep -o '"episodes": *[0-9]*' "$run/run/checkpoint/progress.json")"
}

[ $# = 3 ] || fail "$usage"
case $1 in
  save) save "$2" "$3" ;;
  restore) restore "$2" "$3" ;;
  *) fail "$usage" ;;
esac
