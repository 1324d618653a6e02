//! Running policies on episodes (inference): the frozen encoder's feature cache, the batched
//! lockstep runner used by validation, `eval` and the page's evaluator, and the one-episode
//! stepper behind the page's live view. Native and wasm run this same code, so they choose the
//! same actions.

use crate::adapt::{adapted_parameters, EpisodeDelta};
use crate::agents::episode_seed;
use crate::catalog::ObjectClass;
use crate::detect::{
    detection_row_width, detection_rows, detector_classes, target_indicator, view_detections,
    Detector,
};
use crate::encoder::{Encoder, FEATURE_DIM};
use crate::episodes::Episode;
use crate::metrics::Outcome;
use crate::model::{learned_loss_with_slopes, Adaptation, BatchDeltas, Dropout, LearnedLoss};
use crate::model::{Percept, Policy, Recurrent, CELLS};
use crate::observe::observation_chw;
use crate::render::Frame;
use crate::rng::Rng;
use crate::rules::{episode_step, step_cap, Action};
use crate::scene::SceneId;
use crate::tape::{Gradient, InputTape, WeightCopies};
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
    let batch = batch.max(1);
    let mut results: Vec<Option<(Outcome, Vec<Action>)>> = episodes.iter().map(|_| None).collect();
    let mut running: Vec<Running> = Vec::with_capacity(batch);
    // The recurrent state of `running`'s rows (None when the batch is empty).
    let mut recurrent: Option<Recurrent> = None;
    let mut next = 0;
    // Adapting, episodes join only at the batch's window boundaries (or when it is empty), so
    // that every episode's windows open and end at the same steps and their inner steps share
    // one tape (`AdaptivePlay`).
    let mut phase = 0usize;
    let mut play = AdaptivePlay::new(device);
    // The policy's weight copies for the windows' tapes, made once for the whole call.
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
            play.rows_joined();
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
        let worlds_now: Vec<Arc<World>> = running.iter().map(|r| r.world.clone()).collect();
        let reqs: Vec<(&Arc<World>, StateId)> = worlds_now
            .iter()
            .zip(&running)
            .map(|(w, r)| (w, r.state))
            .collect();
        let targets: Vec<ObjectClass> = running.iter().map(|r| episodes[r.index].target).collect();
        let out = match adapting {
            Some((adaptation, _)) => {
                let mut rows: Vec<(&mut Adapting, usize)> = running
                    .iter_mut()
                    .map(|r| (&mut r.adapting, r.actions.len()))
                    .collect();
                play.step(
                    policy,
                    cache,
                    &reqs,
                    &targets,
                    words,
                    state,
                    &mut rows,
                    adaptation,
                    &mut copies,
                    device,
                )
            }
            None => {
                let feats = cache.percept(&reqs, &targets, policy.config.detector, device);
                let word = word_batch(words, &targets, device);
                policy.step(feats, word, &state, None)
            }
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
        let next_state = match (adapting, &adapted) {
            // Episodes still running whose window is complete take their inner step.
            (Some((adaptation, loss)), Some(adapted)) => {
                let mut rows: Vec<&mut Adapting> =
                    running.iter_mut().map(|r| &mut r.adapting).collect();
                play.end_step(
                    loss,
                    adaptation,
                    adapted,
                    &mut rows,
                    &keep,
                    out.state,
                    &mut copies,
                    device,
                )
            }
            _ if keep.is_empty() => None,
            _ if keep.len() == b => Some(out.state),
            _ => Some(out.state.rows(&keep)),
        };
        let finished = b - keep.len();
        if finished > 0 {
            running.retain(|r| results[r.index].is_none());
            progress(finished);
        }
        recurrent = next_state;
    }
    results
        .into_iter()
        .map(|r| r.expect("every episode ran"))
        .collect()
}

/// An episode's test-time adaptation while it plays (docs/ADAPTIVE.md §5): θ_k − θ_0, and how
/// many steps of its open window it has played.
#[derive(Clone, Debug, Default)]
pub struct Adapting {
    pub delta: EpisodeDelta,
    window: Option<usize>,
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
        self.window == Some(adaptation.window)
    }
}

