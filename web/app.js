// The page: loads the wasm crate and the shipped weights, plays episodes live with the
// attention painted over the agent's view, and runs the evaluator in a worker.
import init, { Navigator } from './pkg/spatial_nav.js';

const $ = (id) => document.getElementById(id);
const ACTION_LABELS = { MoveAhead: 'ahead', RotateLeft: 'left', RotateRight: 'right', LookDown: 'down', LookUp: 'up', Done: 'Done' };
const BETA_COLOURS = ['#e07b00', '#1a9a4a', '#7b3fc4'];
const BETA_NAMES = ['target β_g', 'action β_a', 'memory β_m'];
const KEYS = { ArrowUp: 'MoveAhead', ArrowLeft: 'RotateLeft', ArrowRight: 'RotateRight', PageUp: 'LookUp', PageDown: 'LookDown', Enter: 'Done' };
const VIEW = 300;
const MAP_PX_PER_M = 52;

// Everything the page knows, in one place. `controls` is the form's values, read by
// readControls on every change and nowhere else, so the logic below never reads the DOM.
const state = {
  nav: null, catalog: null, episodes: {}, policies: [], panels: [], playing: false, timer: null,
  human: { episodes: 0, successes: 0, splSum: 0 }, stepTimes: [], newViewStepTimes: [], seenViewStepTimes: [], updateTimes: [], weightErrors: [],
  wasm: null, controls: null, firstFrameMs: undefined,
};
window.spatialNav = state; // for the browser test and for curious researchers

function showError(message) {
  const box = $('errors');
  box.textContent = (box.textContent ? box.textContent + '\n' : '') + message;
}
function setStatus(text) { $('status').textContent = text; }
window.addEventListener('error', (e) => showError(`Error: ${e.message}`));
window.addEventListener('unhandledrejection', (e) => showError(`Error: ${e.reason?.message ?? e.reason}`));

async function fetchOk(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r;
}
/// A download's bytes; over 1 MB with a progress bar under the status line. A download that
/// stops halfway throws, so its caller says so instead of leaving the bar stuck.
async function download(url, what) {
  const r = await fetchOk(url);
  const total = Number(r.headers.get('content-length')) || 0;
  if (!r.body || total <= 1e6) return new Uint8Array(await r.arrayBuffer());
  const bar = $('download');
  bar.hidden = false;
  $('download-label').textContent = `downloading ${what} (${(total / 1e6).toFixed(1)} MB)`;
  $('download-progress').value = 0;
  try {
    const bytes = new Uint8Array(total);
    const reader = r.body.getReader();
    let received = 0;
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      if (received + value.length > total) throw new Error(`${url}: more bytes than its ${total}`);
      bytes.set(value, received);
      received += value.length;
      $('download-progress').value = received / total;
    }
    if (received !== total) throw new Error(`${url}: the download stopped at ${received} of ${total} bytes`);
    return bytes;
  } finally {
    bar.hidden = true;
  }
}

// The agents on offer are the policies the weights folder lists (train --out adds each one),
// described from their manifests. Only the default agent's weights load with the page; any
// other's load when it is first chosen (ensurePolicy).
async function loadWeights() {
  try {
    const m = await (await fetchOk('weights/encoder.json')).text();
    state.nav.loadEncoder(m, await download('weights/encoder.bpk', 'the encoder'));
  } catch (e) {
    state.weightErrors.push(`encoder: ${e.message}`);
    showError(`Could not load the encoder weights (${e.message}). Trained agents are unavailable; random, oracle and human play still work.`);
    return;
  }
  let names = [];
  try {
    const index = await (await fetchOk('weights/index.json')).json();
    if (!Array.isArray(index.policies) || !index.policies.every((n) => typeof n === 'string')) {
      throw new Error('expected {"policies": ["name", ...]}');
    }
    names = index.policies;
  } catch (e) {
    state.weightErrors.push(`index: ${e.message}`);
    showError(`Could not read the list of trained agents, weights/index.json (${e.message}); random, oracle and human play still work.`);
  }
  for (const name of names) {
    try {
      const manifest = await (await fetchOk(`weights/${name}.json`)).text();
      state.policies.push({ ...JSON.parse(state.nav.describePolicy(manifest)), file: name, manifest, loaded: false });
    } catch (e) {
      state.weightErrors.push(`${name}: ${e.message}`);
      showError(`Could not load the '${name}' weights (${e.message}); that agent is unavailable.`);
    }
  }
  state.policies.sort((p, q) => (p.name < q.name ? -1 : 1));
  // The default agent's weights; one that fails to load leaves the list, and the next default
  // is tried (random needs none).
  while (!(await ensurePolicy(defaultAgent())));
}

