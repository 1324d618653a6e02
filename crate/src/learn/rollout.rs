//! Running policies on episodes (inference): the frozen encoder's feature cache, the batched
//! lockstep runner used by validation, `eval` and the page's evaluator, and the one-episode
//! stepper behind the page's live view. Native and wasm run this same code, so they choose the
//! same actions.

use crate::adapt::{adapted_parameters, inner_gradients, EpisodeDelta, Window};
use crate::agents::episode_seed;
use crate::catalog::ObjectClass;
use crate::detect::{
    detection_row_width, detection_rows, detector_classes, target_indicator, view_detections,
    Detector,
};
use crate::encoder::{Encoder, FEATURE_DIM};
use crate::episodes::Episode;
use crate::metrics::Outcome;
use crate::model::{Adaptation, Dropout, LearnedLoss};
use crate::model::{Percept, Policy, Recurrent, CELLS, HIDDEN};
use crate::observe::observation_chw;
use crate::render::Frame;
use crate::rng::Rng;
use crate::rules::{episode_step, step_cap, Action};
use crate::scene::SceneId;
use crate::tape::WeightCopies;
use crate::words::WordVectors;
use crate::world::{StateId, World};
use burn::module::ParamId;
use burn::prelude::*;
use burn::tensor::activation::softmax;
use burn::tensor::TensorData;
#[cfg(not(target_arch = "wasm32"))]
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// A scene's per-state values (features, detector rows), filled on first use.
type PerState = Vec<Option<Box<[f32]>>>;

/// Frozen encoder features per (scene, state), computed on first use; in the detector setting
/// also each state's detector rows, per detector.
pub struct FeatureCache {
    encoder: Encoder,
    device: Device,
    by_scene: HashMap<SceneId, PerState>,
    detections: HashMap<(SceneId, Detector), PerState>,
    pub computed: usize,
}

impl FeatureCache {
    pub fn new(encoder: Encoder, device: Device) -> FeatureCache {
        FeatureCache {
            encoder,
            device,
            by_scene: HashMap::new(),
            detections: HashMap::new(),
            computed: 0,
        }
    }

    pub fn bytes(&self) -> usize {
        self.computed * CELLS * FEATURE_DIM * 4
    }

    /// Features [n, 49, d_v] of the given states, flattened; missing ones are rendered (in
    /// parallel) and encoded in one batch.
    pub fn gather(&mut self, reqs: &[(&Arc<World>, StateId)]) -> Vec<f32> {
        let mut missing: Vec<(Arc<World>, StateId)> = Vec::new();
        for (w, s) in reqs {
            let slot = self
                .by_scene
                .entry(w.scene.id)
                .or_insert_with(|| vec![None; w.state_count()]);
            if slot[*s as usize].is_none()
                && !missing
                    .iter()
                    .any(|(mw, ms)| mw.scene.id == w.scene.id && ms == s)
            {
                missing.push(((*w).clone(), *s));
            }
        }
        for chunk in missing.chunks(64) {
            let render = |frame: &mut Frame, (w, s): &(Arc<World>, StateId)| {
                observation_chw(&w.scene, w.pose(*s), frame)
            };
            #[cfg(not(target_arch = "wasm32"))]
            let frames: Vec<Vec<f32>> = chunk.par_iter().map_init(Frame::default, render).collect();
            #[cfg(target_arch = "wasm32")]
            let frames: Vec<Vec<f32>> = {
                let mut frame = Frame::default();
                chunk.iter().map(|r| render(&mut frame, r)).collect()
            };
            let flat: Vec<f32> = frames.concat();
            let feats = self.encoder.features_of(&flat, chunk.len(), &self.device);
            let per = CELLS * FEATURE_DIM;
            for (k, (w, s)) in chunk.iter().enumerate() {
                let slot = self.by_scene.get_mut(&w.scene.id).expect("slot made above");
                slot[*s as usize] = Some(feats[k * per..(k + 1) * per].to_vec().into_boxed_slice());
                self.computed += 1;
            }
        }
        let mut out = Vec::with_capacity(reqs.len() * CELLS * FEATURE_DIM);
        for (w, s) in reqs {
            out.extend_from_slice(
                self.by_scene[&w.scene.id][*s as usize]
                    .as_ref()
                    .expect("filled above"),
            );
        }
        out
    }
}

