//! A2C training (SPEC §5) on cached encoder features. Native only.

use crate::amsgrad::{Amsgrad, Gradient};
use crate::catalog::ObjectClass;
use crate::encoder::FEATURE_DIM;
use crate::episodes::{Episode, TrainingSampler};
use crate::model::{Detector, Percept, Policy, Recurrent, CELLS};
use crate::returns::{returns_and_advantages, GAMMA, TAU};
use crate::rng::Rng;
use crate::rollout::{sample_action, tensor2, tensor3, to_vec, word_batch, FeatureCache};
use crate::rules::{episode_step, reward, step_cap, Action, StepEnd};
use crate::tape::InputTape;
use crate::words::WordVectors;
use crate::world::{StateId, World};
use burn::module::ParamId;
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};
use burn::tensor::TensorData;
use std::collections::HashMap;
use std::sync::Arc;

/// The policy's inputs for the episodes `envs` (batch rows in that order): the percept of
/// their current states (the features [B, 49, d_v], and `detector`'s rows in the detector
/// setting) and their targets' word vectors [B, d_g].
fn observe(
    cache: &mut FeatureCache,
    words: &WordVectors,
    tasks: &[(Arc<World>, Episode)],
    states: &[StateId],
    envs: &[usize],
    detector: Option<Detector>,
    device: &Device,
) -> (Percept, Tensor<2>) {
    let reqs: Vec<(&Arc<World>, StateId)> =
        envs.iter().map(|&e| (&tasks[e].0, states[e])).collect();
    let targets: Vec<ObjectClass> = envs.iter().map(|&e| tasks[e].1.target).collect();
    (
        cache.percept(&reqs, &targets, detector, device),
        word_batch(words, &targets, device),
    )
}

/// The training curriculum on the optimal length L: the largest L drawn after `episodes` of a
/// run whose curriculum lasts `until` episodes — 2 at the start, rising linearly to the training
/// cap of 30 at `until`, and no cap after (SAVN's uniform draw). `until = 0` is no curriculum.
/// Why: SAVN's uniform draw gives a starting policy ~3% Success, and with a budget ~60× smaller
/// than the paper's that signal was too rare for either model to learn from (docs/TRAINING.md).
pub fn curriculum_max_optimal(episodes: u64, until: u64) -> Option<u32> {
    const FIRST: u64 = 2;
    const LAST: u64 = 30;
    (episodes < until).then(|| (FIRST + (LAST - FIRST) * episodes / until) as u32)
}

/// Statistics of one A2C update.
#[derive(Clone, Debug, Default)]
pub struct UpdateStats {
    pub episodes: usize,
    pub steps: usize,
    pub successes: usize,
    pub loss: f32,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
}

/// SAVN's A2C loss of each step (SPEC §5), elementwise: the policy term
/// −log π(a)·A − 0.01·H(π) and the value term ½(R − V)² (weighted by `VALUE_LOSS_COEF` in the
/// loss), from the chosen actions' log-probabilities, the entropies, the advantages, the returns
/// and the values.
pub fn savn_loss_terms(
    logp_a: Tensor<1>,
    entropy: Tensor<1>,
    advantages: Tensor<1>,
    returns: Tensor<1>,
    values: Tensor<1>,
) -> (Tensor<1>, Tensor<1>) {
    let policy = -(logp_a * advantages) - entropy * ENTROPY_COEF;
    let value = (returns - values).powf_scalar(2.0) * 0.5;
    (policy, value)
}