/// An adaptive policy's batch as it plays, between steps: the rows' θ_k in batch form, and the
/// windows being played on the tape.
///
/// While any row's window is open, the whole batch steps on the autodiff device through one
/// tape (one product for all its rows, adapting or not), and each step's [h_t, π_t] is kept; a
/// complete window's inner step then differentiates the steps that were played, instead of
/// replaying them (one W_ih product per adapting step fewer). The tape's step equals the plain
/// one to rounding (`adapt::tests::a_taped_adapted_step_equals_the_plain_step_to_rounding`),
/// the level at which a row's numbers already depend on its batch's size; the shipped agents'
/// reports on the 1000 test episodes are unchanged by it. Windows open and close together:
/// episodes join the batch only at window boundaries.
pub(crate) struct AdaptivePlay {
    ad: Device,
    /// The rows' θ_k − θ_0 for the steps' device; None when a join, an inner step or a change of
    /// device calls for a rebuild.
    deltas: Option<BatchDeltas>,
    taped: Option<TapedWindows>,
}

/// The open windows' steps, played on the tape.
struct TapedWindows {
    tape: InputTape,
    /// Each batch row's slot: its row when the windows opened.
    slots: Vec<usize>,
    width: usize,
    /// Each played step's slots and its rows' [h_t, π_t], L_φ's input.
    played: Vec<(Vec<usize>, Tensor<2>)>,
}

impl AdaptivePlay {
    /// For a policy on `device`.
    pub(crate) fn new(device: &Device) -> AdaptivePlay {
        AdaptivePlay {
            ad: autodiff_of(device),
            deltas: None,
            taped: None,
        }
    }

    /// Rows joined the batch (at a window boundary): the batch form of θ_k is rebuilt.
    pub(crate) fn rows_joined(&mut self) {
        self.deltas = None;
    }

    /// One step of the batch (`rows`: each row's adaptation and steps taken, in batch order;
    /// `reqs`, `targets`: its scene states and targets; `state`: its recurrent state, as the
    /// previous step left it), each row at its θ_k. Rows at a window boundary with inner steps
    /// left open their windows; with a window open, the step is taped, the tape reading the
    /// weight copies of `copies` (`policy`'s; they stay there too, shared, for other runs).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step(
        &mut self,
        policy: &Policy,
        cache: &mut FeatureCache,
        reqs: &[(&Arc<World>, StateId)],
        targets: &[ObjectClass],
        words: &WordVectors,
        state: Recurrent,
        rows: &mut [(&mut Adapting, usize)],
        adaptation: Adaptation,
        copies: &mut WeightCopies,
        device: &Device,
    ) -> crate::model::StepOutput {
        let mut opened = false;
        for (a, taken) in rows.iter_mut() {
            if a.opens(*taken, adaptation) {
                a.window = Some(0);
                opened = true;
            }
        }
        let mut state = state;
        if opened && self.taped.is_none() {
            self.taped = Some(TapedWindows {
                tape: InputTape::with_copies(copies.clone()),
                slots: (0..rows.len()).collect(),
                width: rows.len(),
                played: Vec::new(),
            });
            self.deltas = None;
            // The windows start from a constant state: L_φ's gradient stops at their start.
            state = Recurrent {
                h: state.h.inner().autodiff(),
                c: state.c.inner().autodiff(),
                prev_probs: state.prev_probs.inner().autodiff(),
            };
        }
        let on = if self.taped.is_some() {
            &self.ad
        } else {
            device
        };
        let feats = cache.percept(reqs, targets, policy.config.detector, on);
        let word = word_batch(words, targets, on);
        let out = if self.taped.is_none() && rows.iter().all(|(a, _)| a.delta.inner_steps == 0) {
            policy.step(feats, word, &state, None)
        } else {
            let deltas = self.deltas.get_or_insert_with(|| {
                let rows: Vec<&EpisodeDelta> = rows.iter().map(|(a, _)| &a.delta).collect();
                crate::adapt::batch_deltas(&rows, on)
            });
            match self.taped.as_mut() {
                Some(t) => {
                    t.tape.set_rows(&t.slots);
                    let out = policy.step_adapted(
                        feats,
                        word,
                        &state,
                        Dropout::Off,
                        Some(&mut t.tape),
                        deltas,
                    );
                    let probs = softmax(out.logits.clone(), 1);
                    t.played.push((
                        t.slots.clone(),
                        Tensor::cat(vec![out.state.h.clone(), probs], 1),
                    ));
                    out
                }
                None => policy.step_adapted(feats, word, &state, Dropout::Off, None, deltas),
            }
        };
        for (a, _) in rows.iter_mut() {
            if let Some(played) = &mut a.window {
                *played += 1;
            }
        }
        out
    }

    /// After a step of the batch (`rows` in batch order, `keep` the rows that go on, `state`
    /// the step's recurrent state): the kept rows whose window is complete take their inner
    /// step, and the state the next step starts from is returned (the kept rows', taped only
    /// while a window stays open; None when no row goes on).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn end_step(
        &mut self,
        loss: &LearnedLoss,
        adaptation: Adaptation,
        adapted: &HashMap<ParamId, Vec<usize>>,
        rows: &mut [&mut Adapting],
        keep: &[usize],
        state: Recurrent,
        copies: &mut WeightCopies,
        device: &Device,
    ) -> Option<Recurrent> {
        let due: Vec<usize> = keep
            .iter()
            .copied()
            .filter(|&r| rows[r].due(adaptation))
            .collect();
        if !due.is_empty() {
            let taped = self
                .taped
                .take()
                .expect("a complete window was played on the tape");
            let slots: Vec<usize> = due.iter().map(|&r| taped.slots[r]).collect();
            let (grads, losses) = taped.inner_gradients(loss, &slots, copies);
            for ((&r, &slot), l) in due.iter().zip(&slots).zip(losses) {
                let a = &mut *rows[r];
                a.delta
                    .take_inner_step(&grads, slot, adaptation.alpha, adapted);
                a.last_loss = Some(l);
                a.window = None;
            }
            self.deltas = None;
        }
        let b = rows.len();
        if let Some(t) = &mut self.taped {
            t.slots = keep.iter().map(|&r| t.slots[r]).collect();
        }
        // The windows still open are those of kept rows; with none, the tape is dropped.
        if self.taped.is_some() && !keep.iter().any(|&r| rows[r].window.is_some()) {
            let mut t = self.taped.take().expect("checked");
            *copies = t.tape.take_copies();
            self.deltas = None;
        }
        if keep.is_empty() {
            self.deltas = None;
            return None;
        }
        if keep.len() < b {
            let on = if self.taped.is_some() {
                &self.ad
            } else {
                device
            };
            self.deltas = self.deltas.take().map(|d| d.rows(keep, on));
        }
        let state = if keep.len() == b {
            state
        } else {
            state.rows(keep)
        };
        Some(if self.taped.is_some() {
            state
        } else {
            Recurrent {
                h: state.h.inner(),
                c: state.c.inner(),
                prev_probs: state.prev_probs.inner(),
            }
        })
    }
}