impl FeatureCache {
    /// What a policy sees in the given states, for episodes looking for `targets` (one per
    /// request): the cells [n, 49, d_v], and with a `detector` its rows [n, C, d_v + 6] (the
    /// state's [`detection_rows`] with the target's indicator appended to each class's row).
    pub fn percept(
        &mut self,
        reqs: &[(&Arc<World>, StateId)],
        targets: &[ObjectClass],
        detector: Option<Detector>,
        device: &Device,
    ) -> Percept {
        assert_eq!(reqs.len(), targets.len(), "one target per request");
        let n = reqs.len();
        let cells = tensor3(self.gather(reqs), [n, CELLS, FEATURE_DIM], device);
        let detections = detector.map(|d| {
            let rows = self.detector_rows(reqs, d);
            let classes = detector_classes();
            let (c, width) = (classes.len(), detection_row_width(FEATURE_DIM));
            let mut out = Vec::with_capacity(n * c * (width + 1));
            for (k, &target) in targets.iter().enumerate() {
                let indicator = target_indicator(&classes, target);
                for (j, flag) in indicator.into_iter().enumerate() {
                    out.extend_from_slice(&rows[(k * c + j) * width..][..width]);
                    out.push(flag);
                }
            }
            tensor3(out, [n, c, width + 1], device)
        });
        Percept { cells, detections }
    }

    /// States detected so far, over every detector.
    pub fn detected_states(&self) -> usize {
        self.detections
            .values()
            .map(|slot| slot.iter().filter(|r| r.is_some()).count())
            .sum()
    }

    /// The detector rows [n × C × (d_v + 5)] of the given states under `detector`, flattened;
    /// missing ones are detected (in parallel) from their rendered instance buffers and the
    /// encoder's cells, once per state and detector.
    pub fn detector_rows(
        &mut self,
        reqs: &[(&Arc<World>, StateId)],
        detector: Detector,
    ) -> Vec<f32> {
        let mut absent: Vec<(&Arc<World>, StateId)> = Vec::new();
        for &(w, s) in reqs {
            let known = self
                .detections
                .get(&(w.scene.id, detector))
                .is_some_and(|slot| slot[s as usize].is_some());
            let listed = absent
                .iter()
                .any(|(mw, ms)| mw.scene.id == w.scene.id && *ms == s);
            if !known && !listed {
                absent.push((w, s));
            }
        }
        // The missing states' cells in one gather (the encoder batches what it has not seen).
        let cells = self.gather(&absent);
        let missing: Vec<(Arc<World>, StateId, &[f32])> = absent
            .iter()
            .zip(cells.chunks(CELLS * FEATURE_DIM))
            .map(|(&(w, s), c)| (w.clone(), s, c))
            .collect();
        let classes = detector_classes();
        let detect = |frame: &mut Frame, (w, s, cells): &(Arc<World>, StateId, &[f32])| {
            let seen = view_detections(&w.scene, w.pose(*s), detector, frame);
            detection_rows(&seen, &classes, cells, FEATURE_DIM).into_boxed_slice()
        };
        #[cfg(not(target_arch = "wasm32"))]
        let rows: Vec<Box<[f32]>> = missing
            .par_iter()
            .map_init(Frame::default, detect)
            .collect();
        #[cfg(target_arch = "wasm32")]
        let rows: Vec<Box<[f32]>> = {
            let mut frame = Frame::default();
            missing.iter().map(|m| detect(&mut frame, m)).collect()
        };
        for ((w, s, _), r) in missing.iter().zip(rows) {
            let slot = self
                .detections
                .entry((w.scene.id, detector))
                .or_insert_with(|| vec![None; w.state_count()]);
            slot[*s as usize] = Some(r);
        }
        let mut out = Vec::new();
        for (w, s) in reqs {
            out.extend_from_slice(
                self.detections[&(w.scene.id, detector)][*s as usize]
                    .as_ref()
                    .expect("filled above"),
            );
        }
        out
    }
}

pub(crate) fn tensor3(v: Vec<f32>, shape: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

pub(crate) fn tensor2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

pub(crate) fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 tensor")
}

/// Samples an index from probabilities with one draw of the portable stream.
pub fn sample_action(probs: &[f32], rng: &mut Rng) -> usize {
    let u = rng.unit_f32();
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.len() - 1
}

