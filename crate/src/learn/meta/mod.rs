//! The meta-gradient of SAVN's training episodes (docs/ADAPTIVE.md §3): the gradient of the
//! episode's A2C loss with respect to θ_0 and φ through every inner step.
//!
//! An episode is a chain of windows: window k plays from the carried-in state s_k at
//! θ_k = θ_0 + Δ_k and leaves s_{k+1}; if the episode goes on, θ_{k+1} = θ_k − α·G_k with
//! G_k = ∇_θ L_φ(H(θ_k, s_k)). A reverse sweep over the windows (last to first) carries the
//! adjoints ā (of θ_{k+1}) and s̄ (of s_{k+1}):
//!
//! - window k's own loss and the state it hands on: one replay through the tape, with its start
//!   state as autodiff leaves, differentiates ℓ_k + ⟨s̄_{k+1}, s_{k+1}⟩ with respect to θ_k and s_k;
//! - the inner step: ā_k += ā_{k+1} − α·(∂G_k/∂θ_k)ᵀ ā_{k+1}, s̄_k −= α·(∂G_k/∂s_k)ᵀ ā_{k+1},
//!   φ̄ −= α·(∂G_k/∂φ)ᵀ ā_{k+1}. burn 0.22 has first-order autodiff only, so these products are
//!   central differences of first-order gradients: (∂G/∂z)ᵀ v = ∇_z ⟨v, ∇_θ L_φ⟩ ≈
//!   [∇_z L_φ(θ_k + εv) − ∇_z L_φ(θ_k − εv)] / 2ε, both replays in one batch and one backward.
//!
//! φ receives gradient only through the inner steps' terms; the adjoints of the LSTM's big
//! weights stay sums of outer products, as the deltas do ([`EpisodeDelta`]).

use crate::a2c::{savn_loss_terms, UpdateStats, ENTROPY_COEF, VALUE_LOSS_COEF};
use crate::adapt::{
    adapted_parameters, batch_deltas, inner_gradients, parameter_shapes, replay, EpisodeDelta,
    HostDelta, Replayed, Window,
};
use crate::catalog::ObjectClass;
use crate::encoder::FEATURE_DIM;
use crate::episodes::{Episode, TrainingSampler};
use crate::model::{learned_loss_directional, Dropout, LeakySlopes, Policy, HIDDEN};
use crate::model::{Recurrent, CELLS};
use crate::returns::{returns_and_advantages, GAMMA, TAU};
use crate::rng::Rng;
use crate::rollout::{sample_action, tensor3, to_vec, word_batch, FeatureCache};
use crate::rules::Action;
use crate::rules::{episode_step, reward, step_cap, StepEnd};
use crate::tape::{Gradient, InputTape, WeightCopies};
use crate::words::WordVectors;
use crate::world::{StateId, World};
use burn::module::ParamId;
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};
use burn::tensor::TensorData;
use std::collections::HashMap;
use std::sync::Arc;

mod rollout;
pub use rollout::{adaptive_rollout, adaptive_round};

/// The norm of the perturbation εv/‖v‖ in the central differences of the policy's Jacobian,
/// chosen by measurement (`meta_gradient_matches_finite_differences` prints the agreement):
/// smaller steps lose the difference to f32 rounding, larger ones to truncation.
pub const META_EPSILON: f32 = 0.1;

/// The points θ_k + s·ε·v/‖v‖ the Jacobian's central difference replays a window at.
const STENCIL: [f32; 4] = [1.0, -1.0, 2.0, -2.0];

/// One window of a played training episode, as the meta-gradient replays it.
#[derive(Clone, Debug)]
pub struct PlayedWindow {
    /// The state it started from, its steps' features and the target's word vector.
    pub window: Window,
    /// Δ_k: the episode's adaptation while it played.
    pub delta: EpisodeDelta,
    /// The episode's dropout stream at the window's start (`None`: dropout off).
    pub dropout: Option<Rng>,
    pub actions: Vec<usize>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// An inner step followed the window (the episode went on, steps were left).
    pub adapted_after: bool,
}

/// Which second-order terms the sweep keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SecondOrder {
    /// Every term: the exact meta-gradient (up to the central differences' O(ε²)).
    All,
    /// φ's terms only (first-order MAML for θ and the carried state; φ still learns).
    PhiOnly,
    /// None (first-order MAML; φ gets no gradient). For the test that shows the terms matter.
    Dropped,
}

