// Loads the simulator's wasm build in Node, checks its pixel checksum against the native one,
// and measures rendering speed. Usage: node tests/wasm_render.mjs WASM EXPECTED_CHECKSUM [SECONDS]
import { readFileSync } from 'node:fs';

const [wasmPath, expected, seconds = '2'] = process.argv.slice(2);
if (!wasmPath || !expected) {
  console.error('usage: node tests/wasm_render.mjs WASM EXPECTED_CHECKSUM [SECONDS]');
  process.exit(2);
}
const { instance } = await WebAssembly.instantiate(readFileSync(wasmPath), {});
const x = instance.exports;
let t = performance.now();
x.sn_prepare();
const prepareMs = performance.now() - t;
const checksum = BigInt.asUintN(64, x.sn_checksum(128, 64)).toString();
if (checksum !== expected) {
  console.error(`FAIL: wasm pixel checksum ${checksum} differs from native ${expected}`);
  process.exit(1);
}
const fps = {};
for (const size of [128, 300]) {
  x.sn_render(size, 20); // warm-up
  let frames = 0;
  t = performance.now();
  while (performance.now() - t < Number(seconds) * 1000) {
    x.sn_render(size, 50);
    frames += 50;
  }
  fps[`wasm_render_fps_${size}`] = Math.round(frames / ((performance.now() - t) / 1000));
}
console.log(JSON.stringify({ checksum_matches_native: true, wasm_world_build_ms: Math.round(prepareMs / 4), ...fps }));
