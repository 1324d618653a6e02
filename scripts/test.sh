#!/usr/bin/env bash
# Runs every test of the project: formatting, lints, the Rust test suite (release: the tests
# build and search whole scenes), the evaluator and training end to end, the wasm build under
# Node (pixels bit-identical to native; the page's API choosing the native actions), and the page
# in Chromium. Installs what it needs that is missing (wasm tools, chromium, playwright-core).
set -euo pipefail
cd "$(dirname "$0")/.."
# Reports and fixtures go under target/ (which CARGO_TARGET_DIR may have moved elsewhere).
mkdir -p target

# Each step's wall time, summed up at the end (CI's budget is 45 minutes).
timings=() current="" started=$SECONDS
step() {
  [ -n "$current" ] && timings+=("$(printf '%6ds  %s' $((SECONDS - started)) "$current")")
  current=$* started=$SECONDS
  printf '\n==> %s\n' "$*"
}
# A check that fails says what failed and stops the script. Under `set -e` a failing command
# before the last of an `a && b` list, or a failing `! cmd`, would not stop it: every check is one
# command per line, or ends in `|| fail`.
fail() { echo "FAIL: $*" >&2; exit 1; }
# A refusal: the command fails with an error naming the problem ($1), and not by a Rust panic
# (exit status 101, "panicked at"), whose message could hold the same words.
expect_error() {
  local want=$1 rc=0 out; shift
  out=$("$@" 2>&1) || rc=$?
  [ "$rc" != 0 ] || fail "accepted: $*"
  [ "$rc" != 101 ] || fail "panicked instead of refusing: $*: $out"
  if grep -q "panicked at" <<<"$out"; then fail "panicked instead of refusing: $*: $out"; fi
  grep -q "$want" <<<"$out" || fail "expected '$want' in: $out"
}
# A PNG file: the signature's "PNG" after its first byte.
expect_png() { [ "$(head -c 4 "$1" | tail -c 3)" = PNG ] || fail "$1 is not a PNG"; }
# A cargo or wasm-pack test log whose passing tests number at least $2 (a filter matching
# nothing, or a cfg that empties a suite, passes with 0 tests).
expect_tests_passed() {
  local ran
  ran=$(grep -o 'test result: ok\. [0-9]* passed' "$1" | grep -o '[0-9]* passed' | awk '{s += $1} END {print s + 0}')
  [ "$ran" -ge "$2" ] || fail "$1: $ran tests passed, expected at least $2"
}
# Jobs started in the background (the browser's install, the wasm test under Node) end with the
# script, with their children (the test runner's node would outlive it).
stop_background() {
  local job
  for job in $(jobs -p); do pkill -P "$job" 2>/dev/null; kill "$job" 2>/dev/null; done
  true
}
trap stop_background EXIT

step "toolchain"
if command -v rustup >/dev/null 2>&1; then
  rustup target list --installed | grep -q wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
  rustup component list --installed | grep -q rustfmt || rustup component add rustfmt
  rustup component list --installed | grep -q clippy || rustup component add clippy
fi
command -v node >/dev/null 2>&1 || { echo "node (>= 18) is required for the wasm tests" >&2; exit 1; }
# Debian packages the tests need (as root, or through sudo).
apt_install() {
  local sudo=()
  [ "$(id -u)" = 0 ] || sudo=(sudo)
  "${sudo[@]}" apt-get update -qq || return 1
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null || return 1
}
# Chromium, shellcheck, Mesa's software Vulkan driver (lavapipe, for the wgpu backend's tests)
# and playwright-core install (network and disk) while the builds below use the cores; one apt
# call, so that no two hold dpkg's lock.
install_browser() {
  local missing=()
  command -v chromium >/dev/null 2>&1 || missing+=(chromium)
  command -v shellcheck >/dev/null 2>&1 || missing+=(shellcheck)
  compgen -G "/usr/share/vulkan/icd.d/lvp_icd.*.json" >/dev/null || missing+=(mesa-vulkan-drivers)
  if [ "${#missing[@]}" -gt 0 ]; then
    apt_install "${missing[@]}" || return 1
  fi
  (cd tests && npm install --no-audit --no-fund --silent)
}
install_browser > target/browser-install.log 2>&1 &
browser_install=$!

step "rustfmt"
cargo fmt --all -- --check

