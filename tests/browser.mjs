// The page in a real browser (Debian's chromium driven by playwright-core): it loads with no
// console errors, a trained agent plays an episode to the end with its attention and map drawn,
// two agents play side by side, human keys move the agent, the evaluator finishes a small set and
// shows a table, Start stays disabled while weights that arrive slowly load, and a missing weights
// file shows a message instead of a blank page.
// The page is the static site (scripts/build_site.sh), served under a sub-path to prove it has
// no absolute paths.
// Usage: node tests/browser.mjs [screenshot-dir] [site-dir, default dist]
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = resolve(fileURLToPath(new URL('..', import.meta.url)));
const shots = resolve(process.argv[2] || join(root, 'target', 'browser'));
mkdirSync(shots, { recursive: true });
const port = 8700 + Math.floor(Math.random() * 200);
const site = resolve(process.argv[3] || join(root, 'dist'));
const url = `http://127.0.0.1:${port}/spatial-nav/`;

function fail(msg) { throw new Error(msg); }
function check(cond, msg) { if (!cond) fail(msg); console.log(`ok - ${msg}`); }

const server = spawn(process.execPath, [join(root, 'scripts', 'serve.mjs'), String(port), '127.0.0.1', '--root', site, '--base', '/spatial-nav/'],
  { stdio: ['ignore', 'pipe', 'inherit'] });
await new Promise((ok, bad) => {
  server.stdout.on('data', (d) => { if (String(d).includes('http://')) ok(); });
  server.on('exit', (c) => bad(new Error(`server exited ${c}`)));
});

const profile = mkdtempSync(join(tmpdir(), 'spatial-nav-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1280, height: 1100 },
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync'],
});

// Pixel statistics of a canvas: distinct colours among sampled pixels.
async function canvasColours(page, selector) {
  return page.$eval(selector, (c) => {
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 7) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    return seen.size;
  });
}

async function openPage(route) {
  const page = await context.newPage();
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  if (route) await page.route(route.pattern, route.handler);
  await page.goto(url);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 120000 });
  return { page, errors };
}

async function playToEnd(page) {
  await page.fill('#speed', '30');
  await page.click('#start');
  await page.click('#play');
  await page.waitForFunction(() => window.spatialNav.panels.filter((p, k) => k === 0 || !document.getElementById('panel-b').hidden)
    .every((p) => p.views.at(-1)?.done), null, { timeout: 120000 });
}

// Bytes the page has transferred so far (navigation and every resource), in total and for the
// weights alone.
async function transferred(page) {
  return page.evaluate(() => {
    const entries = [...performance.getEntriesByType('navigation'), ...performance.getEntriesByType('resource')];
    const sum = (es) => es.reduce((s, e) => s + e.transferSize, 0);
    return { all: sum(entries), weights: sum(entries.filter((e) => e.name.endsWith('.bpk'))) };
  });
}