/// Loads a listed policy's weights the first time it is needed. False, with a message, when
/// they cannot be loaded; the agent is then no longer offered.
async function ensurePolicy(name) {
  const p = state.policies.find((q) => q.name === name);
  if (!p) return true; // random, oracle, human
  p.loading ??= (async () => {
    try {
      state.nav.loadPolicy(p.manifest, await download(`weights/${p.file}.bpk`, `the ${name} weights`));
      p.loaded = true;
    } catch (e) {
      state.weightErrors.push(`${name}: ${e.message}`);
      showError(`Could not load the '${name}' weights (${e.message}); that agent is unavailable.`);
      state.policies = state.policies.filter((q) => q !== p);
      if (state.catalog) {
        // The agent that failed leaves the lists; a panel that had chosen it gets one that can play.
        fillAgentSelects();
        const playable = state.policies.find((q) => q.loaded)?.name ?? 'random';
        for (const id of ['agent-a', 'agent-b']) {
          const chosen = state.policies.find((q) => q.name === $(id).value);
          if (chosen && !chosen.loaded && !chosen.loading) $(id).value = playable;
        }
        readControls();
      }
    }
    return p.loaded;
  })();
  return p.loading;
}

/// The chosen agents' weights, loaded before they play: Start, Play and Step wait meanwhile.
async function loadChosen() {
  const wanted = () => (state.controls.sideBySide ? state.controls.agents : state.controls.agents.slice(0, 1));
  const ready = () => wanted().every((a) => state.policies.find((p) => p.name === a)?.loaded ?? true);
  if (ready()) return;
  pause();
  for (const id of ['start', 'play', 'step']) $(id).disabled = true;
  setStatus('Loading the chosen agent…');
  await Promise.all(wanted().map(ensurePolicy));
  // Chosen again meanwhile: the call for the newer choice enables the buttons when it is loaded.
  if (!ready()) return;
  $('start').disabled = false;
  enablePlay();
  setStatus('Ready: press Start.');
}

/// Play and Step drive agent A; a human plays with the keys or the on-screen buttons instead.
function enablePlay() {
  const human = state.controls.agents[0] === 'human';
  $('play').disabled = human;
  $('step').disabled = human;
  return human;
}

/// The page's default agent: the listed policy with spatial attention that validated best, and
/// of two such (the same policy stored as f32 and as int8) the int8 one: it downloads a quarter
/// of the bytes, and the evaluator scores it as native `eval` does.
function defaultAgent() {
  const attending = state.policies.filter((p) => p.attention);
  attending.sort((p, q) => (q.best_val_success ?? -1) - (p.best_val_success ?? -1) || q.int8 - p.int8);
  return attending[0]?.name ?? state.policies[0]?.name ?? 'random';
}

function fillSelect(sel, values, labels = values, keep = true) {
  const old = sel.value;
  sel.innerHTML = '';
  values.forEach((v, i) => sel.add(new Option(labels[i], v)));
  if (keep && values.includes(old)) sel.value = old;
}

/// Snapshots every control into state.controls. Registered on the document in the capture
/// phase, so it runs before any control's own listener; called after the page sets a value.
function readControls() {
  state.controls = {
    mode: document.querySelector('input[name=mode]:checked').value,
    split: $('split').value, episodeIndex: $('episode-index').value,
    room: $('room').value, scene: $('scene').value, target: $('target').value, seed: $('seed').value,
    agents: [$('agent-a').value, $('agent-b').value], sideBySide: $('side-by-side').checked,
    speed: Number($('speed').value),
    evaluation: { agent: $('eval-agent').value, split: $('eval-split').value, limit: $('eval-limit').value },
  };
}