step "clippy"
cargo clippy --release --all-targets -- -D warnings
# The page API (web.rs) exists only for wasm32.
cargo clippy --release --target wasm32-unknown-unknown --no-default-features --features web --lib -- -D warnings

# The page's API under Node (crate/tests/web_node.rs, by the plain `wasm-pack test --node crate`):
# it takes the native actions on 50 test episodes, refuses bad input, and its evaluator gives the
# native report on all 1000 (the committed fixtures, which a native run is checked against
# below). It is CI's longest test, so it starts first and runs in the background on one core
# while the steps after it use the other, in its own target folder so that they do not wait on
# its lock. The page's build (scripts/build_web.sh, below) uses that folder and its build of burn.
step "page API under Node (wasm-pack test --node crate), started in the background"
scripts/wasm_tools.sh
# (An absolute folder: wasm-pack runs cargo inside crate/.)
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}/wasm-node" WASM_BINDGEN_TEST_TIMEOUT=3000 \
  wasm-pack test --node crate > target/node_test.log 2>&1 &
node_test=$!

step "cargo test (release)"
# The library's, the binaries' and the integration tests; the examples, which hold no tests, are
# compiled by clippy above (--all-targets) rather than built and linked here, and the crate has
# no doc tests.
cargo test --release --lib --bins --tests

step "evaluator: Oracle must score 100/100 on the 1000 test episodes"
cargo run --release --quiet --bin eval -- --agent oracle --split test --json target/oracle_test.json
node -e '
const r = require(process.argv[1]);
if (r.episodes !== 1000 || r.overall.success !== 100 || r.overall.spl !== 100) {
  console.error("oracle report is not 100/100 on 1000 episodes:", JSON.stringify(r.overall)); process.exit(1);
}' "$PWD/target/oracle_test.json"
cargo run --release --quiet --bin eval -- --agent random --split test --json target/random_test.json >/dev/null
cargo run --release --quiet --bin eval -- --agent oracle --split val --sample 40 --seed 3 --trace target/trace.jsonl >/dev/null
[ "$(wc -l < target/trace.jsonl)" -eq 40 ] || fail "the trace has $(wc -l < target/trace.jsonl) lines, not 40"
cargo run --release --quiet --bin eval -- --render-scene kitchen:26 --out target/kitchen26.png >/dev/null
expect_png target/kitchen26.png
# A malformed episode file is refused with a message, not a panic.
echo '{"format":"spatial-nav-episodes"}' > target/bad_episodes.json
expect_error "malformed episode file" cargo run --release --quiet --bin eval -- --episodes target/bad_episodes.json

step "training and model evaluation end to end (tiny budget)"
smoke=target/smoke
rm -rf "$smoke"
mkdir -p "$smoke/weights"
cp web/weights/encoder.json web/weights/encoder.bpk "$smoke/weights/"
# Encoder pretraining (train's first stage when no encoder is found), at a tiny budget (~10 s).
cargo run --release --quiet --bin train -- --stage encoder --scenes-per-room 1 --encoder-frames 64 \
  --encoder-epochs 1 --out "$smoke/encoder" >/dev/null
[ -s "$smoke/encoder/encoder.bpk" ] || fail "the encoder smoke run wrote no weights"
grep -q '"kind": "encoder"' "$smoke/encoder/encoder.json" || fail "the encoder smoke run wrote no encoder manifest"
train() { cargo run --release --quiet --bin train -- --stage policy --scenes-per-room 1 --val-every 2 --val-episodes 8 \
  --out "$smoke/weights" --run-dir "${run_dir:-$smoke/run}" "$@"; }
