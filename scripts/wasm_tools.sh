#!/usr/bin/env bash
# Installs what the wasm builds and tests need and is missing: the wasm32 target, wasm-pack, and
# the wasm-bindgen-cli (wasm-bindgen, wasm-bindgen-test-runner) whose version equals Cargo.lock's
# (wasm-pack uses a wasm-bindgen on PATH only then).
set -euo pipefail
cd "$(dirname "$0")/.."

rustup target list --installed | grep -q wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/[^0-9.]/, "", $0); print; exit }' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | awk '{ print $2 }' || true)
if [ "$have" != "$want" ]; then
  echo "installing wasm-bindgen-cli $want (found '${have:-none}')"
  cargo install wasm-bindgen-cli --version "$want"
fi
command -v wasm-pack >/dev/null 2>&1 || cargo install wasm-pack