/// Word vectors of the targets, [B, d_g].
pub(crate) fn word_batch(
    words: &WordVectors,
    targets: &[ObjectClass],
    device: &Device,
) -> Tensor<2> {
    let mut v = Vec::with_capacity(targets.len() * words.dim());
    for &t in targets {
        v.extend_from_slice(words.vector(t));
    }
    tensor2(v, [targets.len(), words.dim()], device)
}

/// Runs episodes with a policy in lockstep batches (inference, sampled actions from the portable
/// per-episode stream `episode_seed(seed, index)`), with the evaluation caps.
/// Returns each episode's outcome and actions, in the order of `episodes`.
///
/// Up to `batch` episodes run at once; when one ends, the next episode takes its place at the
/// following step (with a zero recurrent state), so a step always carries a full batch until
/// the set runs out. Why: with trained policies most episodes end early while a few run to the
/// 100/200-step caps, and in fixed chunks every step of such an episode held up a whole chunk.
/// Rows are independent (tested in `model.rs`), so the actions do not depend on the batching.
/// `progress(k)` is called with the number of episodes that finished at a step. `episodes[i]`
/// is episode `first + i` of its set, whose seed it takes: a share of a set plays each episode
/// exactly as the whole set does (the page's evaluator workers each play a share).
///
/// An adaptive policy adapts each episode as in training (docs/ADAPTIVE.md §5) unless `adapt`
/// is false: after every 6 of an episode's steps, while it runs, one inner step on the learned
/// loss, at most 4; each episode starts from θ_0.
#[allow(clippy::too_many_arguments)]
pub fn run_policy_episodes(
    policy: &Policy,
    adapt: bool,
    cache: &mut FeatureCache,
    words: &WordVectors,
    worlds: &HashMap<SceneId, Arc<World>>,
    episodes: &[Episode],
    first: usize,
    seed: u64,
    batch: usize,
    device: &Device,
    mut progress: impl FnMut(usize),
) -> Vec<(Outcome, Vec<Action>)> {
    /// An episode in the batch.
    struct Running {
        index: usize,
        world: Arc<World>,
        state: StateId,
        rng: Rng,
        cap: u32,
        actions: Vec<Action>,
        adapting: Adapting,
    }
    let adapting = policy.adaptation().filter(|_| adapt);
    let adapted = adapting.map(|_| adapted_parameters(policy));
    let ad = autodiff_of(device);
    let batch = batch.max(1);
    let mut results: Vec<Option<(Outcome, Vec<Action>)>> = episodes.iter().map(|_| None).collect();
    let mut running: Vec<Running> = Vec::with_capacity(batch);
    // The recurrent state of `running`'s rows (None when the batch is empty).
    let mut recurrent: Option<Recurrent> = None;
    let mut next = 0;
    // Adapting, episodes join only at the batch's window boundaries (or when it is empty), so
    // that every episode's windows end at the same steps and their inner steps share one
    // replay; the rows' Δ in batch form is rebuilt only when an inner step or a join changes
    // it (rows that finish are selected out).
    let mut phase = 0usize;
    let mut batch_deltas: Option<crate::model::BatchDeltas> = None;
    // The policy's weight copies for the inner steps' tapes, made once for the whole call.
    let mut copies = WeightCopies::default();
    loop {
        if running.is_empty() {
            phase = 0;
        }
        let joins = adapting.is_none_or(|(a, _)| phase.is_multiple_of(a.window));
        let fresh = if joins {
            (batch - running.len()).min(episodes.len() - next)
        } else {
            0
        };
        if fresh > 0 {
            batch_deltas = None;
        }
        phase += 1;
        for (index, e) in episodes.iter().enumerate().skip(next).take(fresh) {
            let world = worlds[&e.scene].clone();
            let state = world.state(e.start).expect("start is a state");
            running.push(Running {
                index,
                world,
                state,
                rng: Rng::new(episode_seed(seed, first + index)),
                cap: step_cap(e.scene.room, false),
                actions: Vec::new(),
                adapting: Adapting::default(),
            });
        }
        next += fresh;
        if running.is_empty() {
            break;
        }
        let state = match recurrent.take() {
            Some(r) if fresh > 0 => r.with_fresh_rows(fresh),
            Some(r) => r,
            None => Recurrent::zeros(running.len(), device),
        };
        let b = running.len();
        let reqs: Vec<(&Arc<World>, StateId)> =
            running.iter().map(|r| (&r.world, r.state)).collect();
        let states_now: Vec<StateId> = running.iter().map(|r| r.state).collect();
        let targets: Vec<ObjectClass> = running.iter().map(|r| episodes[r.index].target).collect();
        let feats = cache.percept(&reqs, &targets, policy.config.detector, device);
        let word = word_batch(words, &targets, device);
        let out = match adapting {
            Some((adaptation, _)) => {
                let mut rows: Vec<(&mut Adapting, usize)> = running
                    .iter_mut()
                    .map(|r| (&mut r.adapting, r.actions.len()))
                    .collect();
                let row_words: Vec<&[f32]> = targets.iter().map(|&t| words.vector(t)).collect();
                begin_adapted_step(&mut rows, &states_now, &state, &row_words, adaptation);
                if running.iter().all(|r| r.adapting.delta.inner_steps == 0) {
                    policy.step(feats, word, &state, None)
                } else {
                    let deltas = batch_deltas.get_or_insert_with(|| {
                        let rows: Vec<&EpisodeDelta> =
                            running.iter().map(|r| &r.adapting.delta).collect();
                        crate::adapt::batch_deltas(&rows, device)
                    });
                    policy.step_adapted(feats, word, &state, Dropout::Off, None, deltas)
                }
            }
            None => policy.step(feats, word, &state, None),
        };
        let probs = to_vec(softmax(out.logits, 1));
        let mut keep = Vec::with_capacity(b);
        for (row, r) in running.iter_mut().enumerate() {
            let a = Action::ALL[sample_action(
                &probs[row * Action::COUNT..(row + 1) * Action::COUNT],
                &mut r.rng,
            )];
            r.actions.push(a);
            let taken = r.actions.len() as u32;
            let target = episodes[r.index].target;
            let world = &r.world;
            let (next, end) = episode_step(
                r.state,
                a,
                taken,
                r.cap,
                |&s| world.sees(s, target),
                |s, a| world.move_state(s, a),
            );
            r.state = next;
            match end.ended().then(|| end.success()) {
                Some(success) => {
                    let e = &episodes[r.index];
                    let outcome = Outcome {
                        scene: e.scene,
                        optimal: e.optimal,
                        taken,
                        success,
                    };
                    results[r.index] = Some((outcome, std::mem::take(&mut r.actions)));
                }
                None => keep.push(row),
            }
        }
        if let (Some((adaptation, loss)), Some(adapted)) = (adapting, &adapted) {
            // Episodes still running whose window is complete take their inner step.
            let due: Vec<(&Arc<World>, &mut Adapting)> = running
                .iter_mut()
                .enumerate()
                .filter(|(row, r)| keep.contains(row) && r.adapting.due(adaptation))
                .map(|(_, r)| (&r.world, &mut r.adapting))
                .collect();
            if !due.is_empty() {
                batch_deltas = None;
            }
            take_inner_steps(
                policy,
                loss,
                adaptation,
                adapted,
                cache,
                due,
                &ad,
                &mut copies,
            );
        }
        let finished = b - keep.len();
        if finished > 0 {
            running.retain(|r| results[r.index].is_none());
            progress(finished);
        }
        if keep.len() < b {
            batch_deltas = batch_deltas.map(|d| d.rows(&keep, device));
        }
        recurrent = match keep.len() {
            0 => None,
            k if k == b => Some(out.state),
            _ => Some(out.state.rows(&keep)),
        };
    }
    results
        .into_iter()
        .map(|r| r.expect("every episode ran"))
        .collect()
}