# A fresh run replaces the log a dead run left in its folder (a resumed one continues it).
mkdir -p "$smoke/run"
echo '{"stale": "line of a dead run"}' > "$smoke/run/log.jsonl"
train --episodes 24
grep -q "<polyline" "$smoke/run/curve.svg" || fail "the smoke run drew no curve"
[ -s "$smoke/weights/ours.bpk" ] || fail "the smoke run exported no weights"
[ -s "$smoke/run/checkpoint/optimizer.state" ] || fail "the smoke run saved no optimizer state in its checkpoint"
grep -q '"policies":\["ours"\]' "$smoke/weights/index.json" || fail "the export did not list ours in $smoke/weights/index.json"
[ "$(wc -l < "$smoke/run/log.jsonl")" -eq 2 ] || fail "the fresh smoke log has $(wc -l < "$smoke/run/log.jsonl") lines, not 2"
# A resumed run continues from the checkpoint instead of starting over, and drops what a killed
# run logged after its last checkpoint (here a line for update 3 of a checkpoint at update 2).
echo '{"update": 3, "stale": "logged after the checkpoint"}' >> "$smoke/run/log.jsonl"
resumed=$(train --episodes 48 --resume 2>&1)
echo "$resumed" | grep -q "resuming at update 2" || { echo "resume did not continue: $resumed" >&2; exit 1; }
[ "$(wc -l < "$smoke/run/log.jsonl")" -eq 4 ] || fail "the resumed log has $(wc -l < "$smoke/run/log.jsonl") lines, not 4"
if grep -q stale "$smoke/run/log.jsonl"; then fail "a stale log line survived the resume"; fi
# The paper's rounds (--update rounds: 12 per-episode steps per round) train and resume too.
run_dir="$smoke/rounds" train --episodes 24 --update rounds
run_dir="$smoke/rounds" train --episodes 36 --update rounds --resume
[ "$(wc -l < "$smoke/rounds/log.jsonl")" -eq 3 ] || fail "the rounds smoke log is not 3 lines"
# The adaptive agent (--adapt): episodes adapt as they play, each round steps on their
# meta-gradients, and the run resumes; eval adapts it by default and evaluates θ_0 with --no-adapt.
mkdir -p "$smoke/adaptive-weights"
cp web/weights/encoder.json web/weights/encoder.bpk "$smoke/adaptive-weights/"
adaptive() { cargo run --release --quiet --bin train -- --stage policy --scenes-per-room 1 --val-every 2 \
  --val-episodes 8 --out "$smoke/adaptive-weights" --run-dir "${run_dir:-$smoke/adaptive}" --update rounds --adapt "$@"; }
# It starts from the trained non-adaptive smoke policy (--init) with a fresh learned loss.
episodes_of() { node -e 'console.log(require(process.argv[1]).training_episodes)' "$PWD/$1"; }
init_episodes=$(episodes_of "$smoke/weights/ours.json")
init_run=$(adaptive --episodes 24 --init "$smoke/weights/ours.bpk" 2>&1)
echo "$init_run" | grep -q "ours.bpk ($init_episodes episodes of training)" || fail "the adaptive run did not start from --init: $init_run"
adaptive --episodes 36 --resume
[ "$(wc -l < "$smoke/adaptive/log.jsonl")" -eq 3 ] || fail "the adaptive smoke log is not 3 lines"
grep -q '"alpha": 0.01' "$smoke/adaptive-weights/ours-adaptive.json" || fail "the adaptive export's manifest records no adaptation"
exported=$(episodes_of "$smoke/adaptive-weights/ours-adaptive.json")
[ "$exported" -eq $((init_episodes + 24)) ] || [ "$exported" -eq $((init_episodes + 36)) ] ||
  fail "the adaptive export's $exported training episodes do not count the --init policy's $init_episodes"
for flag in "" --no-adapt; do
  cargo run --release --quiet --bin eval -- --agent model --weights "$smoke/adaptive-weights/ours-adaptive.json" --sample 8 \
    ${flag:+"$flag"} >/dev/null || fail "eval of the adaptive smoke weights failed (${flag:-adapting})"
done
# A3C: two asynchronous workers of 2 episodes each; 24 episodes are 12 updates, validated every
# 2 x 2 x 2 = 8 episodes.
mkdir -p "$smoke/a3c-weights"
cp web/weights/encoder.json web/weights/encoder.bpk "$smoke/a3c-weights/"
cargo run --release --quiet --bin train -- --stage policy --scenes-per-room 1 --val-every 2 --val-episodes 8 \
  --out "$smoke/a3c-weights" --run-dir "$smoke/a3c" --workers 2 --envs 2 --episodes 24
[ "$(wc -l < "$smoke/a3c/log.jsonl")" -eq 12 ] || fail "the A3C smoke log is not 12 lines"
[ "$(grep -c val_success "$smoke/a3c/log.jsonl")" -eq 3 ] || fail "the A3C smoke run did not validate 3 times"
cargo run --release --quiet --bin eval -- --agent model --weights "$smoke/weights/ours.json" --split test --sample 20 --json "$smoke/eval.json" >/dev/null
node -e 'const r = require(process.argv[1]); if (r.episodes !== 20 || r.agent !== "ours") process.exit(1)' "$PWD/$smoke/eval.json" ||
  fail "the smoke model's report is not 20 episodes of ours"
