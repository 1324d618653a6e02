#!/usr/bin/env bash
# The demo: builds the static site into dist/ (the page's wasm package, installing wasm-pack
# and the matching wasm-bindgen-cli if missing, the page and the shipped trained weights) and
# serves exactly that folder on http://127.0.0.1:8000/ (PORT=... to change). Needs cargo and
# node.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v node >/dev/null 2>&1 || { echo "node (>= 18) is required to serve the page" >&2; exit 1; }
test -s web/weights/encoder.bpk || echo "warning: web/weights/encoder.bpk is missing; the page will say so" >&2
test -s web/weights/index.json || echo "warning: web/weights/index.json (the list of trained agents) is missing; the page will say so" >&2
scripts/build_site.sh dist
exec node scripts/serve.mjs "${PORT:-8000}" --root dist
