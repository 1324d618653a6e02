#!/usr/bin/env bash
# Builds the page's wasm package into pkg/ (wasm-pack, --target web, +simd128 from
# .cargo/config.toml), installing the wasm tools first if they are missing.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/wasm_tools.sh
wasm-pack build crate --release --target web --out-dir ../pkg --no-typescript -- --features web
ls -l pkg/spatial_nav_bg.wasm
