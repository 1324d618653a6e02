// One of the in-browser evaluator's workers: its own copy of the wasm crate and the weights, so
// the page stays responsive while it plays its share of the fixed episodes exactly as the
// native `eval` plays them; the page joins the shares' outcomes into the report.
import init, { Navigator } from './pkg/spatial_nav.js';

let nav = null;
let wasm = null;
let encoderLoaded = false;

async function bytes(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
}
async function text(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.text();
}

async function ready(agent) {
  if (!nav) {
    wasm = await init();
    nav = new Navigator();
  }
  const loaded = JSON.parse(nav.agents());
  if (loaded.includes(agent) || ['random', 'oracle'].includes(agent)) return;
  if (!encoderLoaded) {
    nav.loadEncoder(await text('weights/encoder.json'), await bytes('weights/encoder.bpk'));
    encoderLoaded = true;
  }
  nav.loadPolicy(await text(`weights/${agent}.json`), await bytes(`weights/${agent}.bpk`));
}

self.onmessage = async ({ data }) => {
  try {
    postMessage({ type: 'progress', phase: 'loading', done: 0, total: 1 });
    await ready(data.agent);
    const outcomes = nav.evaluateShare(data.agent, data.split, data.limit, data.share, data.shares, (done, total) => {
      postMessage({ type: 'progress', done, total });
    });
    postMessage({ type: 'outcomes', outcomes, memory: wasm.memory.buffer.byteLength });
  } catch (e) {
    postMessage({ type: 'error', message: e.message ?? String(e) });
  }
};