try {
  const { page, errors } = await openPage();
  // A cold load (a fresh profile): what it transfers before the default episode starts, and
  // when its first frame is drawn.
  const cold = await transferred(page);
  const firstFrame = await page.evaluate(() => window.spatialNav.firstFrameMs);
  console.log(`figures: cold load: ${(cold.all / 1e6).toFixed(1)} MB transferred before the first episode (weights ${(cold.weights / 1e6).toFixed(1)} MB); first frame drawn ${firstFrame.toFixed(0)} ms after navigation`);
  // A reload revalidates the weights (ETag, 304) instead of downloading them again.
  await page.reload();
  await page.waitForSelector('body[data-ready="1"]', { timeout: 120000 });
  const warm = await transferred(page);
  check(cold.weights > 1e6 && warm.weights < 0.01 * cold.weights,
    `a reload does not download the weights again (${(warm.weights / 1e3).toFixed(1)} kB against ${(cold.weights / 1e6).toFixed(1)} MB)`);
  const agents = await page.$$eval('#agent-a option', (os) => os.map((o) => o.value));
  check(['ours', 'ours-adaptive', 'baseline'].every((a) => agents.includes(a)), `trained agents offered (${agents.join(', ')})`);
  // The default: the shipped policy with spatial attention (not the baseline) that validated best.
  const shipped = JSON.parse(readFileSync(join(root, 'web', 'weights', 'index.json'), 'utf8')).policies
    .map((name) => ({ name, m: JSON.parse(readFileSync(join(root, 'web', 'weights', `${name}.json`), 'utf8')) }));
  const best = shipped.filter((w) => w.m.model.kind !== 'baseline')
    .sort((p, q) => q.m.best_val_success - p.m.best_val_success || !!q.m.quantisation - !!p.m.quantisation)[0].name;
  check(await page.$eval('#agent-a', (s) => s.value) === best, `the default agent is ${best}, the best-validated agent with attention (int8 when it is shipped so)`);
  check(cold.all <= 16e6, `the page transfers at most 16 MB before the first episode (${(cold.all / 1e6).toFixed(1)} MB)`);
  // On load the default episode plays by itself, attention included; Start was disabled until then.
  await page.waitForFunction(() => window.spatialNav.panels[0].views.length > 3, null, { timeout: 60000 });
  const auto = await page.evaluate(() => window.spatialNav.panels[0].views);
  check(auto.slice(1).every((v) => v.maps), `the default episode plays by itself with its attention (${auto.length - 1} steps so far)`);
  const html = await (await page.request.get(url)).text();
  check(/<button id="start" disabled>/.test(html), 'Start is disabled until the page is ready');

  // A trained agent on a fixed test episode whose native trajectory is long enough to watch.
  await page.selectOption('#agent-a', 'ours');
  await page.fill('#episode-index', process.env.EPISODE || '76');
  await playToEnd(page);
  const a = await page.evaluate(() => window.spatialNav.panels[0].views);
  check(a.length >= 2 && a.at(-1).done, `ours played test episode to the end (${a.length - 1} steps)`);
  const maps = a.filter((v) => v.maps);
  check(maps.length === a.length - 1, 'every policy step reports attention maps');
  for (const v of maps) {
    for (const k of ['p', 'p_g', 'p_a', 'p_m']) {
      const s = v.maps[k].reduce((x, y) => x + y, 0);
      if (v.maps[k].length !== 49 || Math.abs(s - 1) > 1e-3) fail(`${k} has ${v.maps[k].length} cells summing to ${s}`);
    }
  }
  check(maps.length > 0, `p, p_g, p_a and p_m each have 49 cells summing to 1 (${maps.length} steps checked)`);
  check(await canvasColours(page, '#panel-a .view') > 50, 'the view with its attention overlay is drawn');
  check(await canvasColours(page, '#map') > 5, 'the top-down map is drawn');
  check(await canvasColours(page, '#panel-a .beta') > 2, 'the β chart is drawn');
  const resultText = await page.textContent('#panel-a .result');
  check(/SPL/.test(resultText), `the result panel shows the outcome ("${resultText.trim()}")`);
  const wantL = await page.evaluate((i) => window.spatialNav.episodes.test[i].L, Number(process.env.EPISODE || '76'));
  check(a.at(-1).L === wantL && resultText.includes(`L = ${wantL}`), `the step JSON and the result panel spell L = ${wantL} as the episode list does`);
  check(a[0].remaining === wantL && a.slice(1, -1).every((v) => Number.isInteger(v.remaining) && v.remaining >= 1) && a.at(-1).remaining == null,
    `every step reports the optimal actions left (L = ${wantL} at the start, none once the episode has ended)`);
  await page.screenshot({ path: join(shots, 'episode.png'), fullPage: true });

  // Side by side: ours and the baseline on the same episode, both paths on one map.
  // (Checking the box loads B's default agent; choosing another while that loads must keep
  // Start disabled until the newer choice is loaded too.)
  if (shipped.some((w) => w.name === 'savn-int8')) {
    const rival = await page.$eval('#agent-b', (s) => s.value);
    check(rival === 'savn-int8', `side by side offers SAVN first, the paper's Fig. 4 comparison (${rival})`);
  }
  await page.check('#side-by-side');
  await page.selectOption('#agent-b', 'baseline');
  await page.waitForFunction(() => !document.getElementById('start').disabled);
  check(await page.evaluate(() => window.spatialNav.policies.find((p) => p.name === 'baseline').loaded),
    'after a second choice of agent B, Start is enabled only once that agent is loaded');
  await playToEnd(page);
  const b = await page.evaluate(() => window.spatialNav.panels[1].views);
  check(b.length >= 2 && b.at(-1).done, `baseline played the same episode side by side (${b.length - 1} steps)`);
  check(await canvasColours(page, '#panel-b .view') > 50, 'the second view is drawn');
  check(b.every((v) => !v.maps), 'the baseline reports no attention (it has none)');
  await page.screenshot({ path: join(shots, 'side_by_side.png'), fullPage: true });
  // The paper's other Table 1 rows, when shipped, play side by side with ours too.
  for (const rival of ['savn-int8', 'scene-prior-int8'].filter((r) => shipped.some((w) => w.name === r))) {
    await page.selectOption('#agent-b', rival);
    await page.waitForFunction((r) => window.spatialNav.policies.find((p) => p.name === r).loaded
      && !document.getElementById('start').disabled, rival, { timeout: 120000 });
    await playToEnd(page);
    const r = await page.evaluate(() => window.spatialNav.panels[1].views);
    check(r.length >= 2 && r.at(-1).done && await canvasColours(page, '#panel-b .view') > 50,
      `${rival} played the episode side by side with ours (${r.length - 1} steps)`);
  }
  await page.uncheck('#side-by-side');

  // The adaptive agent: it adapts as it plays, and its attention shows with θ_k or with θ_0.
  {
    await page.selectOption('#agent-a', 'ours-adaptive');
    await page.fill('#episode-index', process.env.ADAPTIVE_EPISODE || '118');
    await playToEnd(page);
    const d = await page.evaluate(() => window.spatialNav.panels[0].views);
    const inner = d.filter((v) => v.adaptation?.inner_step).length;
    check(d.slice(1).every((v) => v.adaptation) && inner > 0,
      `ours-adaptive adapted as it played (${inner} inner steps in ${d.length - 1} steps)`);
    check(d.slice(1).every((v) => !!v.maps_theta0 === (v.adaptation.inner_steps - v.adaptation.inner_step > 0)),
      'each step after an inner step also reports θ_0\'s attention');
    check(await page.isVisible('#panel-a .toggles.params'), 'the θ_k / θ_0 toggle shows for an adaptive agent');
    const adapted = await page.textContent('#panel-a .range');
    const pixels = () => page.$eval('#panel-a .view', (c) => c.toDataURL());
    const adaptedPixels = await pixels();
    await page.screenshot({ path: join(shots, 'adaptive.png'), fullPage: true });
    await page.check('#panel-a .toggles.params input[value="theta0"]');
    const base = await page.textContent('#panel-a .range');
    check(adapted.endsWith('· θ_k') && base.endsWith('· θ_0') && adaptedPixels !== await pixels(),
      `the toggle paints θ_0's attention instead of θ_k's ("${adapted}" / "${base}")`);
    await page.screenshot({ path: join(shots, 'adaptive_theta0.png'), fullPage: true });
    await page.check('#panel-a .toggles.params input[value="adapted"]');
    await page.selectOption('#agent-a', 'ours');
  }

  // A detector-setting agent, when one is shipped: its detections over its view, with its
  // attention over the cells.
  if (await page.evaluate(() => window.spatialNav.policies.some((p) => p.name === 'ours-org-int8'))) {
    await page.selectOption('#agent-a', 'ours-org-int8');
    await page.fill('#episode-index', process.env.DETECTOR_EPISODE || '118');
    await playToEnd(page);
    const d = await page.evaluate(() => window.spatialNav.panels[0].views);
    check(d.length > 1 && d.slice(1).every((v) => Array.isArray(v.detections) && v.maps),
      `ours-org-int8 reports its detections and its attention at every step (${d.length - 1} steps)`);
    check(d.some((v) => (v.detections ?? []).some((b) => b.target)), 'the target is among its detections at some step');
    check(await canvasColours(page, '#panel-a .view') > 50, 'the detector agent\'s view is drawn');
    await page.screenshot({ path: join(shots, 'detector.png'), fullPage: true });
    await page.selectOption('#agent-a', 'ours');
  }

  // Human play: keys move the agent.
  await page.selectOption('#agent-a', 'human');
  await page.click('#start');
  const before = await page.evaluate(() => window.spatialNav.panels[0].views.at(-1).pose);
  await page.keyboard.press('ArrowLeft');
  await page.keyboard.press('PageDown');
  const after = await page.evaluate(() => window.spatialNav.panels[0].views.at(-1));
  check(after.step === 2 && after.pose.heading === (before.heading + 7) % 8 && after.pose.horizon === 1,
    `RotateLeft and LookDown keys moved the agent (heading ${before.heading} -> ${after.pose.heading})`);
  // The on-screen buttons take the same actions as the keys.
  await page.click('#pad button[data-action="RotateRight"]');
  await page.click('#pad button[data-action="LookUp"]');
  const tapped = await page.evaluate(() => window.spatialNav.panels[0].views.at(-1));
  check(tapped.step === 4 && tapped.pose.heading === before.heading && tapped.pose.horizon === before.horizon,
    `the on-screen right and look-up buttons moved the agent back (heading ${tapped.pose.heading})`);
  await page.click('#pad button[data-action="Done"]');
  const stats = await page.textContent('#human-stats');
  check(/1 episode/.test(stats), `the human's score is kept ("${stats}")`);
  // Side by side with a trained agent, it takes a step for each of the human's.
  await page.check('#side-by-side');
  await page.selectOption('#agent-b', 'ours');
  await page.click('#start');
  await page.keyboard.press('ArrowLeft');
  await page.keyboard.press('ArrowRight');
  const paired = await page.evaluate(() => window.spatialNav.panels.map((p) => p.views.length - 1));
  // (1 step when ours chose Done at once; 0 if B did not step.)
  check(paired[0] === 2 && paired[1] >= 1 && paired[1] <= 2,
    `side by side, ours steps with the human (${paired[1]} steps for the human's ${paired[0]})`);
  await page.uncheck('#side-by-side');

  // Any scene, a target never trained for: the scene's zero-shot classes are offered apart
  // from the room's targets, and the oracle finds one.
  await page.selectOption('#agent-a', 'oracle');
  await page.check('input[name=mode][value=custom]');
  await page.selectOption('#room', 'bedroom');
  await page.selectOption('#scene', 'bedroom:27');
  const never = await page.$$eval('#target optgroup option', (os) => os.map((o) => o.value));
  check(never.includes('Bed') && !never.includes('Lamp'), `bedroom:27 offers its never-trained classes apart (${never.join(', ')})`);
  await page.selectOption('#target', 'Bed');
  await playToEnd(page);
  const zs = await page.evaluate(() => window.spatialNav.panels[0].views.at(-1));
  check(zs.done && zs.success, `the oracle found the Bed, never a training target, in ${zs.step} steps`);
  await page.screenshot({ path: join(shots, 'zero_shot.png'), fullPage: true });
  await page.check('input[name=mode][value=fixed]');
  const zeroShot = await page.evaluate(() => window.spatialNav.episodes.zeroshot.length);
  check(zeroShot === 250, `the zeroshot split lists its 250 episodes (${zeroShot})`);

  // The evaluator in its worker.
  await page.selectOption('#eval-agent', 'ours');
  await page.selectOption('#eval-limit', '25');
  await page.click('#eval-run');
  await page.waitForSelector('#eval-table table', { timeout: 300000 });
  const report = JSON.parse(await page.getAttribute('#eval-table', 'data-report'));
  check(report.episodes === 25 && report.agent === 'ours', `the evaluator finished 25 episodes (Success ${report.overall.success})`);
  // Its workers' shares, joined, give the report one evaluation of the whole set gives.
  const workers = Number(await page.getAttribute('#eval-table', 'data-workers'));
  const cores = await page.evaluate(() => navigator.hardwareConcurrency);
  check(workers >= Math.min(2, cores), `the evaluator ran ${workers} workers on ${cores} cores (shares to join)`);
  const whole = await page.evaluate(() => window.spatialNav.nav.evaluate('ours', 'test', 25, () => {}));
  check(JSON.stringify(JSON.parse(whole)) === JSON.stringify(report),
    `the ${workers} evaluator workers' shares join into the single-pass report`);
  await page.screenshot({ path: join(shots, 'evaluator.png'), fullPage: true });
  // A phone's width (390 px): nothing sticks out sideways, human play's buttons are there.
  await page.setViewportSize({ width: 390, height: 844 });
  await page.click('#start');
  const wide = await page.evaluate(() => document.documentElement.scrollWidth);
  check(wide <= 390, `at 390 px wide the page fits without sideways scrolling (${wide} px)`);
  check(await page.isVisible('#pad button[data-action="MoveAhead"]'), 'at 390 px the on-screen action buttons show');
  await page.screenshot({ path: join(shots, 'phone.png'), fullPage: true });
  await page.setViewportSize({ width: 1280, height: 1100 });
  const figures = await page.evaluate(() => {
    const median = (a) => { const t = a.slice().sort((x, y) => x - y); return t[Math.floor(t.length / 2)]; };
    const s = window.spatialNav;
    return {
      step: median(s.stepTimes), update: median(s.updateTimes), memory: s.wasm.memory.buffer.byteLength,
      newView: median(s.newViewStepTimes), seenView: median(s.seenViewStepTimes),
      views: [s.newViewStepTimes.length, s.seenViewStepTimes.length],
    };
  });
  const workerMemory = Number(await page.getAttribute('#eval-table', 'data-memory'));
  console.log(`figures: median agent step on a new view (render + encode + policy) ${figures.newView.toFixed(2)} ms over ${figures.views[0]} steps, on a view seen before (policy, features cached) ${figures.seenView.toFixed(2)} ms over ${figures.views[1]}`);
  console.log(`figures: median policy step ${figures.step.toFixed(2)} ms; median page update per agent (step + view + overlay + charts + map) ${figures.update.toFixed(2)} ms; wasm memory: page ${(figures.memory / 2 ** 20).toFixed(1)} MiB, evaluator worker ${(workerMemory / 2 ** 20).toFixed(1)} MiB`);
  // The step alone, in a loop once the page is idle (nothing loading, drawing or evaluating
  // beside it): ours and ours-adaptive-int8 play test episodes 300–309 (which nothing above
  // played) twice; the second pass is on views seen before (the policy's step, features cached).
  const loop = await page.evaluate(() => {
    const median = (a) => { const t = a.slice().sort((x, y) => x - y); return t[Math.floor(t.length / 2)]; };
    const s = window.spatialNav;
    const out = {};
    for (const agent of ['ours', 'ours-adaptive-int8']) {
      const times = { fresh: [], seen: [] };
      for (const pass of [0, 1]) {
        for (let i = 300; i < 310; i++) {
          const run = s.nav.startFixed(agent, 'test', i);
          for (;;) {
            const t = performance.now();
            const v = JSON.parse(s.nav.step(run));
            const ms = performance.now() - t;
            if (pass === 1) times.seen.push(ms); else if (v.encoded) times.fresh.push(ms);
            if (v.done) break;
          }
          s.nav.close(run);
        }
      }
      out[agent] = { fresh: median(times.fresh), seen: median(times.seen), steps: times.seen.length };
    }
    return out;
  });
  for (const [agent, f] of Object.entries(loop)) {
    console.log(`figures: ${agent}'s step in a loop on the idle page: median ${f.seen.toFixed(2)} ms on a view seen before (${f.steps} steps), ${f.fresh?.toFixed(2) ?? 'n/a'} ms on a new one`);
  }
  if (process.env.FULL_EVAL) {
    await page.selectOption('#eval-limit', '');
    const t = Date.now();
    await page.click('#eval-run');
    await page.waitForFunction(() => document.querySelector('#eval-table')?.dataset.report?.includes('"episodes": 1000'), null, { timeout: 1800000 });
    const full = JSON.parse(await page.getAttribute('#eval-table', 'data-report'));
    console.log(`full in-browser test evaluation: ${((Date.now() - t) / 1000).toFixed(1)} s with ${await page.getAttribute('#eval-table', 'data-workers')} workers, ${full.episodes} episodes, SPL ${full.overall.spl}, Success ${full.overall.success}; worker wasm memory ${(Number(await page.getAttribute('#eval-table', 'data-memory')) / 2 ** 20).toFixed(1)} MiB`);
    if (process.env.NATIVE_FULL_REPORT) {
      const native = JSON.parse(readFileSync(process.env.NATIVE_FULL_REPORT, 'utf8'));
      check(JSON.stringify(native.overall) === JSON.stringify(full.overall) && JSON.stringify(native.by_room) === JSON.stringify(full.by_room),
        'the in-browser 1000-episode table equals the native eval JSON');
    }
    await page.screenshot({ path: join(shots, 'evaluator_full.png'), fullPage: true });
  }
  check(errors.length === 0, `no console errors${errors.length ? `: ${errors.join(' | ')}` : ''}`);
  await page.close();

  // Weights that arrive slowly: held back until the test lets them through. While the default
  // agent's weights load, and again while a newly chosen agent's load, Start, Play and Step stay
  // disabled (pressed then they would do nothing), and they come back once the weights are in.
  const gates = new Map([best, 'ours'].map((name) => {
    let open;
    const opened = new Promise((go) => { open = go; });
    return [name, { opened, open }];
  }));
  const release = (name) => gates.get(name).open();
  const slow = await context.newPage();
  const slowErrors = [];
  slow.on('pageerror', (e) => slowErrors.push(String(e)));
  await slow.route(new RegExp(`weights/(${best}|ours)\\.bpk$`), async (r) => {
    const name = r.request().url().match(/weights\/([^/]+)\.bpk$/)[1];
    await gates.get(name).opened;
    await r.continue();
  });
  const buttons = () => slow.evaluate(() => ['start', 'play', 'step'].map((id) => document.getElementById(id).disabled));
  const status = () => slow.textContent('#status');
  await slow.goto(url);
  await slow.waitForFunction((b) => document.getElementById('status').textContent.includes('Loading the shipped weights'), null, { timeout: 60000 });
  await slow.waitForTimeout(300);
  check((await buttons()).every((d) => d), `Start, Play and Step are disabled while the default agent's weights load ('${await status()}')`);
  check(await slow.evaluate(() => document.body.dataset.ready !== '1'), 'and the page does not call itself ready');
  release(best);
  await slow.waitForSelector('body[data-ready="1"]', { timeout: 120000 });
  check(!(await buttons())[0], 'Start is enabled once they are in');
  await slow.selectOption('#agent-a', 'ours');
  await slow.waitForFunction(() => document.getElementById('status').textContent.includes('Loading the chosen agent'), null, { timeout: 60000 });
  await slow.waitForTimeout(300);
  check((await buttons()).every((d) => d), `Start, Play and Step are disabled while a newly chosen agent's weights load ('${await status()}')`);
  release('ours');
  await slow.waitForFunction(() => !document.getElementById('start').disabled, null, { timeout: 120000 });
  check((await buttons()).every((d) => !d) && /Ready: press Start/.test(await status()), `and enabled once they are in ('${await status()}')`);
  await slow.click('#start');
  await slow.click('#step');
  const slowViews = await slow.evaluate(() => window.spatialNav.panels[0].views);
  check(slowViews.length === 2 && slowViews[1].maps, 'then Start and Step play the chosen agent');
  check(slowErrors.length === 0, `no uncaught errors${slowErrors.length ? `: ${slowErrors.join(' | ')}` : ''}`);
  await slow.close();

  // A missing and a corrupt weights file: messages, and the rest of the page still works.
  const broken = await openPage({
    pattern: /weights\/(ours|baseline)\.bpk$/,
    handler: (r) => (r.request().url().includes('ours')
      ? r.fulfill({ status: 404, body: 'gone' })
      : r.fulfill({ status: 200, body: Buffer.alloc(4096, 7) })),
  });
  // The two agents' weights load when they are first chosen.
  for (const agent of ['ours', 'baseline']) {
    await broken.page.selectOption('#agent-a', agent);
    await broken.page.waitForFunction((a) => document.getElementById('errors').textContent.includes(`'${a}'`), agent, { timeout: 60000 });
  }
  const fallback = await broken.page.$eval('#agent-a', (sel) => sel.value);
  check(fallback === best, `agent A falls back to an agent that can play (${fallback})`);
  const msg = await broken.page.textContent('#errors');
  check(/'ours'/.test(msg) && /404/.test(msg), 'a missing weights file is reported');
  check(/'baseline'/.test(msg) && /corrupt or truncated|SHA-256/.test(msg), 'a corrupt weights file is reported');
  console.log(`  messages: ${msg.trim().replace(/\n/g, ' | ')}`);
  const left = await broken.page.$$eval('#agent-a option', (os) => os.map((o) => o.value));
  check(!left.includes('ours') && !left.includes('baseline') && left.includes('random'), 'the page still offers the other agents');
  await broken.page.selectOption('#agent-a', 'random');
  await broken.page.click('#start');
  await broken.page.click('#step');
  const steps = await broken.page.evaluate(() => window.spatialNav.panels[0].views.length);
  check(steps === 2, 'and plays with them');
  await broken.page.screenshot({ path: join(shots, 'missing_weights.png') });

  // A download that stops halfway (the server promises the whole length, then sends half):
  // a message naming the agent, and no progress bar left behind.
  const halfway = await openPage({
    pattern: /weights\/ours\.bpk$/,
    handler: async (r) => {
      const real = await r.fetch();
      const body = await real.body();
      return r.fulfill({ status: 200, headers: { ...real.headers(), 'content-length': String(body.length) }, body: body.subarray(0, body.length >> 1) });
    },
  });
  await halfway.page.selectOption('#agent-a', 'ours');
  await halfway.page.waitForFunction(() => document.getElementById('errors').textContent.includes("'ours'"), null, { timeout: 60000 });
  check(await halfway.page.evaluate(() => document.getElementById('download').hidden), 'a download that stops halfway leaves no progress bar behind');
  console.log(`  message: ${(await halfway.page.textContent('#errors')).trim()}`);
  check(!halfway.errors.some((e) => !e.startsWith('Failed to load resource')), 'and nothing throws');
  await halfway.page.close();

  // A manifest of the wrong shape, a burnpack cut mid-tensor, then bad numbers in the boxes:
  // each gives a message, nothing throws, and the page still plays.
  const odd = await openPage({
    pattern: /weights\/(ours\.json|baseline\.bpk)$/,
    handler: async (r) => {
      if (r.request().url().endsWith('ours.json')) return r.fulfill({ status: 200, body: '{"hello": "world"}' });
      const real = await r.fetch();
      const body = await real.body();
      // Whole as a download (its length says half), cut as a burnpack.
      return r.fulfill({ status: 200, contentType: 'application/octet-stream', body: body.subarray(0, Math.floor(body.length / 2)) });
    },
  });
  await odd.page.selectOption('#agent-a', 'baseline');
  await odd.page.waitForFunction(() => document.getElementById('errors').textContent.includes("'baseline'"), null, { timeout: 60000 });
  const oddMsg = await odd.page.textContent('#errors');
  check(/'ours'/.test(oddMsg) && /manifest/.test(oddMsg), 'a manifest of the wrong shape is reported');
  check(/'baseline'/.test(oddMsg) && /corrupt or truncated/.test(oddMsg), 'a burnpack cut mid-tensor is reported');
  await odd.page.selectOption('#agent-a', 'oracle');
  await odd.page.fill('#episode-index', '5000');
  await odd.page.click('#start');
  check(/test episode number must be a whole number from 0 to 999, not '5000'/.test(await odd.page.textContent('#errors')),
    'an episode number out of range is refused with a message');
  await odd.page.check('input[name=mode][value=custom]');
  for (const bad of ['', '1.5', '-3']) {
    // Set as typed (fill refuses these in a number box): the value, then the input event.
    await odd.page.evaluate((v) => {
      const seed = document.getElementById('seed');
      seed.value = v;
      seed.dispatchEvent(new Event('input', { bubbles: true }));
    }, bad);
    await odd.page.click('#start');
  }
  const seedMsg = await odd.page.textContent('#errors');
  check(/start seed must be a whole number/.test(seedMsg) && /not '1.5'/.test(seedMsg) && /not '-3'/.test(seedMsg),
    'an empty, fractional or negative start seed is refused with a message');
  await odd.page.fill('#seed', '7');
  await odd.page.click('#start');
  await odd.page.click('#step');
  check(await odd.page.evaluate(() => window.spatialNav.panels[0].views.length) === 2, 'the page still plays after the bad input');
  check(odd.errors.length === 0, `no uncaught errors in the console${odd.errors.length ? `: ${odd.errors.join(' | ')}` : ''}`);
  console.log(`  messages: ${(await odd.page.textContent('#errors')).trim().replace(/\n/g, ' | ')}`);
  console.log(`screenshots in ${shots}`);
} finally {
  await context.close();
  server.kill();
  rmSync(profile, { recursive: true, force: true });
}
