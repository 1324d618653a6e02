//! Running policies on episodes (inference): the frozen encoder's feature cache, the batched
//! lockstep runner used by validation, `eval` and the page's evaluator, and the one-episode
//! stepper behind the page's live view. Native and wasm run this same code, so they choose the
//! same actions.

use crate::agents::episode_seed;
use crate::catalog::ObjectClass;
use crate::encoder::{Encoder, FEATURE_DIM};
use crate::episodes::Episode;
use crate::metrics::Outcome;
use crate::model::{Policy, Recurrent, CELLS};
use crate::observe::observation_chw;
use crate::render::Frame;
use crate::rng::Rng;
use crate::rules::{is_success, step_cap, Action};
use crate::scene::SceneId;
use crate::words::WordVectors;
use crate::world::{StateId, World, MOVES};
use burn::prelude::*;
use burn::tensor::activation::softmax;
use burn::tensor::TensorData;
#[cfg(not(target_arch = "wasm32"))]
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// Frozen encoder features per (scene, state), computed on first use.
pub struct FeatureCache {
    encoder: Encoder,
    device: Device,
    by_scene: HashMap<SceneId, Vec<Option<Box<[f32]>>>>,
    pub computed: usize,
}

impl FeatureCache {
    pub fn new(encoder: Encoder, device: Device) -> FeatureCache {
        FeatureCache {
            encoder,
            device,
            by_scene: HashMap::new(),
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
/// Returns each episode's outcome and actions.
#[allow(clippy::too_many_arguments)]
pub fn run_policy_episodes(
    policy: &Policy,
    cache: &mut FeatureCache,
    words: &WordVectors,
    worlds: &HashMap<SceneId, Arc<World>>,
    episodes: &[Episode],
    seed: u64,
    batch: usize,
    device: &Device,
    mut progress: impl FnMut(usize),
) -> Vec<(Outcome, Vec<Action>)> {
    let mut results = Vec::with_capacity(episodes.len());
    for (chunk_index, chunk) in episodes.chunks(batch).enumerate() {
        let n = chunk.len();
        let ws: Vec<&Arc<World>> = chunk.iter().map(|e| &worlds[&e.scene]).collect();
        let targets: Vec<ObjectClass> = chunk.iter().map(|e| e.target).collect();
        let word = word_batch(words, &targets, device);
        let mut states: Vec<StateId> = chunk
            .iter()
            .zip(&ws)
            .map(|(e, w)| w.state(e.start).expect("start is a state"))
            .collect();
        let mut rngs: Vec<Rng> = (0..n)
            .map(|k| Rng::new(episode_seed(seed, chunk_index * batch + k)))
            .collect();
        let caps: Vec<u32> = chunk
            .iter()
            .map(|e| step_cap(e.scene.room, false))
            .collect();
        let mut actions: Vec<Vec<Action>> = vec![Vec::new(); n];
        let mut done: Vec<Option<bool>> = vec![None; n];
        let mut recurrent = Recurrent::zeros(n, device);
        while done.iter().any(|d| d.is_none()) {
            let reqs: Vec<(&Arc<World>, StateId)> =
                ws.iter().zip(&states).map(|(w, &s)| (*w, s)).collect();
            let feats = tensor3(cache.gather(&reqs), [n, CELLS, FEATURE_DIM], device);
            let out = policy.step(feats, word.clone(), &recurrent, None);
            let probs = to_vec(softmax(out.logits, 1));
            for e in 0..n {
                if done[e].is_some() {
                    continue;
                }
                let a = Action::ALL[sample_action(
                    &probs[e * Action::COUNT..(e + 1) * Action::COUNT],
                    &mut rngs[e],
                )];
                actions[e].push(a);
                let taken = actions[e].len() as u32;
                if a == Action::Done {
                    done[e] = Some(is_success(
                        a,
                        ws[e].sees(states[e], targets[e]),
                        taken,
                        caps[e],
                    ));
                } else {
                    let k = MOVES.iter().position(|&m| m == a).expect("movement action");
                    states[e] = ws[e].successor(states[e], k);
                    if taken >= caps[e] {
                        done[e] = Some(false);
                    }
                }
            }
            recurrent = out.state;
        }
        for e in 0..n {
            let outcome = Outcome {
                scene: chunk[e].scene,
                optimal: chunk[e].optimal,
                taken: actions[e].len() as u32,
                success: done[e] == Some(true),
            };
            results.push((outcome, std::mem::take(&mut actions[e])));
        }
        progress(n);
    }
    results
}