/// The agent lists: the listed policies, then random, oracle and human (A only).
function fillAgentSelects() {
  const agents = [...state.policies.map((p) => p.name), 'random', 'oracle', 'human'];
  const label = (a) => {
    const p = state.policies.find((q) => q.name === a);
    return p ? `${a} (${(p.parameters / 1e6).toFixed(2)}M params, ${p.training_episodes} episodes)` : a;
  };
  const others = agents.filter((a) => a !== 'human');
  fillSelect($('agent-a'), agents, agents.map(label));
  fillSelect($('agent-b'), others, others.map(label));
  fillSelect($('eval-agent'), others, others.map(label));
  readControls();
}

function setupControls() {
  document.addEventListener('input', readControls, true);
  document.addEventListener('change', readControls, true);
  const cat = state.catalog;
  fillSelect($('room'), cat.rooms.map((r) => r.name), cat.rooms.map((r) => r.title));
  const roomChanged = () => {
    const room = cat.rooms.find((r) => r.name === state.controls.room);
    const scenes = [...room.scenes.test, ...room.scenes.val, ...room.scenes.train];
    fillSelect($('scene'), scenes, scenes.map((s) => `${s} (${splitOf(room, s)})`), false);
    sceneChanged();
  };
  // The room's targets, then the classes in the scene that are never a training target.
  const sceneChanged = () => {
    const room = cat.rooms.find((r) => r.name === $('room').value);
    const target = $('target');
    const old = target.value;
    fillSelect(target, room.targets, room.targets, false);
    const zeroShot = JSON.parse(state.nav.zeroShotTargets($('scene').value));
    if (zeroShot.length) {
      const group = document.createElement('optgroup');
      group.label = 'never a training target';
      for (const c of zeroShot) group.append(new Option(`${c} (never a training target)`, c));
      target.append(group);
    }
    if ([...target.options].some((o) => o.value === old)) target.value = old;
    readControls();
  };
  $('room').addEventListener('change', roomChanged);
  $('scene').addEventListener('change', () => guard(sceneChanged));
  readControls();
  roomChanged();
  fillAgentSelects();
  const first = defaultAgent();
  $('agent-a').value = first;
  // Side by side compares the default agent with another trained model: SAVN when shipped (the
  // paper's Fig. 4 compares ours with it), its int8 weights when shipped (the lighter download),
  // else with random.
  const firstModel = state.policies.find((p) => p.name === first)?.model;
  const others = state.policies.filter((p) => p.model !== firstModel);
  const lightest = (ps) => ps.find((p) => p.int8) ?? ps[0];
  const rival = (lightest(others.filter((p) => p.model === 'savn')) ?? lightest(others))?.name;
  $('agent-b').value = rival ?? 'random';
  $('eval-agent').value = first;
  readControls();
  $('speed').addEventListener('input', () => { $('speed-label').textContent = state.controls.speed; });
  $('side-by-side').addEventListener('change', () => { $('panel-b').hidden = !state.controls.sideBySide; });
  for (const id of ['agent-a', 'agent-b', 'side-by-side']) $(id).addEventListener('change', () => loadChosen());
  const describe = () => {
    const eps = state.episodes[state.controls.split];
    const i = Number(state.controls.episodeIndex);
    $('episode-index').max = eps.length - 1;
    const e = eps[i];
    const never = state.controls.split === 'zeroshot' ? ', never a training target' : '';
    $('episode-desc').textContent = e ? `${e.scene}: find ${e.target} (L = ${e.L}${never})` : `choose 0–${eps.length - 1}`;
  };
  $('split').addEventListener('change', describe);
  $('episode-index').addEventListener('input', describe);
  describe();
  $('start').addEventListener('click', () => guard(startEpisode));
  $('step').addEventListener('click', () => guard(() => { pause(); stepAll(); }));
  $('play').addEventListener('click', () => (state.playing ? pause() : guard(play)));
  document.addEventListener('keydown', onKey);
  for (const b of document.querySelectorAll('#pad button')) {
    b.addEventListener('click', () => humanAct(b.dataset.action));
  }
  $('eval-run').addEventListener('click', runEvaluator);
}