# The detector setting: ORG and ours on ORG train on the detector's rows (degraded by default,
# recorded in the manifest), and eval reports the share of views along their paths in which
# the target is detected.
for model in org ours-org; do
  run_dir="$smoke/$model" train --model "$model" --episodes 24 >/dev/null
  grep -q '"detector": "degraded"' "$smoke/weights/$model.json" || fail "the $model export records no detector"
  cargo run --release --quiet --bin eval -- --agent model --weights "$smoke/weights/$model.json" --sample 8 \
    > "$smoke/$model-eval.md" || fail "eval of the $model smoke weights failed"
  grep -q "The detector reports the target in .*% of the views along the paths" "$smoke/$model-eval.md" ||
    fail "eval of $model does not report the detected views"
done
# The tables of scripts/reproduce.sh from a folder laid out as it writes one.
tables=target/smoke-tables
rm -rf "$tables"
mkdir -p "$tables/ours-s1/weights" "$tables/ours-s1/run"
cp target/random_test.json "$tables/random.json"
cp target/oracle_test.json "$tables/oracle.json"
cp "$smoke/eval.json" "$tables/ours-s1/test.json"
cp "$smoke/weights/ours.json" "$tables/ours-s1/weights/"
cp "$smoke/run/checkpoint/progress.json" "$smoke/run/log.jsonl" "$tables/ours-s1/run/"
cargo run --release --quiet --bin eval -- --tables "$tables" --curves "$tables/curves.svg" > "$tables/tables.md"
grep -q "<polyline" "$tables/curves.svg" || fail "the validation curves have no line"
grep -q "ours s1" "$tables/curves.svg" || fail "the validation curves do not name the smoke run"
grep -q "| Ours, non-adaptive (extra) | 1 | 7540362 | " "$tables/tables.md" || { echo "tables lack the smoke run:"; cat "$tables/tables.md"; exit 1; } >&2
grep -q "| Ours (MHA) | not run |" "$tables/tables.md" || fail "the tables do not mark MHA as not run"
# eval's subcommand spells the same call as the older flag.
cargo run --release --quiet --bin eval -- tables "$tables" > "$tables/tables-subcommand.md"
cmp -s "$tables/tables.md" "$tables/tables-subcommand.md" || fail "eval tables DIR and eval --tables DIR differ"
# The minutes chart of the update-rule comparison, from the smoke run's log.
cargo run --release --quiet --bin eval -- --minutes-chart "$tables/minutes.png" --log "ours=$smoke/run/log.jsonl" >/dev/null
expect_png "$tables/minutes.png"
# The episodes chart of the budget comparison: the adaptive smoke run drawn after its --init policy.
cargo run --release --quiet --bin eval -- episodes-chart "$tables/episodes.png" --log "ours=$smoke/run/log.jsonl" \
  --log "adaptive=$smoke/adaptive/log.jsonl" >/dev/null
expect_png "$tables/episodes.png"
# Two agents' reports on the same sampled episodes, differenced with a paired interval; reports of
# different episodes are refused.
cargo run --release --quiet --bin eval -- --agent random --split test --sample 20 --json "$smoke/random20.json" >/dev/null
cargo run --release --quiet --bin eval -- paired-gap --report "random=$smoke/random20.json" --report "ours=$smoke/eval.json" > "$tables/paired.md"
if ! grep -q "| ours − random | 95% interval (paired bootstrap over the 20 episodes of test" "$tables/paired.md" ||
  [ "$(grep -c '^| S' "$tables/paired.md")" != 4 ]; then
  { echo "paired-gap's table:"; cat "$tables/paired.md"; } >&2
  fail "paired-gap's table lacks its header or its four columns"
fi
# Wrong model, corrupt and truncated weights are refused with a message naming the problem.
expect_error "weights are for model 'ours', not 'baseline'" \
  cargo run --release --quiet --bin eval -- --agent model --model baseline --weights "$smoke/weights/ours.json" --sample 4