/// The sweep's settings.
#[derive(Clone, Copy, Debug)]
pub struct MetaSettings {
    pub alpha: f32,
    /// The norm of each central difference's perturbation εv.
    pub epsilon: f32,
    pub second_order: SecondOrder,
}

/// One episode's meta-gradient: θ_0's (every policy parameter, the critic's included; the big
/// weights' as outer products) and φ's.
#[derive(Clone, Debug, Default)]
pub struct MetaGradient {
    pub theta: EpisodeDelta,
    pub phi: HashMap<ParamId, Vec<f32>>,
}

/// Each window's A2C loss (SPEC §5), per row [B]: Σ_t −log π(a_t)·A_t − 0.01·H(π_t) +
/// 0.5 · ½(R_t − V_t)², with the advantages and returns fixed by the rollout.
/// `logits` and `values` are the replay's per-step outputs; rows beyond `windows` are ignored.
fn window_loss(
    logits: &[Tensor<2>],
    values: &[Tensor<2>],
    windows: &[&PlayedWindow],
    device: &Device,
) -> Tensor<1> {
    let b = windows.len();
    let column = |f: &dyn Fn(&PlayedWindow) -> f32| {
        let v: Vec<f32> = windows.iter().map(|w| f(w)).collect();
        Tensor::<1>::from_data(TensorData::new(v, [b]), device)
    };
    let mut total: Option<Tensor<1>> = None;
    for (t, (logits, value)) in logits.iter().zip(values).enumerate() {
        let logits = logits.clone().narrow(0, 0, b);
        let logp = log_softmax(logits.clone(), 1);
        let entropy = -(softmax(logits, 1) * logp.clone()).sum_dim(1).reshape([b]);
        let chosen: Vec<i64> = windows.iter().map(|w| w.actions[t] as i64).collect();
        let idx = Tensor::<2, Int>::from_data(TensorData::new(chosen, [b, 1]), device);
        let logp_a = logp.gather(1, idx).reshape([b]);
        let adv = column(&|w| w.advantages[t]);
        let ret = column(&|w| w.returns[t]);
        let v = value.clone().narrow(0, 0, b).reshape([b]);
        let (policy_term, value_term) = savn_loss_terms(logp_a, entropy, adv, ret, v);
        let term = policy_term + value_term * VALUE_LOSS_COEF;
        total = Some(match total {
            Some(s) => s + term,
            None => term,
        });
    }
    total.expect("a window has steps")
}

fn floats<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .expect("f32 tensor")
}

/// The state adjoint s̄ of one episode: (h̄, c̄, ū_a).
type StateAdjoint = [Vec<f32>; 3];