function splitOf(room, scene) {
  return room.scenes.test.includes(scene) ? 'test' : room.scenes.val.includes(scene) ? 'val' : 'train';
}

function guard(f) {
  try { f(); } catch (e) { showError(e.message ?? String(e)); pause(); }
}

function makePanel(el) {
  el.append($('panel-template').content.cloneNode(true));
  const panel = {
    el, run: null, agent: null, views: [], attention: 'p', theta0: false,
    view: el.querySelector('.view'), probs: el.querySelector('.probs'), beta: el.querySelector('.beta'),
    result: el.querySelector('.result'), name: el.querySelector('.agent-name'),
    range: el.querySelector('.range'), params: el.querySelector('.toggles.params'),
  };
  el.querySelectorAll('.toggles:not(.params) input').forEach((input) => {
    input.name = `att-${el.id}`;
    input.addEventListener('change', () => { panel.attention = input.value; drawPanel(panel); });
  });
  // An adaptive agent's attention with its adapted parameters θ_k or with θ_0 on the same state.
  panel.params.querySelectorAll('input').forEach((input) => {
    input.name = `params-${el.id}`;
    input.addEventListener('change', () => { panel.theta0 = input.value === 'theta0'; drawPanel(panel); });
  });
  return panel;
}

function activePanels() {
  return state.controls.sideBySide ? state.panels : state.panels.slice(0, 1);
}

/// The episode number or start seed typed in the boxes, checked before anything is closed.
function episodeChoice(mode) {
  const whole = (raw, max, what) => {
    const v = Number(raw);
    if (raw.trim() === '' || !Number.isInteger(v) || v < 0 || v > max) {
      throw new Error(`The ${what} must be a whole number from 0 to ${max}, not '${raw}'.`);
    }
    return v;
  };
  const c = state.controls;
  if (mode === 'fixed') {
    return whole(c.episodeIndex, state.episodes[c.split].length - 1, `${c.split} episode number`);
  }
  return whole(c.seed, 2 ** 32 - 1, 'start seed');
}

function startEpisode() {
  pause();
  const c = state.controls;
  const mode = c.mode;
  const choice = episodeChoice(mode);
  for (const p of state.panels) {
    if (p.run !== null) state.nav.close(p.run);
    p.run = null; p.views = [];
  }
  const agents = c.agents;
  activePanels().forEach((p, k) => {
    p.agent = agents[k];
    if (mode === 'fixed') {
      p.run = state.nav.startFixed(p.agent, c.split, choice);
    } else {
      p.run = state.nav.startCustom(p.agent, c.scene, c.target, undefined, undefined, undefined, choice);
    }
    p.views.push(JSON.parse(state.nav.view(p.run)));
    p.name.textContent = `${k === 0 ? 'A' : 'B'}: ${p.agent}`;
  });
  $('map-a-label').textContent = `A: ${agents[0]}`;
  $('map-b-label').textContent = c.sideBySide ? `B: ${agents[1]}` : 'B: —';
  const human = enablePlay();
  drawAll();
  setStatus(human ? 'Your turn: use the arrow keys, PageUp/PageDown and Enter.' : 'Ready: press Play or Step.');
  if (human) document.activeElement?.blur();
}

function stepPanel(p, action) {
  if (p.run === null || p.views.at(-1).done) return false;
  const t = performance.now();
  const v = JSON.parse(state.nav.step(p.run, action));
  const ms = performance.now() - t;
  state.stepTimes.push(ms);
  if (state.policies.some((q) => q.name === p.agent)) (v.encoded ? state.newViewStepTimes : state.seenViewStepTimes).push(ms);
  p.views.push(v);
  if (v.done && p.agent === 'human') {
    state.human.episodes += 1;
    state.human.successes += v.success ? 1 : 0;
    state.human.splSum += v.spl;
    const h = state.human;
    $('human-stats').textContent = `You: ${h.episodes} episode${h.episodes > 1 ? 's' : ''}, Success ${(100 * h.successes / h.episodes).toFixed(1)}%, SPL ${(100 * h.splSum / h.episodes).toFixed(1)}%.`;
  }
  return true;
}