head -c 1000 "$smoke/weights/ours.bpk" > "$smoke/weights/cut.bpk"
cp "$smoke/weights/ours.json" "$smoke/weights/cut.json"
expect_error "corrupt or truncated" cargo run --release --quiet --bin eval -- --agent model --weights "$smoke/weights/cut.json" --sample 4
# The page's int8 storage of a trained policy: written by eval quantise beside it and listed,
# scored by eval under its own name, and not quantised twice.
cargo run --release --quiet --bin eval -- quantise "$smoke/weights/ours.json" >/dev/null
grep -q '"ours-int8"' "$smoke/weights/index.json" || fail "eval quantise did not list ours-int8"
cargo run --release --quiet --bin eval -- --agent model --weights "$smoke/weights/ours-int8.json" --split test --sample 8 \
  --json "$smoke/eval_int8.json" >/dev/null
node -e 'const r = require(process.argv[1]); if (r.episodes !== 8 || r.agent !== "ours-int8") process.exit(1)' "$PWD/$smoke/eval_int8.json" ||
  fail "the int8 smoke model's report is not 8 episodes of ours-int8"
expect_error "a paired difference needs the same episodes" \
  cargo run --release --quiet --bin eval -- paired-gap --report "ours=$smoke/eval.json" --report "int8=$smoke/eval_int8.json"
expect_error "already quantised" cargo run --release --quiet --bin eval -- quantise "$smoke/weights/ours-int8.json"
expect_error "unknown update 'sometimes'" cargo run --release --quiet --bin train -- --update sometimes
expect_error "the learning rate must be in (0, 1)" cargo run --release --quiet --bin train -- --lr 0
expect_error "unknown model 'nope'" cargo run --release --quiet --bin train -- --model nope
expect_error "possible values: all, encoder, policy" cargo run --release --quiet --bin train -- --stage sometimes
expect_error "possible values: flex, ndarray" cargo run --release --quiet --bin train -- --backend gpu
expect_error "pass --update rounds" cargo run --release --quiet --bin train -- --adapt
expect_error "unknown meta-gradient 'second'" cargo run --release --quiet --bin train -- --meta second
expect_error "unknown detector 'blurry'" cargo run --release --quiet --bin train -- --model org --detector blurry
expect_error "ours reads no detections" cargo run --release --quiet --bin train -- --model ours --detector perfect
expect_error "org trains non-adaptive" cargo run --release --quiet --bin train -- --model org --adapt --update rounds
expect_error "detector box_jitter must be in .0, 1., not 2" cargo run --release --quiet --bin eval -- detections --box-jitter 2
# A run folder that holds a checkpoint is not restarted over it, and a damaged checkpoint is
# refused by name, not overwritten.
run_dir="$smoke/rounds" expect_error "already holds a run's checkpoint" train --episodes 24
# --init takes a policy of the run's model, and an adaptive one only for an adaptive run.
run_dir="$smoke/init-kind" expect_error "weights are for model 'ours', not 'baseline'" \
  train --model baseline --episodes 12 --init "$smoke/weights/ours.bpk"
run_dir="$smoke/init-adaptive" expect_error "pass --adapt to train it on" \
  train --episodes 12 --init "$smoke/adaptive-weights/ours-adaptive.bpk"
# An adaptive run resumes only as one.
run_dir="$smoke/adaptive" expect_error "pass --adapt to resume it" train --episodes 48 --resume
# Adaptive A3C: two asynchronous workers of 2 adapting episodes each.
run_dir="$smoke/adaptive-a3c" adaptive --episodes 8 --workers 2 --envs 2
[ "$(wc -l < "$smoke/adaptive-a3c/log.jsonl")" -eq 4 ] || fail "the adaptive A3C smoke log is not 4 lines"
head -c 5000 "$smoke/rounds/checkpoint/policy.bpk" > "$smoke/cut.bpk"
mv "$smoke/cut.bpk" "$smoke/rounds/checkpoint/policy.bpk"
run_dir="$smoke/rounds" expect_error "checkpoint/policy.bpk" train --episodes 48 --resume
[ "$(wc -c < "$smoke/rounds/checkpoint/policy.bpk")" -eq 5000 ] || fail "the damaged checkpoint was overwritten"

step "killed training resumes to the uninterrupted run, bit for bit (scripts/kill_resume.sh)"
scripts/kill_resume.sh target/kill-resume

step "wasm: build, pixels identical to native, render speed under Node"
cargo build --release --lib --target wasm32-unknown-unknown --no-default-features
expected=$(cargo run --release --quiet --bin bench -- --checksum 64)
node tests/wasm_render.mjs "${CARGO_TARGET_DIR:-target}"/wasm32-unknown-unknown/release/spatial_nav.wasm "$expected" 1