/// One round of A2C: `n_envs` training episodes (capped at 30 steps) run in lockstep through the
/// autodiff policy from the same parameters. Returns the SAVN loss summed over the episodes
/// (each episode's own loss is its term), the tape that turns it into gradients — averaged
/// ([`mean_gradients`]) or per episode ([`episode_gradients`]) — and the statistics.
///
/// Each step runs the policy on the episodes still going only: an episode that has chosen Done
/// leaves the batch (its recurrent rows are dropped), so an update costs its live env steps,
/// not 12 × its longest episode (early in training episodes average 5–6 steps while the longest
/// of 12 runs 20–30). BPTT still runs through each whole episode (SPEC §5).
pub fn a2c_loss(
    policy: &Policy,
    cache: &mut FeatureCache,
    sampler: &mut TrainingSampler,
    words: &WordVectors,
    rng: &mut Rng,
    n_envs: usize,
    device: &Device,
) -> (Tensor<1>, InputTape, UpdateStats) {
    let mut tape = InputTape::default();
    let tasks: Vec<(Arc<World>, Episode)> = (0..n_envs).map(|_| sampler.sample()).collect();
    let targets: Vec<ObjectClass> = tasks.iter().map(|(_, e)| e.target).collect();
    let mut states: Vec<StateId> = tasks
        .iter()
        .map(|(w, e)| w.state(e.start).expect("start is a state"))
        .collect();
    let mut success = vec![false; n_envs];
    let mut terminal = vec![false; n_envs];
    let cap = step_cap(tasks[0].0.scene.id.room, true) as usize;
    // The episodes in the batch at this step, in batch-row order.
    let mut live: Vec<usize> = (0..n_envs).collect();
    let mut recurrent = Recurrent::zeros(n_envs, device);
    // The episodes cut by the cap, and their recurrent state after the last step.
    let mut capped: Option<(Vec<usize>, Recurrent)> = None;
    let mut log_probs: Vec<Tensor<1>> = Vec::new();
    let mut entropies: Vec<Tensor<1>> = Vec::new();
    let mut values: Vec<Tensor<1>> = Vec::new();
    // (episode, step) of each entry of the concatenated per-step vectors.
    let mut order: Vec<(usize, usize)> = Vec::new();
    let mut rewards: Vec<Vec<f32>> = vec![Vec::new(); n_envs];
    let mut value_data: Vec<Vec<f32>> = vec![Vec::new(); n_envs];
    for t in 0..cap {
        if live.is_empty() {
            break;
        }
        let b = live.len();
        let detector = policy.config.detector;
        let (feats, word) = observe(cache, words, &tasks, &states, &live, detector, device);
        tape.set_rows(&live);
        let out = policy.step_taped(feats, word, &recurrent, Some(rng), Some(&mut tape));
        let logp = log_softmax(out.logits.clone(), 1);
        let probs = softmax(out.logits, 1);
        let entropy = -(probs.clone() * logp.clone()).sum_dim(1).reshape([b]);
        let probs_v = to_vec(probs);
        let value_v = to_vec(out.value.clone());
        let mut chosen = vec![0i64; b];
        let mut continuing = Vec::with_capacity(b);
        for (row, &e) in live.iter().enumerate() {
            order.push((e, t));
            let a = sample_action(
                &probs_v[row * Action::COUNT..(row + 1) * Action::COUNT],
                rng,
            );
            chosen[row] = a as i64;
            let action = Action::ALL[a];
            let w = &tasks[e].0;
            let (next, end) = episode_step(
                states[e],
                action,
                t as u32 + 1,
                cap as u32,
                |&s| w.sees(s, targets[e]),
                |s, a| w.move_state(s, a),
            );
            states[e] = next;
            // A capped episode stays in `continuing`: the value of its last state bootstraps
            // its return (below, at t + 1 == cap).
            match end {
                StepEnd::Done { success: s } => {
                    terminal[e] = true;
                    success[e] = s;
                }
                StepEnd::Continues | StepEnd::Capped => continuing.push(row),
            }
            rewards[e].push(reward(end.success()));
            value_data[e].push(value_v[row]);
        }
        let idx = Tensor::<2, Int>::from_data(TensorData::new(chosen, [b, 1]), device);
        log_probs.push(logp.gather(1, idx).reshape([b]));
        entropies.push(entropy);
        values.push(out.value.reshape([b]));
        let next = if continuing.len() == b {
            out.state
        } else {
            out.state.rows(&continuing)
        };
        let next_live: Vec<usize> = continuing.iter().map(|&row| live[row]).collect();
        if t + 1 == cap {
            capped = Some((next_live, next));
            break;
        }
        live = next_live;
        recurrent = next;
    }
    // Bootstrap episodes cut by the cap with the critic's value of their last state (SAVN).
    let mut bootstrap = vec![0.0f32; n_envs];
    if let Some((envs, state)) = capped.filter(|(envs, _)| !envs.is_empty()) {
        let detector = policy.config.detector;
        let (feats, word) = observe(cache, words, &tasks, &states, &envs, detector, device);
        let v = to_vec(policy.step(feats, word, &state, None).value);
        for (&e, v) in envs.iter().zip(v) {
            bootstrap[e] = v;
        }
    }
    let per_episode: Vec<(Vec<f32>, Vec<f32>)> = (0..n_envs)
        .map(|e| returns_and_advantages(&rewards[e], &value_data[e], bootstrap[e], GAMMA, TAU))
        .collect();
    let steps = order.len();
    let ret: Vec<f32> = order.iter().map(|&(e, t)| per_episode[e].0[t]).collect();
    let adv: Vec<f32> = order.iter().map(|&(e, t)| per_episode[e].1[t]).collect();
    let ret_t = Tensor::<1>::from_data(TensorData::new(ret, [steps]), device);
    let adv_t = Tensor::<1>::from_data(TensorData::new(adv, [steps]), device);
    let logp_t = Tensor::cat(log_probs, 0);
    let ent_t = Tensor::cat(entropies, 0);
    let val_t = Tensor::cat(values, 0);
    let n = n_envs as f32;
    let (policy_terms, value_terms) = savn_loss_terms(logp_t, ent_t.clone(), adv_t, ret_t, val_t);
    let policy_loss = policy_terms.sum();
    let value_loss = value_terms.sum();
    let loss = policy_loss.clone() + value_loss.clone() * VALUE_LOSS_COEF;
    // The statistics are per episode (the mean update's loss).
    let stats = UpdateStats {
        episodes: n_envs,
        steps,
        successes: success.iter().filter(|&&s| s).count(),
        loss: to_vec(loss.clone())[0] / n,
        policy_loss: to_vec(policy_loss)[0] / n,
        value_loss: to_vec(value_loss)[0] / n,
        entropy: to_vec(ent_t.sum())[0] / steps.max(1) as f32,
    };
    (loss, tape, stats)
}