function stepAll() {
  const t = performance.now();
  let moved = false;
  for (const p of activePanels()) if (p.agent !== 'human') moved = stepPanel(p) || moved;
  drawAll();
  // Whole page update per agent: policy step, view, overlay, charts and map.
  if (moved) state.updateTimes.push((performance.now() - t) / activePanels().length);
  if (!moved || activePanels().every((p) => p.views.at(-1)?.done)) {
    pause();
    setStatus('Episode over. Start another, or change the agents.');
  }
  return moved;
}

function play() {
  if (!state.panels[0].run) startEpisode();
  state.playing = true;
  $('play').textContent = 'Pause';
  const tick = () => {
    if (!state.playing) return;
    let ok = false;
    guard(() => { ok = stepAll(); });
    if (ok && state.playing) state.timer = setTimeout(tick, 1000 / state.controls.speed);
  };
  tick();
}

function pause() {
  state.playing = false;
  clearTimeout(state.timer);
  $('play').textContent = 'Play';
}

function onKey(e) {
  const action = KEYS[e.key];
  const a = state.panels[0];
  if (!action || a.agent !== 'human' || a.run === null) return;
  if (['INPUT', 'SELECT'].includes(document.activeElement?.tagName) && e.key !== 'Enter') return;
  e.preventDefault();
  humanAct(action);
}

/// One action of the human playing agent A, from a key or an on-screen button.
function humanAct(action) {
  const a = state.panels[0];
  if (a.agent !== 'human' || a.run === null) {
    setStatus('Choose human as agent A and press Start to play yourself.');
    return;
  }
  guard(() => {
    if (stepPanel(a, action)) {
      // Side by side, the other agent takes one step for each of the human's.
      const b = state.panels[1];
      if (state.controls.sideBySide && b.agent !== 'human') stepPanel(b);
      drawAll();
    }
    const v = a.views.at(-1);
    if (v.done) setStatus(v.success ? 'Found it! Press Start for another episode.' : 'Not this time. Press Start to try again.');
  });
}

// ---- drawing ----

function drawAll() {
  for (const p of activePanels()) drawPanel(p);
  drawMap();
}

function colourmap(t) {
  // A perceptual "inferno"-like ramp from transparent dark purple to bright yellow.
  const stops = [[0, 0, 4], [87, 16, 110], [188, 55, 84], [249, 142, 9], [252, 255, 164]];
  const x = Math.min(0.9999, Math.max(0, t)) * (stops.length - 1);
  const i = Math.floor(x), f = x - i;
  return stops[i].map((c, k) => Math.round(c + f * (stops[i + 1][k] - c)));
}