/// The meta-gradient of each episode (`episodes[e]` its windows in order), computed on the
/// autodiff device `ad`. The policy must be adaptive.
///
/// Window k of the episodes that have one (grouped by its length) is replayed once, in one
/// batch with, for each episode whose window an inner step followed, four more rows at
/// θ_k ± ε·v̂ and θ_k ± 2ε·v̂ (v = ā_{k+1} over the adapted parameters, v̂ = v/‖v‖, ε the
/// perturbation's norm). One backward of
///   Σ ℓ_k + ⟨s̄_{k+1}, s_{k+1}⟩ − α Σ S,   S = D_φ(H(θ_k), ‖v‖·Ḣ),
///   Ḣ = [8(H(θ_k + εv̂) − H(θ_k − εv̂)) − (H(θ_k + 2εv̂) − H(θ_k − 2εv̂))] / 12ε
/// gives every term at once: D_φ(H, Ḣ) = ⟨Ḣ, ∇_H L_φ(H)⟩ is L_φ's directional derivative by
/// forward mode ([`learned_loss_directional`]), so S = ⟨v, ∇_θ L_φ⟩ = ⟨v, G_k⟩ and its gradient
/// is (∂G_k/∂z)ᵀ v for z = θ_k (every row's weights), s_k (every row's start state) and φ (a copy
/// per episode). Only the policy's Jacobian along v comes from the central difference; the
/// network is smooth (ours), and L_φ's kinks are handled exactly. The five-point difference
/// (error O(ε⁴)) replaced the two-point one when the finite-difference check measured the
/// latter's O(ε²) bias at 0.1–0.3% of φ's gradient.
pub fn meta_gradients(
    policy: &Policy,
    episodes: &[Vec<PlayedWindow>],
    settings: MetaSettings,
    ad: &Device,
) -> Vec<MetaGradient> {
    let phi = policy
        .learned_loss
        .as_ref()
        .expect("an adaptive policy has a learned loss");
    let phi_ids = [
        phi.conv1_weight.id,
        phi.conv2_weight.id,
        phi.conv1_bias.id,
        phi.conv2_bias.id,
    ];
    let mut theta_shapes = parameter_shapes(policy);
    theta_shapes.retain(|id, _| !phi_ids.contains(id));
    let adapted = adapted_parameters(policy);
    let n = episodes.len();
    let mut theta_bar: Vec<Option<EpisodeDelta>> = vec![None; n];
    let mut state_bar: Vec<Option<StateAdjoint>> = vec![None; n];
    let mut phi_bar: Vec<HashMap<ParamId, Vec<f32>>> = vec![HashMap::new(); n];
    let windows_max = episodes.iter().map(Vec::len).max().unwrap_or(0);
    // θ_0's weight copies, made by the first replay's tape and read by every later one.
    let mut copies = WeightCopies::default();
    for k in (0..windows_max).rev() {
        // The episodes with a window k, grouped by its length (the last window may be short).
        let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
        for (e, ep) in episodes.iter().enumerate() {
            if let Some(w) = ep.get(k) {
                groups.entry(w.actions.len()).or_default().push(e);
            }
        }
        let mut lengths: Vec<usize> = groups.keys().copied().collect();
        lengths.sort_unstable();
        for len in lengths {
            let es = &groups[&len];
            let base: Vec<&PlayedWindow> = es.iter().map(|&e| &episodes[e][k]).collect();
            // Rows of `base` whose window an inner step followed, with their v = ā_{k+1}.
            let inner: Vec<usize> = if settings.second_order == SecondOrder::Dropped {
                Vec::new()
            } else {
                (0..es.len()).filter(|&r| base[r].adapted_after).collect()
            };
            let vs: Vec<(EpisodeDelta, f32)> = inner
                .iter()
                .map(|&r| {
                    let v = theta_bar[es[r]]
                        .as_ref()
                        .expect("a later window's adjoint")
                        .restricted(&adapted);
                    let norm = v.norm();
                    (v, norm)
                })
                .collect();
            // The batch: every base row, then the + rows, then the − rows.
            let mut deltas: Vec<EpisodeDelta> = base.iter().map(|w| w.delta.clone()).collect();
            let mut rows: Vec<&PlayedWindow> = base.clone();
            for sign in STENCIL {
                for (j, &r) in inner.iter().enumerate() {
                    let (v, norm) = &vs[j];
                    let mut d = base[r].delta.clone();
                    if *norm > 0.0 {
                        d.add_scaled(v, sign * settings.epsilon / norm);
                    }
                    deltas.push(d);
                    rows.push(base[r]);
                }
            }
            let refs: Vec<&EpisodeDelta> = deltas.iter().collect();
            let batch = batch_deltas(&refs, ad);
            let mut streams: Option<Vec<Rng>> = rows.iter().map(|w| w.dropout.clone()).collect();
            let dropout = match streams.as_deref_mut() {
                Some(s) => Dropout::PerRow(s),
                None => Dropout::Off,
            };
            let windows: Vec<&Window> = rows.iter().map(|w| &w.window).collect();
            let mut tape = InputTape::with_copies(std::mem::take(&mut copies));
            let played = replay(
                policy,
                &windows,
                &batch,
                len,
                dropout,
                Some(&mut tape),
                ad,
                true,
            );
            let b = es.len();
            let m = inner.len();
            let mut total = window_loss(&played.logits, &played.values, &base, ad).sum();
            if es.iter().any(|&e| state_bar[e].is_some()) {
                let stack = |part: usize, width: usize| {
                    let mut v = Vec::with_capacity(b * width);
                    for &e in es {
                        match &state_bar[e] {
                            Some(s) => v.extend_from_slice(&s[part]),
                            None => v.extend(std::iter::repeat_n(0.0, width)),
                        }
                    }
                    Tensor::<2>::from_data(TensorData::new(v, [b, width]), ad)
                };
                let end = &played.end;
                total = total
                    + (end.h.clone().narrow(0, 0, b) * stack(0, HIDDEN)).sum()
                    + (end.c.clone().narrow(0, 0, b) * stack(1, HIDDEN)).sum()
                    + (end.prev_probs.clone().narrow(0, 0, b) * stack(2, Action::COUNT)).sum();
            }
            // −α Σ_j S_j, each on its own copy of φ.
            let mut phi_copies: Vec<([Tensor<3>; 2], [Tensor<1>; 2])> = Vec::with_capacity(m);
            for (j, &r) in inner.iter().enumerate() {
                let leaf3 = |t: Tensor<3>| Tensor::<3>::from_data(t.into_data(), ad).require_grad();
                let leaf1 = |t: Tensor<1>| Tensor::<1>::from_data(t.into_data(), ad).require_grad();
                let (w, bias) = phi.tensors();
                let copy = (w.map(leaf3), bias.map(leaf1));
                phi_copies.push(copy.clone());
                let norm = vs[j].1;
                if norm == 0.0 {
                    continue;
                }
                let mut h0 = played.rows.clone().narrow(0, r, 1);
                let at = |point: usize| played.rows.clone().narrow(0, b + point * m + j, 1);
                // The five-point central difference (error O(ε⁴)).
                let mut h_dot =
                    ((at(0) - at(1)) * 8.0 - (at(2) - at(3))) * (norm / (12.0 * settings.epsilon));
                if settings.second_order == SecondOrder::PhiOnly {
                    h0 = h0.inner().autodiff();
                    h_dot = h_dot.inner().autodiff();
                }
                let s = learned_loss_directional(h0, h_dot, copy.0, copy.1);
                total = total + s.sum() * (-settings.alpha);
            }
            let mut raw = total.backward();
            let all_rows = b + STENCIL.len() * m;
            let starts = start_adjoints(&played, &raw, all_rows);
            copies = tape.take_copies();
            let grads = tape.episode_gradients(&mut raw, all_rows);
            for (row, &e) in es.iter().enumerate() {
                let mut a = EpisodeDelta::default();
                a.add_gradient(&grads, row, 1.0, &theta_shapes);
                let mut state = starts[row].clone();
                if let Some(j) = inner.iter().position(|&r| r == row) {
                    for extra in (0..STENCIL.len()).map(|point| b + point * m + j) {
                        a.add_gradient(&grads, extra, 1.0, &theta_shapes);
                        for (part, g) in state.iter_mut().zip(&starts[extra]) {
                            part.iter_mut().zip(g).for_each(|(x, &y)| *x += y);
                        }
                    }
                    let (w, bias) = &phi_copies[j];
                    let grads_of = [
                        w[0].grad(&raw).map(floats),
                        w[1].grad(&raw).map(floats),
                        bias[0].grad(&raw).map(floats),
                        bias[1].grad(&raw).map(floats),
                    ];
                    for (id, g) in phi_ids.iter().zip(grads_of) {
                        if let Some(g) = g {
                            let acc = phi_bar[e].entry(*id).or_insert_with(|| vec![0.0; g.len()]);
                            acc.iter_mut().zip(&g).for_each(|(x, &y)| *x += y);
                        }
                    }
                }
                if base[row].adapted_after {
                    a.add_scaled(
                        theta_bar[e].as_ref().expect("a later window's adjoint"),
                        1.0,
                    );
                }
                theta_bar[e] = Some(a);
                state_bar[e] = Some(state);
            }
        }
    }
    theta_bar
        .into_iter()
        .zip(phi_bar)
        .map(|(theta, phi)| MetaGradient {
            theta: theta.unwrap_or_default(),
            phi,
        })
        .collect()
}