/// The compute of one A2C update of `n_envs` × `steps` without the environment: random features
/// through `policy.step` with BPTT, the SAVN loss on random rewards, backward. For benchmarks:
/// it measures exactly the model's cost of a full-length update.
pub fn synthetic_loss(
    policy: &Policy,
    n_envs: usize,
    steps: usize,
    word_dim: usize,
    rng: &mut Rng,
    device: &Device,
) -> (Tensor<1>, InputTape) {
    let mut tape = InputTape::default();
    let word = tensor2(
        (0..n_envs * word_dim)
            .map(|_| rng.range(-0.1, 0.1))
            .collect(),
        [n_envs, word_dim],
        device,
    );
    let mut recurrent = Recurrent::zeros(n_envs, device);
    let mut terms = Vec::new();
    for _ in 0..steps {
        let feats = tensor3(
            (0..n_envs * CELLS * FEATURE_DIM)
                .map(|_| rng.unit_f32())
                .collect(),
            [n_envs, CELLS, FEATURE_DIM],
            device,
        );
        let out = policy.step_taped(feats, word.clone(), &recurrent, Some(rng), Some(&mut tape));
        let logp = log_softmax(out.logits.clone(), 1);
        let probs = to_vec(softmax(out.logits, 1));
        let chosen: Vec<i64> = (0..n_envs)
            .map(|e| sample_action(&probs[e * Action::COUNT..(e + 1) * Action::COUNT], rng) as i64)
            .collect();
        let idx = Tensor::<2, Int>::from_data(TensorData::new(chosen, [n_envs, 1]), device);
        let adv = tensor2(
            (0..n_envs).map(|_| rng.range(-1.0, 1.0)).collect(),
            [n_envs, 1],
            device,
        );
        terms.push((-(logp.gather(1, idx) * adv)).sum() + out.value.powf_scalar(2.0).sum() * 0.25);
        recurrent = out.state;
    }
    let mut total = terms.pop().expect("at least one step");
    for t in terms {
        total = total + t;
    }
    (total / n_envs as f32, tape)
}

/// SAVN's gradient-norm bound.
pub const MAX_GRAD_NORM: f32 = 100.0;

/// SAVN's entropy bonus β_H in the policy loss −log π · A − β_H · H.
pub const ENTROPY_COEF: f32 = 0.01;

/// SAVN's weight of the value loss ½ (R − V)² in the total loss.
pub const VALUE_LOSS_COEF: f32 = 0.5;

/// How a round's episodes update the parameters (`train --update`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateRule {
    /// The paper's runner (SAVN's `train_episode` rounds): each episode's own gradient at the
    /// round's parameters, clipped alone, then one AMSGrad step per episode in sequence.
    Rounds,
    /// One AMSGrad step on the episodes' mean gradient, clipped once.
    Mean,
}

impl UpdateRule {
    pub fn parse(s: &str) -> Result<UpdateRule, String> {
        match s.trim() {
            "rounds" => Ok(UpdateRule::Rounds),
            "mean" => Ok(UpdateRule::Mean),
            other => Err(format!(
                "unknown update '{other}' (expected rounds or mean)"
            )),
        }
    }
}

/// A round's gradients: per parameter id, the steps to take.
pub type RoundGradients = HashMap<ParamId, Gradient>;

/// Scales each step's gradients so that its global norm (over every parameter) is at most
/// `MAX_GRAD_NORM`, as PyTorch's `clip_grad_norm_` (SAVN clips at 100; burn's built-in clipping
/// works per tensor, a different rule). Returns each step's norm before clipping.
pub fn clip_each_step(grads: &mut RoundGradients, steps: usize) -> Vec<f32> {
    let mut squares = vec![0.0f64; steps];
    for g in grads.values() {
        for (s, v) in squares.iter_mut().zip(g.squared_norms()) {
            *s += v;
        }
    }
    let norms: Vec<f32> = squares.iter().map(|s| s.sqrt() as f32).collect();
    let factors: Vec<f32> = norms
        .iter()
        .map(|&n| {
            if n > MAX_GRAD_NORM {
                MAX_GRAD_NORM / (n + 1e-6)
            } else {
                1.0
            }
        })
        .collect();
    if factors.iter().any(|&f| f != 1.0) {
        for g in grads.values_mut() {
            g.scale(&factors);
        }
    }
    norms
}

/// The clipped mean gradient of a round whose summed loss is `loss` over `episodes` (one
/// step). Returns it and its norm before clipping.
pub fn mean_gradients(loss: Tensor<1>, tape: InputTape, episodes: usize) -> (RoundGradients, f32) {
    let mut raw = (loss / episodes as f32).backward();
    let mut grads: RoundGradients = tape
        .gradients(&mut raw)
        .into_iter()
        .map(|g| {
            let (id, values) = g.into_values();
            (id, Gradient::Stacked { values, steps: 1 })
        })
        .collect();
    let norm = clip_each_step(&mut grads, 1)[0];
    (grads, norm)
}