function drawPanel(p) {
  if (p.run === null) return;
  const ctx = p.view.getContext('2d');
  const frame = state.nav.frame(p.run, VIEW);
  ctx.putImageData(new ImageData(frame.data, frame.width, frame.height), 0, 0);
  // When the first frame showed, in ms since navigation (the browser test prints it).
  state.firstFrameMs ??= performance.now();
  const v = p.views.at(-1);
  const last = [...p.views].reverse().find((x) => x.maps);
  p.range.textContent = '';
  p.params.hidden = !p.views.some((x) => x.adaptation);
  // θ_0's maps exist once an inner step has made θ_k differ from θ_0; before that they are one.
  const theta0 = p.theta0 && !p.params.hidden;
  if (last && p.attention !== 'none') {
    // Min–max scaled so the map's structure shows even when it is close to uniform (1/49);
    // the range below says how peaked it really is.
    const maps = theta0 ? last.maps_theta0 ?? last.maps : last.maps;
    const cells = maps[p.attention];
    const max = Math.max(...cells), min = Math.min(...cells);
    const span = max - min > 1e-6 ? max - min : 1;
    const small = document.createElement('canvas');
    small.width = 7; small.height = 7;
    const sctx = small.getContext('2d');
    const img = sctx.createImageData(7, 7);
    cells.forEach((c, i) => {
      const t = (c - min) / span;
      const [r, g, b] = colourmap(t);
      img.data.set([r, g, b, Math.round(215 * t)], 4 * i);
    });
    sctx.putImageData(img, 0, 0);
    ctx.save();
    ctx.imageSmoothingEnabled = true;
    ctx.imageSmoothingQuality = 'high';
    ctx.drawImage(small, 0, 0, VIEW, VIEW);
    ctx.restore();
    const params = p.params.hidden ? '' : theta0 ? (last.maps_theta0 ? ' · θ_0' : ' · θ_0 (= θ_k: no inner step yet)') : ' · θ_k';
    p.range.textContent = `${p.attention} from ${min.toFixed(4)} to ${max.toFixed(4)} (uniform = ${(1 / 49).toFixed(4)}); step ${last.step}${params}`;
  } else if (p.agent !== 'human' && p.agent !== 'random' && p.agent !== 'oracle' && p.views.length > 1 && !last) {
    p.range.textContent = `${p.agent} has no spatial attention`;
  }
  drawDetections(ctx, v);
  drawProbs(p, v);
  drawBeta(p);
  const left = v.remaining == null ? '' : ` · ${v.remaining} optimal action${v.remaining === 1 ? '' : 's'} left`;
  const steps = `step ${v.step} / ${v.cap} · L = ${v.L}${left}`;
  const seen = (v.target_visible ? ' · target visible' : '') +
    (v.detections ? ` · ${v.detections.length} detection${v.detections.length === 1 ? '' : 's'}${v.detections.some((d) => d.target) ? ', the target among them' : ''}` : '');
  let out = `${steps}${seen}`;
  if (v.action) out += ` · last action ${v.action}${v.action_ok ? '' : ' (blocked)'}`;
  if (v.adaptation) {
    const a = v.adaptation;
    const loss = a.learned_loss == null ? '' : ` · L_φ ${a.learned_loss.toFixed(3)}`;
    out += `<br>adapting: ${a.inner_steps} inner step${a.inner_steps === 1 ? '' : 's'}${loss} · ‖θ_k − θ_0‖ ${a.adapted_norm.toExponential(2)}`;
  }
  if (v.done) {
    out += `<br><span class="${v.success ? 'ok' : 'fail'}">${v.success ? 'Success' : 'Failure'}</span> · P = ${v.step} · L = ${v.L} · SPL = ${(100 * v.spl).toFixed(1)}%`;
  }
  p.result.innerHTML = out;
}

// A detector-setting agent's detections in its view (what its next step reads): the target's
// box in green, the others white, each with its class and confidence.
function drawDetections(ctx, v) {
  for (const d of v.detections ?? []) {
    const [x1, y1, x2, y2] = d.bbox.map((t) => t * VIEW);
    ctx.save();
    ctx.strokeStyle = d.target ? '#2ecc40' : 'rgba(255, 255, 255, 0.85)';
    ctx.fillStyle = ctx.strokeStyle;
    ctx.lineWidth = d.target ? 3 : 1.5;
    ctx.strokeRect(x1, y1, x2 - x1, y2 - y1);
    ctx.font = '11px sans-serif';
    ctx.fillText(`${d.class} ${d.confidence.toFixed(2)}`, x1 + 2, Math.max(11, y1 - 3));
    ctx.restore();
  }
}

function drawProbs(p, v) {
  const ctx = p.probs.getContext('2d');
  const { width: w, height: h } = p.probs;
  ctx.clearRect(0, 0, w, h);
  const actions = state.catalog.actions;
  const probs = v.probs ?? null;
  const bw = w / actions.length;
  ctx.font = '11px system-ui';
  ctx.textAlign = 'center';
  actions.forEach((a, i) => {
    const q = probs ? probs[i] : 0;
    const bh = (h - 30) * q;
    ctx.fillStyle = v.action === a ? '#2458c8' : '#9db3e0';
    ctx.fillRect(i * bw + 6, h - 18 - bh, bw - 12, bh);
    ctx.fillStyle = '#1d1f23';
    ctx.fillText(ACTION_LABELS[a], i * bw + bw / 2, h - 5);
    if (probs) ctx.fillText(q.toFixed(2), i * bw + bw / 2, h - 22 - bh);
  });
  if (!probs) {
    ctx.fillStyle = '#5b6270';
    ctx.fillText(p.agent === 'human' ? 'you choose' : `${p.agent} has no action distribution`, w / 2, h / 2);
  }
}