/// An episode's test-time adaptation while it plays (docs/ADAPTIVE.md §5): θ_k − θ_0, and the
/// window being played (the state it started from and the states of its steps so far).
#[derive(Clone, Debug, Default)]
pub struct Adapting {
    pub delta: EpisodeDelta,
    window: Option<(Window, Vec<StateId>)>,
    /// L_φ of the window of the last inner step.
    pub last_loss: Option<f32>,
}

impl Adapting {
    /// An episode at a window boundary (`taken` steps so far, a multiple of the window) with
    /// inner steps left opens a window.
    fn opens(&self, taken: usize, adaptation: Adaptation) -> bool {
        self.window.is_none()
            && taken.is_multiple_of(adaptation.window)
            && self.delta.inner_steps < adaptation.steps
    }

    /// The window is complete: the inner step is due if the episode goes on.
    pub fn due(&self, adaptation: Adaptation) -> bool {
        self.window
            .as_ref()
            .is_some_and(|(_, states)| states.len() == adaptation.window)
    }
}

/// Before a step of adapting episodes (`rows`: each with its steps taken so far, in batch
/// order; `states` their scene states; `state` the batch's recurrent state): rows at a window
/// boundary open a window from their recurrent state (one read of the batch when any does),
/// and every open window records this step's state.
pub(crate) fn begin_adapted_step(
    rows: &mut [(&mut Adapting, usize)],
    states: &[StateId],
    state: &Recurrent,
    words: &[&[f32]],
    adaptation: Adaptation,
) {
    if rows.iter().any(|(a, taken)| a.opens(*taken, adaptation)) {
        let (h, c, p) = (
            to_vec(state.h.clone()),
            to_vec(state.c.clone()),
            to_vec(state.prev_probs.clone()),
        );
        let (n, k) = (HIDDEN, Action::COUNT);
        for (row, (a, taken)) in rows.iter_mut().enumerate() {
            if a.opens(*taken, adaptation) {
                let window = Window {
                    h: h[row * n..(row + 1) * n].to_vec(),
                    c: c[row * n..(row + 1) * n].to_vec(),
                    prev_probs: p[row * k..(row + 1) * k].to_vec(),
                    features: Vec::new(),
                    word: words[row].to_vec(),
                };
                a.window = Some((window, Vec::with_capacity(adaptation.window)));
            }
        }
    }
    for ((a, _), &s) in rows.iter_mut().zip(states) {
        if let Some((_, steps)) = &mut a.window {
            steps.push(s);
        }
    }
}