/// Each episode's own gradient of a round whose summed loss is `loss`, each clipped alone
/// (SAVN's non-adaptive runner clips every worker's gradient), as `episodes` steps per
/// parameter. Returns them and each episode's norm before clipping.
pub fn episode_gradients(
    loss: Tensor<1>,
    tape: InputTape,
    episodes: usize,
) -> (RoundGradients, Vec<f32>) {
    let mut raw = loss.backward();
    let mut grads = tape.episode_gradients(&mut raw, episodes);
    let norms = clip_each_step(&mut grads, episodes);
    (grads, norms)
}

/// One round of `envs` episodes played by `policy` and its gradients: an adaptive policy's
/// episodes' meta-gradients (SAVN's runner, nothing clipped), or A2C's under `recipe.rule`.
/// `None` when the round's loss is not finite. Returns the round's statistics and its
/// gradient norm too. The main thread's A2C and every A3C worker play their rounds with it.
#[allow(clippy::too_many_arguments)]
pub fn play_round(
    policy: &Policy,
    cache: &mut FeatureCache,
    sampler: &mut TrainingSampler,
    words: &WordVectors,
    rng: &mut Rng,
    envs: usize,
    recipe: &A3cRecipe,
    device: &Device,
) -> (Option<HashMap<ParamId, Gradient>>, UpdateStats, f32) {
    if policy.config.adaptation.is_some() {
        return crate::meta::adaptive_round(
            policy,
            cache,
            sampler,
            words,
            rng,
            envs,
            recipe.meta,
            device,
        );
    }
    let (loss, tape, stats) = a2c_loss(policy, cache, sampler, words, rng, envs, device);
    if stats.loss.is_finite() {
        let (grads, norm) = round_gradients(recipe.rule, loss, tape, stats.episodes);
        (Some(grads), stats, norm)
    } else {
        (None, stats, f32::NAN)
    }
}

/// A round's clipped gradients under `rule`, from its summed loss over `episodes`, and the
/// gradient norm before clipping (for rounds, the mean of the episodes').
pub fn round_gradients(
    rule: UpdateRule,
    loss: Tensor<1>,
    tape: InputTape,
    episodes: usize,
) -> (RoundGradients, f32) {
    match rule {
        UpdateRule::Mean => mean_gradients(loss, tape, episodes),
        UpdateRule::Rounds => {
            let (grads, norms) = episode_gradients(loss, tape, episodes);
            let mean = norms.iter().sum::<f32>() / norms.len().max(1) as f32;
            (grads, mean)
        }
    }
}

/// One round's update of `policy` under `rule` from its summed loss over `episodes`. Returns
/// the updated policy and the gradient norm before clipping.
pub fn apply_update(
    policy: Policy,
    optim: &mut Amsgrad,
    rule: UpdateRule,
    loss: Tensor<1>,
    tape: InputTape,
    episodes: usize,
    lr: f64,
) -> (Policy, f32) {
    let (grads, norm) = round_gradients(rule, loss, tape, episodes);
    (optim.step(lr, policy, &grads), norm)
}

/// A worker's copy of the shared policy for A3C: the same parameter ids and values in fresh
/// autodiff leaves, so the worker's graph is its own (burn merges graphs that share a leaf) and
/// its gradients, keyed by parameter id, apply to the shared policy.
pub fn worker_copy(policy: &Policy) -> Policy {
    struct FreshLeaves;
    impl burn::module::ModuleMapper for FreshLeaves {
        fn map_float<const D: usize>(
            &mut self,
            param: burn::module::Param<Tensor<D>>,
        ) -> burn::module::Param<Tensor<D>> {
            param.map(|t| {
                let device = t.device();
                Tensor::from_data(t.into_data(), &device).require_grad()
            })
        }
    }
    policy.clone().map(&mut FreshLeaves)
}

/// What A3C's workers share: the parameters and the optimiser (SAVN's shared Adam), and the
/// episodes done so far (for the curriculum).
pub struct A3cShared {
    pub policy: Option<Policy>,
    pub optim: Amsgrad,
    pub episodes: u64,
}

/// One A3C update as its worker reports it.
pub struct A3cUpdate {
    pub stats: UpdateStats,
    pub grad_norm: f32,
    pub max_optimal: Option<u32>,
}

/// What an A3C run's workers all use.
pub struct A3cRecipe {
    pub rule: UpdateRule,
    pub lr: f64,
    pub curriculum_until: u64,
    /// An adaptive policy's meta-gradient terms (unused for a non-adaptive one).
    pub meta: crate::meta::SecondOrder,
}

/// What one A3C worker needs of its own.
pub struct A3cWorker {
    pub cache: FeatureCache,
    pub sampler: TrainingSampler,
    pub rng: Rng,
    pub envs: usize,
}