function drawBeta(p) {
  const ctx = p.beta.getContext('2d');
  const { width: w, height: h } = p.beta;
  ctx.clearRect(0, 0, w, h);
  const shown = p.views.filter((v) => v.maps && v.maps.beta.some((b) => b !== 0));
  const rows = shown.map((v) => {
    const a = v.maps.beta.map(Math.abs);
    const s = a.reduce((x, y) => x + y, 0) || 1;
    return a.map((x) => x / s);
  });
  ctx.strokeStyle = '#d9dde3';
  ctx.strokeRect(24.5, 4.5, w - 30, h - 24);
  ctx.fillStyle = '#5b6270';
  ctx.font = '10px system-ui';
  ctx.fillText('1', 12, 12); ctx.fillText('0', 12, h - 20);
  if (!rows.length) {
    ctx.fillText(p.views.length > 1 ? 'no β for this agent' : 'β appears as the policy acts', 40, h / 2);
    return;
  }
  const n = Math.max(rows.length, 2);
  const x = (i) => 25 + (w - 31) * (i / (n - 1));
  const y = (q) => 4 + (h - 24) * (1 - q);
  for (let k = 0; k < 3; k++) {
    ctx.strokeStyle = BETA_COLOURS[k];
    ctx.lineWidth = 2;
    ctx.beginPath();
    rows.forEach((r, i) => (i ? ctx.lineTo(x(i), y(r[k])) : ctx.moveTo(x(i), y(r[k]))));
    if (rows.length === 1) ctx.lineTo(x(1), y(rows[0][k]));
    ctx.stroke();
    ctx.fillStyle = BETA_COLOURS[k];
    ctx.fillText(BETA_NAMES[k], 30 + k * 82, h - 6);
  }
  // An adaptive agent's inner steps (after steps 6, 12, 18, 24): dashed, labelled θ1…θ4.
  ctx.save();
  ctx.setLineDash([3, 3]);
  ctx.strokeStyle = '#5b6270';
  ctx.fillStyle = '#5b6270';
  ctx.lineWidth = 1;
  shown.forEach((v, i) => {
    if (!v.adaptation?.inner_step) return;
    ctx.beginPath();
    ctx.moveTo(x(i) + 0.5, 5);
    ctx.lineTo(x(i) + 0.5, h - 20);
    ctx.stroke();
    ctx.fillText(`θ${v.adaptation.inner_steps}`, Math.min(x(i) + 3, w - 16), 14);
  });
  ctx.restore();
}

function drawMap() {
  const [a, b] = state.panels;
  if (a.run === null) return;
  const other = state.controls.sideBySide && b.run !== null ? b.run : undefined;
  const im = state.nav.map(a.run, other, MAP_PX_PER_M);
  const c = $('map');
  c.width = im.width; c.height = im.height;
  c.getContext('2d').putImageData(new ImageData(im.data, im.width, im.height), 0, 0);
}

// ---- evaluator ----

