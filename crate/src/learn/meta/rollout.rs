//! Adaptive training's episodes: a round of episodes adapting as they play (`adaptive_rollout`)
//! and the round's update from their meta-gradients (`adaptive_round`).

use super::*;

/// One adaptive round's update (the step of `train --adapt`, and of each of its A3C workers):
/// `envs` episodes adapting as they play from θ_0 = `policy`, and each one's meta-gradient, one
/// optimiser step per episode. Returns the gradients (`None` when the round's loss is not
/// finite), the round's statistics and the mean norm of the episodes' meta-gradients.
#[allow(clippy::too_many_arguments)]
pub fn adaptive_round(
    policy: &Policy,
    cache: &mut FeatureCache,
    sampler: &mut TrainingSampler,
    words: &WordVectors,
    rng: &mut Rng,
    envs: usize,
    second_order: SecondOrder,
    ad: &Device,
) -> (Option<HashMap<ParamId, Gradient>>, UpdateStats, f32) {
    let frozen = policy.valid();
    let device = ad.clone().inner();
    let (played, stats) = adaptive_rollout(&frozen, cache, sampler, words, rng, envs, &device);
    if !stats.loss.is_finite() {
        return (None, stats, f32::NAN);
    }
    let settings = MetaSettings {
        alpha: frozen.config.adaptation.expect("an adaptive policy").alpha,
        epsilon: META_EPSILON,
        second_order,
    };
    let metas = meta_gradients(&frozen, &played, settings, ad);
    let grads = round_gradients(&metas, &parameter_shapes(&frozen));
    let norms: Vec<f64> = grads
        .values()
        .map(Gradient::squared_norms)
        .fold(vec![0.0; metas.len()], |acc, n| {
            acc.iter().zip(n).map(|(a, b)| a + b).collect()
        });
    let norm = norms.iter().map(|n| n.sqrt() as f32).sum::<f32>() / norms.len().max(1) as f32;
    (Some(grads), stats, norm)
}