/// One step of the batch at each row's own θ_k (θ_0 while no row has adapted).
pub(crate) fn adapted_step(
    policy: &Policy,
    features: Percept,
    words: Tensor<2>,
    state: &Recurrent,
    rows: &[&Adapting],
    device: &Device,
) -> crate::model::StepOutput {
    if rows.iter().all(|a| a.delta.inner_steps == 0) {
        return policy.step(features, words, state, None);
    }
    let deltas: Vec<&EpisodeDelta> = rows.iter().map(|a| &a.delta).collect();
    let batch = crate::adapt::batch_deltas(&deltas, device);
    policy.step_adapted(features, words, state, Dropout::Off, None, &batch)
}

/// The inner steps of the episodes `due` (each with its world; windows complete, episodes
/// going on), in one replay on the autodiff device `ad`, its tape reading `policy`'s weight
/// copies from `copies`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn take_inner_steps(
    policy: &Policy,
    loss: &LearnedLoss,
    adaptation: Adaptation,
    adapted: &HashMap<ParamId, Vec<usize>>,
    cache: &mut FeatureCache,
    mut due: Vec<(&Arc<World>, &mut Adapting)>,
    ad: &Device,
    copies: &mut WeightCopies,
) {
    if due.is_empty() {
        return;
    }
    let windows: Vec<Window> = due
        .iter_mut()
        .map(|(world, a)| {
            let (mut w, states) = a.window.take().expect("a due episode has a window");
            let reqs: Vec<(&Arc<World>, StateId)> = states.iter().map(|&s| (*world, s)).collect();
            let per = CELLS * FEATURE_DIM;
            w.features = cache
                .gather(&reqs)
                .chunks(per)
                .map(<[f32]>::to_vec)
                .collect();
            w
        })
        .collect();
    let deltas: Vec<&EpisodeDelta> = due.iter().map(|(_, a)| &a.delta).collect();
    let inner = inner_gradients(
        policy,
        loss,
        &windows,
        &deltas,
        Dropout::Off,
        None,
        ad,
        copies,
    );
    for (e, ((_, a), l)) in due.iter_mut().zip(inner.losses).enumerate() {
        a.delta
            .take_inner_step(&inner.grads, e, adaptation.alpha, adapted);
        a.last_loss = Some(l);
    }
}

/// The autodiff device the inner steps' replays run on.
pub(crate) fn autodiff_of(device: &Device) -> Device {
    if device.is_autodiff() {
        device.clone()
    } else {
        device.clone().autodiff()
    }
}