/// An A3C worker (the paper's second row; SPEC §5: "the same update applied asynchronously by
/// parallel workers"): until `stop`, copy the shared parameters, run `envs` training episodes
/// through the copy, compute the clipped gradients (per episode under `Rounds`, as SAVN's
/// one-episode workers), and apply them to the shared policy with the shared Adam — while the
/// other workers run theirs on parameters that may be a few updates old. Every update is sent
/// on `done`; a non-finite loss is sent without being applied.
pub fn a3c_worker(
    mut me: A3cWorker,
    shared: &std::sync::Mutex<A3cShared>,
    stop: &std::sync::atomic::AtomicBool,
    done: std::sync::mpsc::Sender<A3cUpdate>,
    words: &WordVectors,
    recipe: &A3cRecipe,
    device: &Device,
) {
    use std::sync::atomic::Ordering;
    while !stop.load(Ordering::Relaxed) {
        let (local, max_optimal) = {
            let g = shared
                .lock()
                .expect("a worker panicked holding the shared policy");
            let p = g.policy.as_ref().expect("the shared policy is in place");
            (
                worker_copy(p),
                curriculum_max_optimal(g.episodes, recipe.curriculum_until),
            )
        };
        me.sampler.set_max_optimal(max_optimal);
        let (grads, stats, grad_norm) = play_round(
            &local,
            &mut me.cache,
            &mut me.sampler,
            words,
            &mut me.rng,
            me.envs,
            recipe,
            device,
        );
        if let Some(grads) = grads {
            let mut g = shared
                .lock()
                .expect("a worker panicked holding the shared policy");
            let p = g.policy.take().expect("the shared policy is in place");
            g.policy = Some(g.optim.step(recipe.lr, p, &grads));
            g.episodes += stats.episodes as u64;
        }
        let finite = stats.loss.is_finite();
        if done
            .send(A3cUpdate {
                stats,
                grad_norm,
                max_optimal,
            })
            .is_err()
            || !finite
        {
            return;
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::agents::episode_seed;
    use crate::agents::{run_episode, RandomAgent};
    use crate::artifacts::load_encoder;
    use crate::encoder::Encoder;
    use crate::episodes::scene_episodes;
    use crate::model::{ModelConfig, ModelKind};
    use crate::rollout::run_policy_episodes;
    use crate::scene::SceneId;
    use crate::tape::TapedGradient;

    /// The same seed gives the same parameters, bit for bit: three rounds of the rounds rule
    /// from one start, twice.
    #[test]
    fn rounds_are_deterministic_bit_for_bit() {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let tasks = scene_tasks(crate::catalog::RoomType::Bedroom, 3, 8, 30);
        let words = WordVectors::builtin();
        let config = ours_config(&words);
        let encoder = shipped_encoder(&device);
        let train = || {
            let mut policy = Policy::new(config.clone(), 6, &ad);
            let mut optim = Amsgrad::savn();
            let mut cache = FeatureCache::new(encoder.clone(), device.clone());
            let mut sampler = TrainingSampler::cycling(tasks.clone());
            let mut rng = Rng::new(2);
            for _ in 0..3 {
                let (loss, tape, stats) =
                    a2c_loss(&policy, &mut cache, &mut sampler, &words, &mut rng, 12, &ad);
                policy = apply_update(
                    policy,
                    &mut optim,
                    UpdateRule::Rounds,
                    loss,
                    tape,
                    stats.episodes,
                    1e-4,
                )
                .0;
            }
            let bits: Vec<u32> = parameters(&policy)
                .into_iter()
                .flat_map(|(_, v)| v.into_iter().map(f32::to_bits))
                .collect();
            (bits, optim.to_bytes())
        };
        let (a, sa) = train();
        let (b, sb) = train();
        assert!(a == b, "two runs of one seed differ");
        assert!(sa == sb, "their optimizer states differ");
    }

    /// Each step is clipped alone to the global norm bound, over every parameter of the step,
    /// factored weights included; a step under the bound is left exactly as it was.
    #[test]
    fn each_episode_is_clipped_alone_to_the_global_norm() {
        use burn::module::ParamId;
        // Step 0: norm 5·60 = 300 over both parameters; step 1: norm 5·4 = 20.
        let stacked = Gradient::Stacked {
            values: vec![180.0, 0.0, 12.0, 0.0],
            steps: 2,
        };
        // A 1×2 weight, one row per step: step 0's gradient (0, 240), step 1's (0, 16).
        let factored = Gradient::Factored {
            xt: vec![1.0, 1.0],
            g: vec![0.0, 240.0, 0.0, 16.0],
            offsets: vec![0, 1, 2],
            d_in: 1,
            d_out: 2,
            scale: vec![1.0, 1.0],
        };
        let (a, b) = (ParamId::new(), ParamId::new());
        let mut grads: RoundGradients = [(a, stacked), (b, factored)].into_iter().collect();
        let norms = clip_each_step(&mut grads, 2);
        assert!((norms[0] - 300.0).abs() < 1e-3 && (norms[1] - 20.0).abs() < 1e-4);
        let norm_of = |k: usize| -> f32 {
            grads
                .values()
                .map(|g| g.dense_step(k).iter().map(|v| v * v).sum::<f32>())
                .sum::<f32>()
                .sqrt()
        };
        assert!((norm_of(0) - MAX_GRAD_NORM).abs() < 1e-3, "{}", norm_of(0));
        assert_eq!(grads[&a].dense_step(1), vec![12.0, 0.0]);
        assert_eq!(grads[&b].dense_step(1), vec![0.0, 16.0]);
    }

    /// A round's per-episode gradients sum to its whole gradient (before clipping), on real
    /// episodes where finished ones leave the batch: for ours, and for the detector setting's
    /// two policies on real detections.
    #[test]
    fn a_rounds_episode_gradients_sum_to_its_whole_gradient() {
        for kind in [ModelKind::Ours, ModelKind::Org, ModelKind::OursOrg] {
            episode_gradients_sum_to_the_whole(kind);
        }
    }

    fn episode_gradients_sum_to_the_whole(kind: ModelKind) {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let tasks = scene_tasks(crate::catalog::RoomType::Kitchen, 2, 5, 20);
        let words = WordVectors::builtin();
        let config = ModelConfig::new(kind, FEATURE_DIM, words.dim());
        let policy = Policy::new(config, 4, &ad);
        let mut cache = FeatureCache::new(shipped_encoder(&device), device.clone());
        let run = |cache: &mut FeatureCache| {
            let mut sampler = TrainingSampler::cycling(tasks.clone());
            let mut rng = Rng::new(9);
            a2c_loss(&policy, cache, &mut sampler, &words, &mut rng, 6, &ad)
        };
        let (loss, tape, stats) = run(&mut cache);
        assert!(stats.steps > 6, "episodes of more than one step");
        let mut raw = loss.backward();
        let whole: HashMap<_, Vec<f32>> = tape
            .gradients(&mut raw)
            .into_iter()
            .map(TapedGradient::into_values)
            .collect();
        let (loss, tape, _) = run(&mut cache);
        let mut raw = loss.backward();
        let per_episode = tape.episode_gradients(&mut raw, 6);
        assert_eq!(per_episode.len(), whole.len());
        for (id, g) in per_episode {
            let steps: Vec<Vec<f32>> = (0..6).map(|e| g.dense_step(e)).collect();
            let w = &whole[&id];
            let n = w.len();
            let scale = w.iter().fold(1e-6f32, |m, x| m.max(x.abs()));
            for i in 0..n {
                let sum: f32 = steps.iter().map(|s| s[i]).sum();
                assert!(
                    (sum - w[i]).abs() <= 1e-4 * scale,
                    "{}: {id:?}[{i}]: {sum} vs {}",
                    kind.name(),
                    w[i]
                );
            }
        }
    }

    /// The percept of the detector setting: each class's row is the state's
    /// [`detection_rows`] from the detector's view, with the episode's target indicator last;
    /// a state's rows are detected once per detector and read from the cache after.
    #[test]
    fn the_percept_is_the_detection_rows_with_the_target_indicator() {
        use crate::detect::{
            detection_row_width, detection_rows, detector_classes, target_indicator,
            view_detections,
        };
        use crate::render::Frame;
        let device = Device::flex();
        let tasks = scene_tasks(crate::catalog::RoomType::Kitchen, 2, 5, 6);
        let mut cache = FeatureCache::new(shipped_encoder(&device), device.clone());
        let reqs: Vec<(&Arc<World>, StateId)> = tasks
            .iter()
            .map(|(w, e)| (w, w.state(e.start).unwrap()))
            .collect();
        let targets: Vec<ObjectClass> = tasks.iter().map(|(_, e)| e.target).collect();
        let classes = detector_classes();
        let (c, width) = (classes.len(), detection_row_width(FEATURE_DIM));
        assert!(cache
            .percept(&reqs, &targets, None, &device)
            .detections
            .is_none());
        let mut frame = Frame::default();
        for detector in Detector::ALL {
            let percept = cache.percept(&reqs, &targets, Some(detector), &device);
            let rows = to_vec(percept.detections.clone().expect("detector rows"));
            assert_eq!(rows.len(), reqs.len() * c * (width + 1));
            let mut detected = 0;
            for (k, ((w, s), target)) in reqs.iter().zip(&targets).enumerate() {
                let cells = cache.gather(&[(w, *s)]);
                let seen = view_detections(&w.scene, w.pose(*s), detector, &mut frame);
                detected += seen.len();
                let want = detection_rows(&seen, &classes, &cells, FEATURE_DIM);
                let indicator = target_indicator(&classes, *target);
                for j in 0..c {
                    let got = &rows[(k * c + j) * (width + 1)..][..width + 1];
                    assert_eq!(&got[..width], &want[j * width..][..width]);
                    assert_eq!(got[width], indicator[j]);
                }
            }
            assert!(detected > 0, "no detections in {} views", reqs.len());
            let again = to_vec(
                cache
                    .percept(&reqs, &targets, Some(detector), &device)
                    .detections
                    .unwrap(),
            );
            assert_eq!(again, rows);
        }
        let states: std::collections::HashSet<_> = reqs.iter().map(|(_, s)| *s).collect();
        assert_eq!(
            cache.detected_states(),
            2 * states.len(),
            "detected once per state and detector"
        );
        // Asked first, on a cache that has encoded nothing, the rows are the same: the missing
        // states' cells are encoded on the way (in one batch).
        let mut fresh = FeatureCache::new(shipped_encoder(&device), device.clone());
        let percept = to_vec(
            cache
                .percept(&reqs, &targets, Some(Detector::Degraded), &device)
                .detections
                .unwrap(),
        );
        let direct = fresh.detector_rows(&reqs, Detector::Degraded);
        for (k, row) in direct.chunks(width).enumerate() {
            assert_eq!(row, &percept[k * (width + 1)..][..width]);
        }
        assert_eq!(direct.len(), reqs.len() * c * width);
    }

    /// `count` episodes (from `seed`) of one generated scene, as the sampler takes them.
    fn scene_tasks(
        room: crate::catalog::RoomType,
        index: u32,
        seed: u64,
        count: usize,
    ) -> Vec<(Arc<World>, Episode)> {
        let world = Arc::new(World::generate(SceneId { room, index }));
        scene_episodes(&world, seed, count)
            .into_iter()
            .map(|e| (world.clone(), e))
            .collect()
    }

    /// Ours over the encoder's features and `words`.
    fn ours_config(words: &WordVectors) -> ModelConfig {
        ModelConfig::new(ModelKind::Ours, FEATURE_DIM, words.dim())
    }

    fn shipped_encoder(device: &Device) -> Encoder {
        let (m, bytes) = crate::testutil::shipped("encoder");
        load_encoder(&m, &bytes, device).unwrap()
    }

    /// Every float parameter's id and values, in visiting order.
    fn parameters(policy: &Policy) -> Vec<(burn::module::ParamId, Vec<f32>)> {
        struct Collect(Vec<(burn::module::ParamId, Vec<f32>)>);
        impl burn::module::ModuleVisitor for Collect {
            fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
                self.0.push((p.id, to_vec(p.val().flatten::<1>(0, D - 1))));
            }
        }
        let mut c = Collect(Vec::new());
        policy.visit(&mut c);
        c.0
    }

    #[test]
    fn a3c_workers_apply_their_gradients_to_the_shared_policy() {
        use std::sync::atomic::{AtomicBool, Ordering};
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let tasks = scene_tasks(crate::catalog::RoomType::Kitchen, 2, 5, 20);
        let words = WordVectors::builtin();
        let config = ours_config(&words);
        let policy = Policy::new(config, 2, &ad);
        let before = parameters(&policy);
        // A worker's copy: the same ids and values, so its gradients address the shared policy.
        assert_eq!(parameters(&worker_copy(&policy)), before);
        let shared = std::sync::Mutex::new(A3cShared {
            policy: Some(policy),
            optim: Amsgrad::savn(),
            episodes: 0,
        });
        let stop = AtomicBool::new(false);
        let (sender, updates) = std::sync::mpsc::channel();
        let encoder = shipped_encoder(&device);
        let received = std::thread::scope(|scope| {
            for w in 0..2u64 {
                let worker = A3cWorker {
                    cache: FeatureCache::new(encoder.clone(), device.clone()),
                    sampler: TrainingSampler::cycling(tasks.clone()),
                    rng: Rng::new(w),
                    envs: 2,
                };
                let (sender, shared, stop, ad, words) =
                    (sender.clone(), &shared, &stop, &ad, &words);
                let recipe = A3cRecipe {
                    rule: UpdateRule::Rounds,
                    lr: 1e-3,
                    curriculum_until: 0,
                    meta: crate::meta::SecondOrder::All,
                };
                scope.spawn(move || a3c_worker(worker, shared, stop, sender, words, &recipe, ad));
            }
            drop(sender);
            let got: Vec<A3cUpdate> = (0..6).map(|_| updates.recv().expect("an update")).collect();
            stop.store(true, Ordering::Relaxed);
            got
        });
        assert!(received
            .iter()
            .all(|u| u.stats.episodes == 2 && u.grad_norm > 0.0));
        let g = shared.into_inner().unwrap();
        assert!(g.episodes >= 12, "{} episodes applied", g.episodes);
        let after = parameters(g.policy.as_ref().unwrap());
        assert_eq!(after.len(), before.len());
        for ((id_a, a), (id_b, b)) in after.iter().zip(&before) {
            assert_eq!(id_a, id_b);
            assert_ne!(a, b, "a parameter the workers' gradients never reached");
        }
    }

    #[test]
    fn curriculum_rises_from_two_to_the_cap_then_ends() {
        assert_eq!(curriculum_max_optimal(0, 1000), Some(2));
        assert_eq!(curriculum_max_optimal(500, 1000), Some(16));
        assert_eq!(curriculum_max_optimal(999, 1000), Some(29));
        assert_eq!(curriculum_max_optimal(1000, 1000), None);
        assert_eq!(curriculum_max_optimal(0, 0), None);
        let caps: Vec<u32> = (0..1000)
            .map(|e| curriculum_max_optimal(e, 1000).unwrap())
            .collect();
        assert!(caps.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn capped_sampler_draws_only_short_episodes() {
        let worlds = crate::testutil::worlds(crate::scene::Split::Test);
        let mut sampler = TrainingSampler::new(worlds.iter().take(4).cloned().collect(), 5);
        sampler.set_max_optimal(Some(3));
        for _ in 0..200 {
            let (w, e) = sampler.sample();
            assert!(e.optimal <= 3);
            assert_eq!(w.optimal_length(e.start, e.target), Some(e.optimal));
        }
        sampler.set_max_optimal(None);
        assert!((0..200).any(|_| sampler.sample().1.optimal > 3));
    }

    #[test]
    fn sampling_follows_the_probabilities() {
        let mut rng = Rng::new(4);
        let probs = [0.1, 0.0, 0.6, 0.3, 0.0, 0.0];
        let mut counts = [0usize; 6];
        for _ in 0..10_000 {
            counts[sample_action(&probs, &mut rng)] += 1;
        }
        for (k, p) in probs.iter().enumerate() {
            assert!(
                (counts[k] as f64 / 10_000.0 - *p as f64).abs() < 0.02,
                "action {k}: {counts:?}"
            );
        }
        assert_eq!(counts[1] + counts[4] + counts[5], 0);
    }

    /// A short A2C run on a few episodes of a training scene learns them: it beats the Random
    /// agent's Success on the same episodes by a wide margin. This exercises the whole update
    /// (features, attention, BPTT, returns, signs of the loss, optimiser).
    #[test]
    fn short_training_beats_random_on_its_episodes() {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let world = Arc::new(World::generate(SceneId {
            room: crate::catalog::RoomType::Bathroom,
            index: 1,
        }));
        // One episode per target class, each a few actions long.
        let mut tasks: Vec<Episode> = Vec::new();
        for e in scene_episodes(&world, 77, 400) {
            if (3..=4).contains(&e.optimal) && !tasks.iter().any(|t| t.target == e.target) {
                tasks.push(e);
            }
        }
        assert!(tasks.len() >= 3, "{tasks:?}");
        let words = WordVectors::builtin();
        let mut policy = Policy::new(ours_config(&words), 1, &ad);
        let mut optim = Amsgrad::savn();
        // Pinned to a committed encoder (the one shipped from 2026-12-16), not to whichever is
        // shipped: the margin below was calibrated on its features, and a new encoder changes
        // how fast 100 rounds at this rate learn (on the batch-normalised v4 they reached 27).
        let (m, bytes) = crate::testutil::committed("docs/results/runs/encoder-v3", "encoder-v3");
        let encoder = load_encoder(&m, &bytes, &device).unwrap();
        let mut cache = FeatureCache::new(encoder, device.clone());
        let mut sampler =
            TrainingSampler::cycling(tasks.iter().map(|e| (world.clone(), e.clone())).collect());
        let mut rng = Rng::new(3);
        // 100 rounds at a learning rate of 1e-3 (ten times the paper's, so the test is short):
        // 95 successes against Random's 14 on one AMD AVX2 machine (33 on another); at 50 rounds it had not yet
        // learned (6). The paper's 1e-4 needed 400 rounds for a margin of 7.
        for _ in 0..100 {
            let (loss, tape, _) =
                a2c_loss(&policy, &mut cache, &mut sampler, &words, &mut rng, 12, &ad);
            policy = apply_update(policy, &mut optim, UpdateRule::Rounds, loss, tape, 12, 1e-3).0;
        }
        let episodes: Vec<Episode> = tasks
            .iter()
            .flat_map(|e| std::iter::repeat_n(e.clone(), 50))
            .collect();
        let map: HashMap<SceneId, Arc<World>> =
            [(world.scene.id, world.clone())].into_iter().collect();
        let trained = run_policy_episodes(
            &policy.valid(),
            true,
            &mut cache,
            &words,
            &map,
            &episodes,
            0,
            5,
            50,
            &device,
            |_| {},
        );
        let ours = trained.iter().filter(|(o, _)| o.success).count();
        let random = episodes
            .iter()
            .enumerate()
            .filter(|(i, e)| {
                run_episode(&world, &mut RandomAgent::new(), e, episode_seed(5, *i))
                    .unwrap()
                    .0
                    .success
            })
            .count();
        println!("trained {ours} vs random {random} successes");
        // Random's count over 200 trials has a standard deviation of about sqrt(14) = 3.7: a
        // margin of 15 is four of them. The run is seeded, so the outcome is fixed on one
        // machine, but other CPUs' sums differ slightly and 100 rounds is where learning takes
        // off, so the count varies between machines: 95 on one AMD AVX2 machine, 33 on another
        // (2026-12-24, the same code).
        assert!(
            ours >= random + 15,
            "trained {ours} vs random {random} successes out of {}",
            episodes.len()
        );
    }
}
