#!/usr/bin/env bash
# Writes the static site: one self-contained folder (default dist/) with the page, the wasm
# package and the shipped weights, every URL in it relative, so any static file server can
# serve it at any base path (GitHub Pages, `python3 -m http.server`, scripts/serve.mjs).
# Usage: scripts/build_site.sh [DIR]   (builds pkg/ first with scripts/build_web.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-dist}
case "$out" in /|.|..|"") echo "refusing to write the site into '$out'" >&2; exit 1 ;; esac

scripts/build_web.sh
# The weights the page offers: the encoder, the index and each policy it lists. Missing ones
# are left out with a warning; the page then says what it could not load.
policies=""
if [ -s web/weights/index.json ]; then
  policies=$(node -e 'const i = require(process.argv[1]); if (!Array.isArray(i.policies)) process.exit(1); console.log(i.policies.join("\n"))' "$PWD/web/weights/index.json") ||
    { echo "web/weights/index.json does not list the policies" >&2; exit 1; }
fi
staging="$out.next"
rm -rf "$staging"
mkdir -p "$staging/pkg" "$staging/weights"
cp web/index.html web/style.css web/app.js web/worker.js "$staging/"
cp pkg/spatial_nav.js pkg/spatial_nav_bg.wasm "$staging/pkg/"
for name in index.json encoder.json encoder.bpk $(for p in $policies; do echo "$p.json $p.bpk"; done); do
  if [ -f "web/weights/$name" ]; then cp "web/weights/$name" "$staging/weights/"
  else echo "warning: web/weights/$name is missing; the site goes without it" >&2; fi
done
# Swapped in whole, so a server pointed at the folder never sees half a site.
rm -rf "$out"
mv "$staging" "$out"
du -sh "$out" | sed 's/\t/ /; s/$/ (the static site)/'