step "page: the static site (wasm-pack on the Node test's build, +simd128; scripts/build_site.sh writes dist/)"
scripts/build_site.sh dist
for f in index.html app.js worker.js style.css pkg/spatial_nav_bg.wasm weights/index.json weights/encoder.bpk; do
  [ -s "dist/$f" ] || fail "the site lacks $f"
done

step "demo server: a burst of fuzzed request paths (tests/serve_fuzz.mjs)"
node tests/serve_fuzz.mjs 400

# In Chromium: episode, attention, map, side by side, human keys, evaluator, missing weights.
# The Node test's fixtures are the native evaluator's: the first 50 episodes of `eval --trace`
# and the whole `eval --json` report, for ours (f32) and ours-adaptive-int8 (adapts, int8).
step "the Node test's fixtures equal a fresh native run"
fixture=target/web-fixture
mkdir -p "$fixture"
cargo build --release --quiet --bin eval
fixture_runs=()
for agent in ours ours-adaptive-int8; do
  "${CARGO_TARGET_DIR:-target}"/release/eval --agent model --weights "web/weights/$agent.json" --split test \
    --trace "$fixture/${agent}_test_trace.jsonl" --json "$fixture/${agent}_test.json" >/dev/null &
  fixture_runs+=($!)
done
for run in "${fixture_runs[@]}"; do wait "$run" || fail "a native fixture run failed"; done
for pair in "ours:docs/results/shipped/ours_test.json" "ours-adaptive-int8:docs/results/shipped/ours-adaptive-int8_test.json"; do
  agent=${pair%%:*} report=${pair#*:}
  head -50 "$fixture/${agent}_test_trace.jsonl" | cmp - "crate/tests/fixtures/${agent}_test_trace50.jsonl" ||
    fail "the native trace of $agent differs from crate/tests/fixtures/${agent}_test_trace50.jsonl"
  cmp "$fixture/${agent}_test.json" "$report" || fail "the native report of $agent differs from $report"
done

step "page in Chromium (tests/browser.mjs)"
wait "$browser_install" || { cat target/browser-install.log; fail "installing chromium / shellcheck / playwright-core failed"; }

CHROMIUM="$(command -v chromium)" node tests/browser.mjs target/browser dist

step "wgpu backend on Mesa's lavapipe: parity with flex, and a 24-episode training"
# The tests that need an adapter are #[ignore]d in a plain `cargo test`; here lavapipe is one.
cargo test --release --lib -- --ignored wgpu 2>&1 | tee target/wgpu_tests.log
expect_tests_passed target/wgpu_tests.log 2
wgpu_out="$smoke/wgpu-weights"
mkdir -p "$wgpu_out"
cp web/weights/encoder.json web/weights/encoder.bpk "$wgpu_out/"
wgpu_train() { cargo run --release --quiet --bin train -- --stage policy --scenes-per-room 1 --val-every 2 \
  --val-episodes 8 --out "$wgpu_out" --run-dir "${run_dir:-$smoke/wgpu}" "$@"; }
wgpu_train --backend wgpu-cpu --episodes 24 >/dev/null
[ -s "$wgpu_out/ours.bpk" ] || fail "the wgpu-cpu smoke run exported no weights"
cargo run --release --quiet --bin eval -- --backend wgpu-cpu --agent model \
  --weights "$wgpu_out/ours.json" --sample 4 >/dev/null || fail "eval on wgpu-cpu failed"
# Without a GPU (CI has none) --backend wgpu names what it looked for; with one, it trains.
if ! out=$(run_dir="$smoke/wgpu-gpu" wgpu_train --backend wgpu --episodes 12 2>&1); then
  echo "$out" | grep -q "no GPU adapter" || { echo "unexpected error text: $out" >&2; exit 1; }
fi

step "shellcheck (scripts/*.sh, .ci/run)"
shellcheck scripts/*.sh .ci/run

step "page API under Node (started before cargo test): waiting for it to finish"
node_ok=0; wait "$node_test" || node_ok=$?
cat target/node_test.log
[ "$node_ok" = 0 ] || { echo "the wasm test under Node failed" >&2; exit 1; }
expect_tests_passed target/node_test.log 5

step "all tests passed"
printf '%s\n' "wall time per step:" "${timings[@]}" "$(printf '%6ds  total' "$SECONDS")"