/// The gradients of a replay's start state (h̄, c̄, ū_a) per row.
fn start_adjoints(
    played: &Replayed,
    raw: &burn::tensor::Gradients,
    rows: usize,
) -> Vec<StateAdjoint> {
    let grad = |t: &Tensor<2>, width: usize| {
        t.grad(raw)
            .map(floats)
            .unwrap_or_else(|| vec![0.0; rows * width])
    };
    let h = grad(&played.start.h, HIDDEN);
    let c = grad(&played.start.c, HIDDEN);
    let p = grad(&played.start.prev_probs, Action::COUNT);
    (0..rows)
        .map(|r| {
            [
                h[r * HIDDEN..(r + 1) * HIDDEN].to_vec(),
                c[r * HIDDEN..(r + 1) * HIDDEN].to_vec(),
                p[r * Action::COUNT..(r + 1) * Action::COUNT].to_vec(),
            ]
        })
        .collect()
}

/// Plays one episode's recorded steps again from θ_0 with its inner steps (features and actions
/// fixed, dropout off): the windows as [`meta_gradients`] reads them, the episode's outer loss,
/// and each inner step's leaky slopes. The whole episode as a function of θ_0 and φ, for the
/// finite-difference check; `slopes` holds L_φ's slopes at given values, which makes that
/// function smooth where L_φ's gradient would jump.
#[allow(clippy::too_many_arguments)]
pub fn play_fixed(
    policy: &Policy,
    features: &[Vec<f32>],
    word: &[f32],
    actions: &[usize],
    advantages: &[f32],
    returns: &[f32],
    slopes: Option<&[LeakySlopes]>,
    ad: &Device,
) -> (Vec<PlayedWindow>, f64, Vec<LeakySlopes>) {
    let (adaptation, phi) = policy.adaptation().expect("an adaptive policy");
    let adapted = adapted_parameters(policy);
    let total_steps = actions.len();
    let mut state: StateAdjoint = [
        vec![0.0; HIDDEN],
        vec![0.0; HIDDEN],
        vec![0.0; Action::COUNT],
    ];
    let mut delta = EpisodeDelta::default();
    let mut windows = Vec::new();
    let mut used = Vec::new();
    let mut loss = 0.0f64;
    let mut copies = WeightCopies::default();
    let mut t0 = 0;
    while t0 < total_steps {
        let len = if delta.inner_steps < adaptation.steps {
            adaptation.window.min(total_steps - t0)
        } else {
            total_steps - t0
        };
        let [h, c, p] = state.clone();
        let played = PlayedWindow {
            window: Window {
                h,
                c,
                prev_probs: p,
                features: features[t0..t0 + len].to_vec(),
                word: word.to_vec(),
            },
            delta: delta.clone(),
            dropout: None,
            actions: actions[t0..t0 + len].to_vec(),
            advantages: advantages[t0..t0 + len].to_vec(),
            returns: returns[t0..t0 + len].to_vec(),
            adapted_after: len == adaptation.window
                && t0 + len < total_steps
                && delta.inner_steps < adaptation.steps,
        };
        let batch = batch_deltas(&[&delta], ad);
        let replayed = replay(
            policy,
            &[&played.window],
            &batch,
            len,
            Dropout::Off,
            None,
            ad,
            false,
        );
        loss += floats(window_loss(
            &replayed.logits,
            &replayed.values,
            &[&played],
            ad,
        ))[0] as f64;
        if played.adapted_after {
            let inner = inner_gradients(
                policy,
                phi,
                std::slice::from_ref(&played.window),
                &[&delta],
                Dropout::Off,
                slopes.map(|s| &s[used.len()]),
                ad,
                &mut copies,
            );
            delta.take_inner_step(&inner.grads, 0, adaptation.alpha, &adapted);
            used.push(inner.slopes);
        }
        state = [
            floats(replayed.end.h),
            floats(replayed.end.c),
            floats(replayed.end.prev_probs),
        ];
        windows.push(played);
        t0 += len;
    }
    (windows, loss, used)
}