/// One training round of adaptive episodes (docs/ADAPTIVE.md §2): `n_envs` episodes (capped at
/// 30 steps) sampled in lockstep from θ_0 (`policy`, on a plain device), each with its own
/// dropout stream, adapting as it plays — after every 6 steps of an episode still running, one
/// inner step on L_φ (at most 4), replayed with the window's own dropout masks. Returns each
/// episode's windows with their advantages and returns filled in (the critic bootstraps an
/// episode cut by the cap), for [`meta_gradients`], and the round's statistics.
pub fn adaptive_rollout(
    policy: &Policy,
    cache: &mut FeatureCache,
    sampler: &mut TrainingSampler,
    words: &WordVectors,
    rng: &mut Rng,
    n_envs: usize,
    device: &Device,
) -> (Vec<Vec<PlayedWindow>>, UpdateStats) {
    let (adaptation, phi) = policy.adaptation().expect("an adaptive policy");
    let adapted = adapted_parameters(policy);
    let ad = crate::rollout::autodiff_of(device);
    // θ_0's weight copies, made by the first inner step's tape and read by every later one.
    let mut copies = crate::tape::WeightCopies::default();
    let tasks: Vec<(Arc<World>, Episode)> = (0..n_envs).map(|_| sampler.sample()).collect();
    let mut dropout: Vec<Rng> = (0..n_envs).map(|_| Rng::new(rng.next_u64())).collect();
    let mut states: Vec<StateId> = tasks
        .iter()
        .map(|(w, e)| w.state(e.start).expect("start is a state"))
        .collect();
    let cap = step_cap(tasks[0].0.scene.id.room, true) as usize;
    let mut deltas: Vec<EpisodeDelta> = vec![EpisodeDelta::default(); n_envs];
    let mut windows: Vec<Vec<PlayedWindow>> = vec![Vec::new(); n_envs];
    // Per episode: rewards, values, and for the statistics log π(a), entropy.
    let mut rewards: Vec<Vec<f32>> = vec![Vec::new(); n_envs];
    let mut values: Vec<Vec<f32>> = vec![Vec::new(); n_envs];
    let mut logp_entropy: Vec<Vec<(f32, f32)>> = vec![Vec::new(); n_envs];
    let mut success = vec![false; n_envs];
    let mut live: Vec<usize> = (0..n_envs).collect();
    let mut recurrent = Recurrent::zeros(n_envs, device);
    let mut capped: Option<(Vec<usize>, Recurrent)> = None;
    let per = CELLS * FEATURE_DIM;
    let mut batch: Option<crate::model::BatchDeltas> = None;
    for t in 0..cap {
        if live.is_empty() {
            break;
        }
        let b = live.len();
        // An episode opens its first window, and a new one after each inner step, from its
        // current state; once its inner steps are used up, its last window runs to the end.
        let opening: Vec<bool> = live
            .iter()
            .map(|&e| windows[e].last().is_none_or(|w| w.adapted_after))
            .collect();
        if opening.contains(&true) {
            let (h, c, p) = (
                to_vec(recurrent.h.clone()),
                to_vec(recurrent.c.clone()),
                to_vec(recurrent.prev_probs.clone()),
            );
            for (row, &e) in live.iter().enumerate() {
                if !opening[row] {
                    continue;
                }
                windows[e].push(PlayedWindow {
                    window: Window {
                        h: h[row * HIDDEN..(row + 1) * HIDDEN].to_vec(),
                        c: c[row * HIDDEN..(row + 1) * HIDDEN].to_vec(),
                        prev_probs: p[row * Action::COUNT..(row + 1) * Action::COUNT].to_vec(),
                        features: Vec::new(),
                        word: words.vector(tasks[e].1.target).to_vec(),
                    },
                    delta: deltas[e].clone(),
                    dropout: Some(dropout[e].clone()),
                    actions: Vec::new(),
                    advantages: Vec::new(),
                    returns: Vec::new(),
                    adapted_after: false,
                });
            }
        }
        let reqs: Vec<(&Arc<World>, StateId)> =
            live.iter().map(|&e| (&tasks[e].0, states[e])).collect();
        let feats = cache.gather(&reqs);
        for (row, &e) in live.iter().enumerate() {
            let w = windows[e].last_mut().expect("a window is open");
            w.window
                .features
                .push(feats[row * per..(row + 1) * per].to_vec());
        }
        let targets: Vec<ObjectClass> = live.iter().map(|&e| tasks[e].1.target).collect();
        let word = word_batch(words, &targets, device);
        let feats = tensor3(feats, [b, CELLS, FEATURE_DIM], device);
        // The rows' Δ in batch form, rebuilt after inner steps (finished rows are selected out).
        let rows_delta = batch.get_or_insert_with(|| {
            let rows: Vec<&EpisodeDelta> = live.iter().map(|&e| &deltas[e]).collect();
            batch_deltas(&rows, device)
        });
        let mut streams: Vec<Rng> = live.iter().map(|&e| dropout[e].clone()).collect();
        let out = policy.step_adapted(
            feats,
            word,
            &recurrent,
            Dropout::PerRow(&mut streams),
            None,
            rows_delta,
        );
        for (&e, s) in live.iter().zip(streams) {
            dropout[e] = s;
        }
        let probs = to_vec(softmax(out.logits, 1));
        let value_v = to_vec(out.value);
        let mut continuing = Vec::with_capacity(b);
        for (row, &e) in live.iter().enumerate() {
            let pr = &probs[row * Action::COUNT..(row + 1) * Action::COUNT];
            let a = sample_action(pr, rng);
            let entropy: f32 = -pr.iter().map(|&q| q * q.max(1e-30).ln()).sum::<f32>();
            logp_entropy[e].push((pr[a].max(1e-30).ln(), entropy));
            windows[e]
                .last_mut()
                .expect("a window is open")
                .actions
                .push(a);
            let w = &tasks[e].0;
            let target = tasks[e].1.target;
            let (next, end) = episode_step(
                states[e],
                Action::ALL[a],
                t as u32 + 1,
                cap as u32,
                |&s| w.sees(s, target),
                |s, a| w.move_state(s, a),
            );
            states[e] = next;
            match end {
                StepEnd::Done { success: s } => success[e] = s,
                StepEnd::Continues | StepEnd::Capped => continuing.push(row),
            }
            rewards[e].push(reward(end.success()));
            values[e].push(value_v[row]);
        }
        let next = if continuing.len() == b {
            out.state
        } else {
            batch = batch.take().map(|d| d.rows(&continuing, device));
            out.state.rows(&continuing)
        };
        let next_live: Vec<usize> = continuing.iter().map(|&row| live[row]).collect();
        if t + 1 == cap {
            capped = Some((next_live, next));
            break;
        }
        // Episodes going on whose window is complete take their inner step.
        let due: Vec<usize> = next_live
            .iter()
            .copied()
            .filter(|&e| {
                deltas[e].inner_steps < adaptation.steps
                    && windows[e]
                        .last()
                        .is_some_and(|w| w.actions.len() == adaptation.window)
            })
            .collect();
        if !due.is_empty() {
            let ws: Vec<Window> = due
                .iter()
                .map(|&e| windows[e].last().expect("a window").window.clone())
                .collect();
            let refs: Vec<&EpisodeDelta> = due.iter().map(|&e| &deltas[e]).collect();
            let mut masks: Vec<Rng> = due
                .iter()
                .map(|&e| {
                    windows[e]
                        .last()
                        .and_then(|w| w.dropout.clone())
                        .expect("a stream")
                })
                .collect();
            let inner = inner_gradients(
                policy,
                phi,
                &ws,
                &refs,
                Dropout::PerRow(&mut masks),
                None,
                &ad,
                &mut copies,
            );
            batch = None;
            for (j, &e) in due.iter().enumerate() {
                deltas[e].take_inner_step(&inner.grads, j, adaptation.alpha, &adapted);
                windows[e].last_mut().expect("a window").adapted_after = true;
            }
        }
        live = next_live;
        recurrent = next;
    }
    // Bootstrap episodes cut by the cap with the critic's value of their last state (SAVN).
    let mut bootstrap = vec![0.0f32; n_envs];
    if let Some((envs, state)) = capped.filter(|(envs, _)| !envs.is_empty()) {
        let reqs: Vec<(&Arc<World>, StateId)> =
            envs.iter().map(|&e| (&tasks[e].0, states[e])).collect();
        let feats = tensor3(
            cache.gather(&reqs),
            [envs.len(), CELLS, FEATURE_DIM],
            device,
        );
        let targets: Vec<ObjectClass> = envs.iter().map(|&e| tasks[e].1.target).collect();
        let rows: Vec<&EpisodeDelta> = envs.iter().map(|&e| &deltas[e]).collect();
        let batch = batch_deltas(&rows, device);
        let out = policy.step_adapted(
            feats,
            word_batch(words, &targets, device),
            &state,
            Dropout::Off,
            None,
            &batch,
        );
        for (&e, v) in envs.iter().zip(to_vec(out.value)) {
            bootstrap[e] = v;
        }
    }
    let (mut steps, mut loss, mut policy_loss, mut value_loss, mut entropy) =
        (0usize, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for e in 0..n_envs {
        let (ret, adv) = returns_and_advantages(&rewards[e], &values[e], bootstrap[e], GAMMA, TAU);
        let mut t = 0;
        for w in windows[e].iter_mut() {
            let len = w.actions.len();
            w.returns = ret[t..t + len].to_vec();
            w.advantages = adv[t..t + len].to_vec();
            t += len;
        }
        for (k, &(lp, h)) in logp_entropy[e].iter().enumerate() {
            let p = -lp * adv[k] - ENTROPY_COEF * h;
            let v = 0.5 * (ret[k] - values[e][k]).powi(2);
            policy_loss += p;
            value_loss += v;
            loss += p + VALUE_LOSS_COEF * v;
            entropy += h;
        }
        steps += rewards[e].len();
    }
    let n = n_envs as f32;
    let stats = UpdateStats {
        episodes: n_envs,
        steps,
        successes: success.iter().filter(|&&s| s).count(),
        loss: loss / n,
        policy_loss: policy_loss / n,
        value_loss: value_loss / n,
        entropy: entropy / steps.max(1) as f32,
    };
    (windows, stats)
}