// One worker per core (at most four; each holds its own copy of the weights), each playing a
// contiguous share of the episodes; their outcomes, joined in order, give the whole set's report.
const workers = [];
function runEvaluator() {
  const { agent, split, limit: rawLimit } = state.controls.evaluation;
  const limit = rawLimit ? Number(rawLimit) : undefined;
  const shares = Math.max(1, Math.min(4, navigator.hardwareConcurrency || 2));
  $('eval-run').disabled = true;
  $('eval-progress').hidden = false;
  $('eval-progress').value = 0;
  $('eval-status').textContent = `starting ${shares} worker${shares > 1 ? 's' : ''}…`;
  $('eval-table').innerHTML = '';
  while (workers.length < shares) workers.push(new Worker(new URL('./worker.js', import.meta.url), { type: 'module' }));
  const started = performance.now();
  const progress = Array.from({ length: shares }, () => ({ done: 0, total: 0 }));
  const outcomes = Array.from({ length: shares });
  let failed = false;
  const finish = (memory) => {
    const secs = (performance.now() - started) / 1000;
    const report = state.nav.reportOf(agent, split, limit, JSON.stringify(outcomes.flatMap((o) => JSON.parse(o))));
    $('eval-status').textContent = `done in ${secs.toFixed(1)} s (${shares} worker${shares > 1 ? 's' : ''})`;
    $('eval-table').innerHTML = reportTable(JSON.parse(report));
    $('eval-table').dataset.report = report;
    $('eval-table').dataset.seconds = secs.toFixed(1);
    $('eval-table').dataset.memory = memory;
    $('eval-table').dataset.workers = shares;
    $('eval-run').disabled = false;
  };
  workers.slice(0, shares).forEach((worker, share) => {
    worker.onmessage = ({ data }) => {
      if (failed) return;
      if (data.type === 'progress') {
        progress[share] = data;
        const loading = progress.some((p) => p.phase === 'loading');
        const done = progress.reduce((s, p) => s + (p.phase ? 0 : p.done), 0);
        const total = Math.min(limit ?? Infinity, state.episodes[split].length);
        $('eval-progress').value = total ? done / total : 0;
        const secs = (performance.now() - started) / 1000;
        $('eval-status').textContent = `${loading ? 'loading' : 'episodes'} ${done}/${total} · ${secs.toFixed(0)} s`;
      } else if (data.type === 'outcomes') {
        outcomes[share] = data.outcomes;
        if (outcomes.every((o) => o !== undefined)) {
          guard(() => finish(data.memory));
          $('eval-run').disabled = false;
        }
      } else if (data.type === 'error') {
        failed = true;
        $('eval-status').textContent = '';
        showError(`Evaluator: ${data.message}`);
        $('eval-run').disabled = false;
      }
    };
    worker.postMessage({ agent, split, limit, share, shares });
  });
}

function reportTable(r) {
  const fmt = (x) => x.toFixed(2);
  const row = (name, s) => `<tr><td>${name}</td><td>${s.episodes}</td><td>${fmt(s.spl)}</td><td>${fmt(s.success)}</td><td>${fmt(s.spl_l5)}</td><td>${fmt(s.success_l5)}</td><td>${s.episodes_l5}</td></tr>`;
  const rooms = Object.entries(r.by_room).map(([k, s]) => row(k, s)).join('');
  return `<table><caption>${r.agent} on ${r.split} (${r.episodes} episodes)</caption>
    <tr><th>scope</th><th>episodes</th><th>SPL</th><th>Success</th><th>SPL L≥5</th><th>Success L≥5</th><th>episodes L≥5</th></tr>
    ${row('all', r.overall)}${rooms}</table>`;
}

// ---- start ----

async function main() {
  try {
    state.wasm = await init();
  } catch (e) {
    setStatus('Could not start.');
    showError(`The WebAssembly module failed to load (${e.message}). Build it with scripts/demo.sh, which writes pkg/.`);
    return;
  }
  state.nav = new Navigator();
  setStatus('Loading the shipped weights…');
  await loadWeights();
  state.catalog = JSON.parse(state.nav.catalog());
  for (const split of ['test', 'val', 'zeroshot']) state.episodes[split] = JSON.parse(state.nav.episodes(split));
  state.panels = [makePanel($('panel-a')), makePanel($('panel-b'))];
  setupControls();
  const offered = state.policies.map((p) => p.name).join(', ') || 'no trained agents';
  $('start').disabled = false;
  document.body.dataset.ready = '1';
  // The default episode plays by itself, so the attention moves before the visitor does
  // anything; Pause (or any control) stops it.
  guard(() => { startEpisode(); play(); });
  const c = state.controls;
  setStatus(`Ready (${offered}): ${c.agents[0]} plays ${c.split} episode ${c.episodeIndex}. Pause, or choose another episode and press Start.`);
}

main();