/// The episodes' meta-gradients as a round's per-episode gradients (one optimiser step each):
/// a big weight's outer products stay factored, the rest stacked.
pub fn round_gradients(
    metas: &[MetaGradient],
    shapes: &HashMap<ParamId, Vec<usize>>,
) -> HashMap<ParamId, Gradient> {
    let n = metas.len();
    let mut out = HashMap::new();
    for (id, shape) in shapes {
        let len: usize = shape.iter().product();
        let low_rank = metas.iter().find_map(|m| match m.theta.by_param.get(id) {
            Some(HostDelta::LowRank { d_in, d_out, .. }) => Some((*d_in, *d_out)),
            _ => None,
        });
        let gradient = if let Some((d_in, d_out)) = low_rank {
            let mut offsets = vec![0usize];
            let (mut us, mut vs) = (Vec::new(), Vec::new());
            for m in metas {
                if let Some(HostDelta::LowRank { u, v, .. }) = m.theta.by_param.get(id) {
                    us.extend_from_slice(u);
                    vs.extend_from_slice(v);
                }
                offsets.push(us.len() / d_in);
            }
            let rows = us.len() / d_in;
            let mut xt = vec![0.0f32; d_in * rows];
            for (r, u) in us.chunks(d_in).enumerate() {
                for (i, &x) in u.iter().enumerate() {
                    xt[i * rows + r] = x;
                }
            }
            Gradient::Factored {
                xt,
                g: vs,
                offsets,
                d_in,
                d_out,
                scale: vec![1.0; n],
            }
        } else {
            let mut values = vec![0.0f32; n * len];
            for (e, m) in metas.iter().enumerate() {
                let part = match m.theta.by_param.get(id) {
                    Some(HostDelta::Dense { values, .. }) | Some(HostDelta::Bias(values)) => {
                        Some(values)
                    }
                    _ => m.phi.get(id),
                };
                if let Some(p) = part {
                    values[e * len..(e + 1) * len].copy_from_slice(p);
                }
            }
            Gradient::Stacked { values, steps: n }
        };
        out.insert(*id, gradient);
    }
    out
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::model::{Adaptation, ModelConfig, ModelKind};
    use burn::module::{Module, ModuleMapper, Param};

    const DV: usize = 8;
    const DW: usize = 5;

    fn randoms(n: usize, rng: &mut Rng, scale: f32) -> Vec<f32> {
        (0..n).map(|_| scale * rng.range(-1.0, 1.0)).collect()
    }

    struct Episode {
        features: Vec<Vec<f32>>,
        word: Vec<f32>,
        actions: Vec<usize>,
        advantages: Vec<f32>,
        returns: Vec<f32>,
    }

    /// 14 steps: two adapted windows and a short last one.
    fn episode() -> Episode {
        let mut rng = Rng::new(77);
        let steps = 14;
        Episode {
            features: (0..steps)
                .map(|_| randoms(CELLS * DV, &mut rng, 1.0))
                .collect(),
            word: randoms(DW, &mut rng, 1.0),
            actions: (0..steps).map(|_| rng.below(Action::COUNT)).collect(),
            advantages: randoms(steps, &mut rng, 1.0),
            returns: randoms(steps, &mut rng, 1.0),
        }
    }

    /// `ep` played by `policy` through [`play_fixed`].
    fn play(
        policy: &Policy,
        ep: &Episode,
        slopes: Option<&[LeakySlopes]>,
        ad: &Device,
    ) -> (Vec<PlayedWindow>, f64, Vec<LeakySlopes>) {
        play_fixed(
            policy,
            &ep.features,
            &ep.word,
            &ep.actions,
            &ep.advantages,
            &ep.returns,
            slopes,
            ad,
        )
    }

    fn outer_loss(policy: &Policy, ep: &Episode, slopes: &[LeakySlopes], ad: &Device) -> f64 {
        play(policy, ep, Some(slopes), ad).1
    }

    /// `policy` moved by `h · u` (u per parameter, formed).
    fn moved(policy: &Policy, u: &HashMap<ParamId, Vec<f32>>, h: f32) -> Policy {
        struct Move<'a>(&'a HashMap<ParamId, Vec<f32>>, f32);
        impl ModuleMapper for Move<'_> {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let Some(u) = self.0.get(&p.id) else {
                    return p;
                };
                let (u, h) = (u.clone(), self.1);
                p.map(|t| {
                    let shape = t.shape();
                    let device = t.device();
                    let v: Vec<f32> = floats(t).iter().zip(&u).map(|(&a, &b)| a + h * b).collect();
                    Tensor::from_data(TensorData::new(v, shape), &device)
                })
            }
        }
        policy.clone().map(&mut Move(u, h))
    }

    fn formed(m: &MetaGradient) -> HashMap<ParamId, Vec<f32>> {
        let mut out: HashMap<ParamId, Vec<f32>> = m
            .theta
            .by_param
            .iter()
            .map(|(id, d)| (*id, d.formed()))
            .collect();
        out.extend(m.phi.iter().map(|(id, g)| (*id, g.clone())));
        out
    }

    fn dot(a: &HashMap<ParamId, Vec<f32>>, b: &HashMap<ParamId, Vec<f32>>) -> f64 {
        a.iter()
            .filter_map(|(id, x)| b.get(id).map(|y| (x, y)))
            .map(|(x, y)| {
                x.iter()
                    .zip(y)
                    .map(|(&p, &q)| p as f64 * q as f64)
                    .sum::<f64>()
            })
            .sum()
    }

    /// Along random directions of θ_0 and of φ, the sweep's meta-gradient equals the central
    /// difference of the whole episode's outer loss (inner steps included); without the
    /// second-order terms it does not. The check holds L_φ's leaky slopes at the point's own
    /// values, so that the outer loss is smooth there (its derivative is the same).
    #[test]
    fn meta_gradient_matches_finite_differences() {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let mut config = ModelConfig::new(ModelKind::Ours, DV, DW);
        // α large enough that the inner steps' curvature shows in the outer loss (at α 3 the
        // second-order part is about 1% of the meta-gradient's norm).
        let alpha = 3.0;
        config.adaptation = Some(Adaptation {
            alpha,
            ..Adaptation::for_kind(ModelKind::Ours)
        });
        let policy = Policy::new(config, 21, &device);
        let ep = episode();
        let (windows, _, slopes) = play(&policy, &ep, None, &ad);
        assert_eq!(
            windows
                .iter()
                .map(|w| (w.actions.len(), w.adapted_after))
                .collect::<Vec<_>>(),
            [(6, true), (6, true), (2, false)]
        );
        let meta = |second_order| {
            let settings = MetaSettings {
                alpha,
                epsilon: META_EPSILON,
                second_order,
            };
            formed(&meta_gradients(&policy, std::slice::from_ref(&windows), settings, &ad)[0])
        };
        let exact = meta(SecondOrder::All);
        let first = meta(SecondOrder::Dropped);
        let phi_ids: Vec<ParamId> = parameter_shapes(policy.learned_loss.as_ref().unwrap())
            .into_keys()
            .collect();
        let mut rng = Rng::new(5);
        let h = 1e-2f32;
        let central = |u: &HashMap<ParamId, Vec<f32>>, h: f32| {
            let plus = outer_loss(&moved(&policy, u, h), &ep, &slopes, &ad);
            let minus = outer_loss(&moved(&policy, u, -h), &ep, &slopes, &ad);
            (plus - minus) / (2.0 * h as f64)
        };
        // (kind, tolerance): whole θ directions, φ directions, and θ directions with no
        // first-order part, which see the θ second-order terms alone; those are a hundredth of
        // the gradient here, and f32 rounding in the central differences leaves them a few per
        // cent of error (measured 2026-12-17: θ ≤ 3e-5, φ ≤ 3e-4, θ second-order ≤ 4e-2).
        let kinds = [("theta", 1e-3), ("phi", 1e-3), ("theta second-order", 0.1)];
        for dir in 0..15 {
            let (kind, tolerance) = kinds[dir % 3];
            let on_phi = kind == "phi";
            let second_only = kind == "theta second-order";
            // The meta-gradient (its second-order part for `second_only`) scaled elementwise at
            // random plus a random vector, normalised: the loss changes well above f32 rounding.
            let mut u: HashMap<ParamId, Vec<f32>> = HashMap::new();
            // In the parameters' order, so the directions are the same in every run.
            let mut ids: Vec<&ParamId> = exact.keys().collect();
            ids.sort_by_key(|id| id.val());
            for id in ids {
                let g = &exact[id];
                if phi_ids.contains(id) != on_phi {
                    continue;
                }
                let f = first.get(id);
                let v: Vec<f32> = g
                    .iter()
                    .enumerate()
                    .map(|(i, &x)| {
                        let x = if second_only {
                            x - f.map_or(0.0, |f| f[i])
                        } else {
                            x
                        };
                        x * rng.range(0.0, 2.0) + 1e-4 * rng.range(-1.0, 1.0)
                    })
                    .collect();
                u.insert(*id, v);
            }
            if second_only {
                // Remove the component along the first-order gradient.
                let along = dot(&u, &first) / dot(&first, &first);
                for (id, v) in u.iter_mut() {
                    if let Some(f) = first.get(id) {
                        v.iter_mut()
                            .zip(f)
                            .for_each(|(x, &y)| *x -= along as f32 * y);
                    }
                }
            }
            let norm = dot(&u, &u).sqrt() as f32;
            u.values_mut()
                .for_each(|v| v.iter_mut().for_each(|x| *x /= norm));
            // Richardson's extrapolation of two central differences (error O(h⁴)).
            // φ moves the loss less per unit step: a longer step keeps the difference above
            // rounding.
            let h = if on_phi { 2.0 * h } else { h };
            let fd = (4.0 * central(&u, h) - central(&u, 2.0 * h)) / 3.0;
            let along = dot(&exact, &u);
            let along_first = dot(&first, &u);
            let rel = (along - fd).abs() / fd.abs();
            let rel_first = (along_first - fd).abs() / fd.abs();
            eprintln!(
                "direction {dir} ({kind}): meta-gradient {along:.6e}, central difference {fd:.6e} \
                 (relative {rel:.1e}); first-order {along_first:.6e} (relative {rel_first:.1e})"
            );
            assert!(
                rel < tolerance,
                "direction {dir} ({kind}): meta-gradient {along} vs central difference {fd} (relative {rel:.2e})"
            );
            if kind != "theta" {
                assert!(
                    rel_first > 0.5,
                    "direction {dir} ({kind}): without the second-order terms the check must fail"
                );
            }
        }
    }

    /// On burn's wgpu backend the meta-gradient is flex's: the same small policy and fixed
    /// episode as above, at ours' own α, swept on both (2026-12-21 on Mesa's lavapipe: see the
    /// tolerance).
    #[test]
    #[ignore = "needs a wgpu adapter: scripts/test.sh runs it on Mesa's lavapipe (--backend wgpu-cpu)"]
    fn meta_gradient_on_wgpu_equals_flex() {
        let on = |device: Device| {
            let ad = device.clone().autodiff();
            let mut config = ModelConfig::new(ModelKind::Ours, DV, DW);
            let adaptation = Adaptation::for_kind(ModelKind::Ours);
            config.adaptation = Some(adaptation);
            let policy = Policy::new(config, 21, &device);
            let ep = episode();
            let (windows, _, _) = play(&policy, &ep, None, &ad);
            let settings = MetaSettings {
                alpha: adaptation.alpha,
                epsilon: META_EPSILON,
                second_order: SecondOrder::All,
            };
            let meta =
                formed(&meta_gradients(&policy, std::slice::from_ref(&windows), settings, &ad)[0]);
            // By the parameters' visiting order: the two policies' ids differ.
            crate::backend::tests::parameter_ids(&policy)
                .into_iter()
                .map(|id| meta.get(&id).cloned().unwrap_or_default())
                .collect::<Vec<_>>()
        };
        let flex = on(Device::flex());
        let gpu = on(crate::backend::backend_device("wgpu-cpu").expect("a software adapter"));
        assert_eq!(flex.len(), gpu.len());
        let mut worst = 0.0f32;
        for (k, (a, b)) in flex.iter().zip(&gpu).enumerate() {
            assert_eq!(a.len(), b.len(), "parameter {k}");
            if a.is_empty() {
                continue;
            }
            let d = crate::model::relative_difference(a, b);
            assert!(
                d < META_WGPU_TOLERANCE,
                "parameter {k}: the meta-gradients differ by {d}"
            );
            worst = worst.max(d);
        }
        eprintln!("wgpu against flex: meta-gradient {worst:e}");
    }

    /// The meta-gradient's largest difference between wgpu and flex, relative to its largest
    /// component, per parameter: about ten times the measured 2.3e-5 (2026-12-21 and again
    /// 2026-12-25 on Mesa's lavapipe; the finite differences of the second-order terms amplify
    /// the backends' rounding).
    const META_WGPU_TOLERANCE: f32 = 3e-4;
}
