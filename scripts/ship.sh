#!/usr/bin/env bash
# Ships trained agents to the page: copies one frozen encoder and three policies' manifests into
# web/weights/ (ours, ours-adaptive and the baseline), links each policy's f32 weights where they
# were published (web/weights/NAME.bpk is a relative symlink into docs/results/, so a ship adds no
# second 30 MB copy to the repository), writes their int8 copies (eval quantise), scores every one
# of them, f32 and int8, on the 1000 test episodes into docs/results/shipped/ and the f32 ones on
# the 250 zero-shot episodes into docs/results/zeroshot/shipped-*, and rewrites the fixtures the
# page's Node test compares against (the first 50 episodes of ours' and ours-adaptive-int8's native
# traces). A policy trained on another encoder than ENCODER is refused. SCENE_PRIOR=PATH (optional)
# ships the Scene Prior agent too, as web/weights/scene-prior.* and its int8 copy, and SAVN=PATH
# (optional) the SAVN agent as web/weights/savn.* and its int8 copy, listed after the three.
#
#   ENCODER=runs/encoder-v4 OURS=docs/results/reproduce-v4/ours-s3/weights/ours \
#   ADAPTIVE=docs/results/reproduce-v4/ours-adaptive-s3/weights/ours-adaptive \
#   BASELINE=docs/results/reproduce-v4/baseline-s3/weights/baseline scripts/ship.sh
#
# Each policy is named by its path without the extension (NAME.json + NAME.bpk); its .bpk must
# be a committed file under docs/results/ (scripts/reproduce.sh publishes the page's systems'
# weights there). Commit what it writes in one commit: every ship rewrites the three int8 copies
# (~23 MB) and the encoder (1 MB).
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "ship.sh: $*" >&2; exit 1; }
: "${ENCODER:?ENCODER=DIR (holding encoder.json and encoder.bpk) is required}"
: "${OURS:?OURS=PATH (ours.json and ours.bpk without the extension) is required}"
: "${ADAPTIVE:?ADAPTIVE=PATH (the adaptive ours, without the extension) is required}"
: "${BASELINE:?BASELINE=PATH (the baseline, without the extension) is required}"

field() { node -e 'const m = require(process.argv[1]); console.log(m[process.argv[2]] ?? "")' "$PWD/$1" "$2"; }
model_name() { node -e 'const m = require(process.argv[1]).model; console.log(m.adaptation ? (m.kind === "baseline" ? "savn" : m.kind + "-adaptive") : m.kind)' "$PWD/$1"; }

for f in "$ENCODER/encoder.json" "$ENCODER/encoder.bpk"; do [ -s "$f" ] || fail "$f is missing"; done
encoder_sha=$(field "$ENCODER/encoder.json" sha256)
# The three policies this script ships, in the page's order, each with its source path.
pairs=("ours-adaptive:$ADAPTIVE" "ours:$OURS" "baseline:$BASELINE")
names=(ours-adaptive ours baseline)
if [ -n "${SCENE_PRIOR:-}" ]; then pairs+=("scene-prior:$SCENE_PRIOR"); names+=(scene-prior); fi
if [ -n "${SAVN:-}" ]; then pairs+=("savn:$SAVN"); names+=(savn); fi
int8s=("${names[@]/%/-int8}")
for pair in "${pairs[@]}"; do
  want=${pair%%:*} path=${pair#*:}
  for f in "$path.json" "$path.bpk"; do [ -s "$f" ] || fail "$f is missing"; done
  case $(realpath --relative-to=. "$path.bpk") in
    docs/results/*) ;;
    *) fail "$path.bpk is not under docs/results/: publish it there first (scripts/reproduce.sh PUBLISH_WEIGHTS), so the page links a committed file" ;;
  esac
  got=$(model_name "$path.json")
  [ "$got" = "$want" ] || fail "$path.json is a '$got' policy, not '$want'"
  [ "$(field "$path.json" encoder_sha256)" = "$encoder_sha" ] ||
    fail "$path.json was trained on another encoder than $ENCODER/encoder.bpk (SHA-256 differs)"
done

cargo build --release --quiet --bin eval
eval_bin=${CARGO_TARGET_DIR:-target}/release/eval
out=web/weights
# Staged first, so that the sources may be web/weights' own files.
stage=target/ship-stage
rm -rf "$stage"
mkdir -p "$stage"
cp "$ENCODER/encoder.json" "$ENCODER/encoder.bpk" "$stage/"
# Agents shipped by hand beside these (such as the detector setting's ours-org-int8: README),
# any policy of index.json other than the three and their int8 copies, stay when they were
# trained on this encoder (a symlinked .bpk is kept as the link); they are listed last.
extra=()
if [ -s "$out/index.json" ]; then
  for name in $(node -e 'for (const p of require(process.argv[1]).policies) console.log(p)' "$PWD/$out/index.json"); do
    case " ${names[*]} ${int8s[*]} " in *" $name "*) continue ;; esac
    if [ -s "$out/$name.json" ] && [ -s "$out/$name.bpk" ] && [ "$(field "$out/$name.json" encoder_sha256)" = "$encoder_sha" ]; then
      cp -P "$out/$name.json" "$out/$name.bpk" "$stage/"
      extra+=("$name")
    else
      echo "ship.sh: leaving out $name (missing, or trained on another encoder)" >&2
    fi
  done
fi
for pair in "${pairs[@]}"; do
  name=${pair%%:*} path=${pair#*:}
  cp "$path.json" "$stage/$name.json"
  ln -s "$(realpath --relative-to="$out" "$path.bpk")" "$stage/$name.bpk"
done
rm -f "$out"/*.bpk "$out"/*.json
mv "$stage"/* "$out/"
for name in "${names[@]}"; do [ -s "$out/$name.bpk" ] || fail "$out/$name.bpk does not resolve"; done
printf '{"policies":[%s]}\n' "$(printf '"%s",' "${names[@]}" | sed 's/,$//')" > "$out/index.json"
for name in "${names[@]}"; do "$eval_bin" quantise "$out/$name.json"; done
for name in "${extra[@]}"; do
  node -e 'const f = process.argv[1], i = require(f); i.policies.push(process.argv[2]); require("fs").writeFileSync(f, JSON.stringify(i) + "\n")' \
    "$PWD/$out/index.json" "$name"
done

reports=docs/results/shipped
mkdir -p "$reports" crate/tests/fixtures
rm -f "$reports"/*
for name in "${names[@]}" "${int8s[@]}" "${extra[@]}"; do
  trace=target/ship-$name-trace.jsonl
  "$eval_bin" --agent model --weights "$out/$name.json" --split test --trace "$trace" \
    --json "$reports/${name}_test.json" > "$reports/${name}_test.md"
  echo "$name: $(grep -m1 -i 'overall' "$reports/${name}_test.md")"
  case $name in ours|ours-adaptive-int8) head -50 "$trace" > "crate/tests/fixtures/${name}_test_trace50.jsonl" ;; esac
done
for name in "${names[@]}"; do
  "$eval_bin" --agent model --weights "$out/$name.json" --split zeroshot \
    --json "docs/results/zeroshot/shipped-$name.json" > "docs/results/zeroshot/shipped-$name.md"
  echo "$name, zero-shot: $(grep -m1 -i 'overall' "docs/results/zeroshot/shipped-$name.md")"
done
echo "shipped to $out; reports in $reports and docs/results/zeroshot; fixtures in crate/tests/fixtures"
