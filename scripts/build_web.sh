#!/usr/bin/env bash
# Builds the page's wasm package into pkg/ (wasm-pack, --target web, +simd128 from
# .cargo/config.toml), installing the wasm tools first if they are missing, then optimises the
# module with binaryen's wasm-opt -O2 from npm (scripts/wasm-opt/; Debian's binaryen 108 breaks
# the module, and wasm-pack's own wasm-opt step, which would download a binaryen, is off in
# crate/Cargo.toml). WASM_OPT=0 skips the optimisation.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/wasm_tools.sh
# The dev profile is release's settings (Cargo.toml), in the target folder of the Node test
# (`wasm-pack test --node crate` in scripts/test.sh), so the page and the test share one wasm
# build of burn: scripts/test.sh builds it once, not twice.
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}/wasm-node" \
  wasm-pack build crate --dev --target web --out-dir ../pkg --no-typescript -- --features web
wasm=pkg/spatial_nav_bg.wasm
if [ "${WASM_OPT:-1}" != 0 ]; then
  opt=scripts/wasm-opt/node_modules/.bin/wasm-opt
  [ -x "$opt" ] || (cd scripts/wasm-opt && npm ci --no-audit --no-fund --silent)
  before=$(wc -c < "$wasm")
  # The features the module uses (rustc's wasm32 defaults and +simd128); -O2 takes about a
  # minute here, -O3 twice that for 3% fewer bytes.
  "$opt" -O2 --enable-simd --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
    --enable-mutable-globals --enable-reference-types --enable-multivalue "$wasm" -o "$wasm.opt"
  mv "$wasm.opt" "$wasm"
  echo "wasm-opt -O2: $before -> $(wc -c < "$wasm") bytes"
fi
ls -l "$wasm"