impl TapedWindows {
    /// ∇_θ L_φ of the windows of `slots` (each played every step since the windows opened), per
    /// slot as [`InputTape::episode_gradients`] gives them, and each window's L_φ; the tape's
    /// weight copies go back to `copies`.
    fn inner_gradients(
        mut self,
        loss: &LearnedLoss,
        slots: &[usize],
        copies: &mut WeightCopies,
    ) -> (HashMap<ParamId, Gradient>, Vec<f32>) {
        let steps: Vec<Tensor<3>> = self
            .played
            .iter()
            .map(|(step_slots, rows)| {
                let at: Vec<i64> = slots
                    .iter()
                    .map(|s| {
                        step_slots
                            .iter()
                            .position(|x| x == s)
                            .expect("a complete window played every step")
                            as i64
                    })
                    .collect();
                let at =
                    Tensor::<1, Int>::from_data(TensorData::new(at, [slots.len()]), &rows.device());
                rows.clone().select(0, at).unsqueeze_dim::<3>(1)
            })
            .collect();
        let (weights, biases) = loss.constant().tensors();
        let (per_window, _) =
            learned_loss_with_slopes(Tensor::cat(steps, 1), weights, biases, None);
        let losses = per_window
            .clone()
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 loss");
        let mut raw = per_window.sum().backward();
        *copies = self.tape.take_copies();
        let grads = self.tape.episode_gradients(&mut raw, self.width);
        (grads, losses)
    }
}

/// The autodiff device the inner steps run on.
pub(crate) fn autodiff_of(device: &Device) -> Device {
    if device.is_autodiff() {
        device.clone()
    } else {
        device.clone().autodiff()
    }
}
