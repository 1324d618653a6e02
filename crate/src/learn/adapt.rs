//! SAVN's inner loop (docs/ADAPTIVE.md §2, §5): after each window of 6 steps of an episode that
//! is still running, one plain SGD step on the learned loss, θ_{k+1} = θ_k − α·∇_θ L_φ(H_k), at
//! most 4 per episode; the critic and φ are not adapted. Each episode keeps its own
//! θ_k = θ_0 + Δ ([`EpisodeDelta`]); a batch of episodes still runs one product with θ_0 per
//! linear map ([`BatchDeltas`]).
//!
//! The inner gradient comes from a replay: the window's 6 steps run again from the recurrent
//! state it started from (an input, not a function of θ_k, as SAVN takes it), through the tape,
//! with the episode's current Δ; L_φ of the replayed H is differentiated. The replay is the
//! same code natively and in wasm, so both adapt alike.

use crate::model::{
    learned_loss_with_slopes, BatchDeltas, Dropout, LeakySlopes, LearnedLoss, Policy, Recurrent,
    RowDelta, CELLS, HIDDEN, WINDOW,
};
use crate::rules::Action;
use crate::tape::{Gradient, InputTape, WeightCopies};
use burn::module::{ModuleVisitor, Param, ParamId};
use burn::prelude::*;
use burn::tensor::activation::softmax;
use burn::tensor::TensorData;
use std::collections::{HashMap, HashSet};

/// One parameter's Δ = θ_k − θ_0 for one episode, on the host.
#[derive(Clone, Debug, PartialEq)]
pub enum HostDelta {
    /// A weight's Δ, formed: [d_in, d_out] row-major.
    Dense {
        values: Vec<f32>,
        d_in: usize,
        d_out: usize,
    },
    /// A weight's Δ = Uᵀ·V as its outer products: `u` [R, d_in], `v` [R, d_out].
    LowRank {
        u: Vec<f32>,
        v: Vec<f32>,
        d_in: usize,
        d_out: usize,
    },
    /// A bias's Δ.
    Bias(Vec<f32>),
}

impl HostDelta {
    fn rank(&self) -> usize {
        match self {
            HostDelta::LowRank { u, d_in, .. } => u.len() / d_in,
            _ => 0,
        }
    }

    fn zero_like(&self) -> HostDelta {
        match self {
            HostDelta::Dense {
                values,
                d_in,
                d_out,
            } => HostDelta::Dense {
                values: vec![0.0; values.len()],
                d_in: *d_in,
                d_out: *d_out,
            },
            HostDelta::Bias(v) => HostDelta::Bias(vec![0.0; v.len()]),
            HostDelta::LowRank { d_in, d_out, .. } => HostDelta::LowRank {
                u: Vec::new(),
                v: Vec::new(),
                d_in: *d_in,
                d_out: *d_out,
            },
        }
    }

    /// ‖Δ‖²; for Uᵀ·V, Σ_ij (U·Uᵀ)_ij (V·Vᵀ)_ij over the Gram matrices' upper triangles
    /// (symmetric). An adaptive round's meta-gradient takes the norm of every adjoint it steps
    /// along, whose rank reaches ~100: with scalar f64 dots over both triangles this took 8% of
    /// a round.
    fn squared_norm(&self) -> f64 {
        match self {
            HostDelta::Dense { values, .. } | HostDelta::Bias(values) => dot(values, values),
            HostDelta::LowRank { u, v, d_in, d_out } => {
                let (ur, vr): (Vec<&[f32]>, Vec<&[f32]>) =
                    (u.chunks(*d_in).collect(), v.chunks(*d_out).collect());
                let mut sum = 0.0;
                for i in 0..ur.len() {
                    sum += dot(ur[i], ur[i]) * dot(vr[i], vr[i]);
                    for j in i + 1..ur.len() {
                        sum += 2.0 * dot(ur[i], ur[j]) * dot(vr[i], vr[j]);
                    }
                }
                sum
            }
        }
    }

    /// Δ formed as a matrix [d_in, d_out] (or the bias vector), for tests and diagnostics.
    pub fn formed(&self) -> Vec<f32> {
        match self {
            HostDelta::Dense { values, .. } | HostDelta::Bias(values) => values.clone(),
            HostDelta::LowRank { u, v, d_in, d_out } => {
                let mut out = vec![0.0f32; d_in * d_out];
                for (ur, vr) in u.chunks(*d_in).zip(v.chunks(*d_out)) {
                    for (i, &a) in ur.iter().enumerate() {
                        for (o, &b) in vr.iter().enumerate() {
                            out[i * d_out + o] += a * b;
                        }
                    }
                }
                out
            }
        }
    }
}

/// Σ a_k·b_k: products summed in 16 f32 lanes (which the compiler vectorises) over chunks of
/// 256, each chunk's sum added in f64.
fn dot(a: &[f32], b: &[f32]) -> f64 {
    const LANES: usize = 16;
    let mut total = 0.0f64;
    for (ca, cb) in a.chunks(256).zip(b.chunks(256)) {
        let mut lanes = [0.0f32; LANES];
        let (mut xa, mut xb) = (ca.chunks_exact(LANES), cb.chunks_exact(LANES));
        for (x, y) in (&mut xa).zip(&mut xb) {
            for l in 0..LANES {
                lanes[l] += x[l] * y[l];
            }
        }
        total += lanes.iter().map(|&v| v as f64).sum::<f64>();
        for (&x, &y) in xa.remainder().iter().zip(xb.remainder()) {
            total += x as f64 * y as f64;
        }
    }
    total
}

/// One episode's adapted parameters θ_k = θ_0 + Δ, and how many inner steps made them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeDelta {
    pub by_param: HashMap<ParamId, HostDelta>,
    pub inner_steps: usize,
}

impl EpisodeDelta {
    /// ‖θ_k − θ_0‖ over every adapted parameter (a low-rank Δ through its Gram matrices, never
    /// formed).
    pub fn norm(&self) -> f32 {
        self.by_param
            .values()
            .map(HostDelta::squared_norm)
            .sum::<f64>()
            .sqrt() as f32
    }

    /// self += scale · other; a low-rank part's products join self's, scaled.
    pub fn add_scaled(&mut self, other: &EpisodeDelta, scale: f32) {
        for (id, d) in &other.by_param {
            let entry = self.by_param.entry(*id).or_insert_with(|| d.zero_like());
            match (entry, d) {
                (HostDelta::Dense { values: a, .. }, HostDelta::Dense { values: b, .. })
                | (HostDelta::Bias(a), HostDelta::Bias(b)) => {
                    a.iter_mut().zip(b).for_each(|(x, &y)| *x += scale * y)
                }
                (HostDelta::LowRank { u, v, .. }, HostDelta::LowRank { u: ou, v: ov, .. }) => {
                    u.extend_from_slice(ou);
                    v.extend(ov.iter().map(|&x| scale * x));
                }
                _ => panic!("one parameter in two forms"),
            }
        }
    }

    /// One inner step, SAVN's SGD step on L_φ (docs/ADAPTIVE.md §2): Δ −= α × episode `e`'s
    /// step of `grads` (as [`InputTape::episode_gradients`] gives them) over the adapted
    /// parameters `shapes`, counted.
    pub fn take_inner_step(
        &mut self,
        grads: &HashMap<ParamId, Gradient>,
        e: usize,
        alpha: f32,
        shapes: &HashMap<ParamId, Vec<usize>>,
    ) {
        self.add_gradient(grads, e, -alpha, shapes);
        self.inner_steps += 1;
    }

    /// self += scale × episode `e`'s step of each gradient in `grads`, for the parameters in
    /// `shapes` (a formed gradient adds to a formed Δ; a factored one's outer products join).
    pub fn add_gradient(
        &mut self,
        grads: &HashMap<ParamId, Gradient>,
        e: usize,
        scale: f32,
        shapes: &HashMap<ParamId, Vec<usize>>,
    ) {
        for (id, g) in grads {
            let Some(shape) = shapes.get(id) else {
                continue;
            };
            match g {
                Gradient::Stacked { values, steps } => {
                    let len = values.len() / steps;
                    let step = &values[e * len..(e + 1) * len];
                    let entry = self.by_param.entry(*id).or_insert_with(|| match shape[..] {
                        [d_in, d_out] => HostDelta::Dense {
                            values: vec![0.0; d_in * d_out],
                            d_in,
                            d_out,
                        },
                        _ => HostDelta::Bias(vec![0.0; len]),
                    });
                    match entry {
                        HostDelta::Dense { values, .. } | HostDelta::Bias(values) => values
                            .iter_mut()
                            .zip(step)
                            .for_each(|(d, &gv)| *d += scale * gv),
                        HostDelta::LowRank { .. } => panic!("a formed gradient for a low-rank Δ"),
                    }
                }
                Gradient::Factored {
                    xt,
                    g,
                    offsets,
                    d_in,
                    d_out,
                    scale: step_scale,
                } => {
                    let n = offsets[offsets.len() - 1];
                    let entry = self
                        .by_param
                        .entry(*id)
                        .or_insert_with(|| HostDelta::LowRank {
                            u: Vec::new(),
                            v: Vec::new(),
                            d_in: *d_in,
                            d_out: *d_out,
                        });
                    let HostDelta::LowRank { u, v, .. } = entry else {
                        panic!("a factored gradient for a formed Δ");
                    };
                    let factor = scale * step_scale[e];
                    for r in offsets[e]..offsets[e + 1] {
                        u.extend((0..*d_in).map(|i| xt[i * n + r]));
                        v.extend(g[r * d_out..(r + 1) * d_out].iter().map(|&x| factor * x));
                    }
                }
            }
        }
    }

    /// The parameters of `keep` only.
    pub fn restricted(&self, keep: &HashMap<ParamId, Vec<usize>>) -> EpisodeDelta {
        EpisodeDelta {
            by_param: self
                .by_param
                .iter()
                .filter(|(id, _)| keep.contains_key(id))
                .map(|(id, d)| (*id, d.clone()))
                .collect(),
            inner_steps: self.inner_steps,
        }
    }
}

/// The batch form of the rows' deltas (row b is `rows[b]`); parameters a row has not adapted
/// are zero in that row.
pub fn batch_deltas(rows: &[&EpisodeDelta], device: &Device) -> BatchDeltas {
    let b = rows.len();
    let mut ids: Vec<ParamId> = Vec::new();
    let mut seen = HashSet::new();
    for r in rows {
        for id in r.by_param.keys() {
            if seen.insert(*id) {
                ids.push(*id);
            }
        }
    }
    let mut by_param = HashMap::new();
    for id in ids {
        let example = rows
            .iter()
            .find_map(|r| r.by_param.get(&id))
            .expect("the id came from a row");
        let delta = match *example {
            HostDelta::Dense { d_in, d_out, .. } => {
                let mut all = vec![0.0f32; b * d_in * d_out];
                for (k, r) in rows.iter().enumerate() {
                    if let Some(HostDelta::Dense { values, .. }) = r.by_param.get(&id) {
                        all[k * d_in * d_out..(k + 1) * d_in * d_out].copy_from_slice(values);
                    }
                }
                RowDelta::Dense(Tensor::from_data(
                    TensorData::new(all, [b, d_in, d_out]),
                    device,
                ))
            }
            HostDelta::Bias(ref v) => {
                let n = v.len();
                let mut all = vec![0.0f32; b * n];
                for (k, r) in rows.iter().enumerate() {
                    if let Some(HostDelta::Bias(values)) = r.by_param.get(&id) {
                        all[k * n..(k + 1) * n].copy_from_slice(values);
                    }
                }
                RowDelta::Bias(Tensor::from_data(TensorData::new(all, [b, n]), device))
            }
            HostDelta::LowRank { d_in, d_out, .. } => {
                let rank = rows
                    .iter()
                    .filter_map(|r| r.by_param.get(&id))
                    .map(HostDelta::rank)
                    .max()
                    .unwrap_or(0)
                    .max(1);
                let mut u = vec![0.0f32; b * rank * d_in];
                let mut v = vec![0.0f32; b * rank * d_out];
                for (k, r) in rows.iter().enumerate() {
                    if let Some(HostDelta::LowRank { u: ru, v: rv, .. }) = r.by_param.get(&id) {
                        u[k * rank * d_in..k * rank * d_in + ru.len()].copy_from_slice(ru);
                        v[k * rank * d_out..k * rank * d_out + rv.len()].copy_from_slice(rv);
                    }
                }
                RowDelta::LowRank {
                    u: Tensor::from_data(TensorData::new(u, [b, rank, d_in]), device),
                    v: Tensor::from_data(TensorData::new(v, [b, rank, d_out]), device),
                }
            }
        };
        by_param.insert(id, delta);
    }
    BatchDeltas { by_param }
}

/// Every parameter of a module, with its shape.
pub fn parameter_shapes<M: Module>(module: &M) -> HashMap<ParamId, Vec<usize>> {
    struct Shapes(HashMap<ParamId, Vec<usize>>);
    impl ModuleVisitor for Shapes {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            self.0.insert(p.id, p.val().dims().to_vec());
        }
    }
    let mut shapes = Shapes(HashMap::new());
    module.visit(&mut shapes);
    shapes.0
}

/// The parameters the inner steps adapt, with their shapes: every parameter of the policy but
/// the critic's and φ's.
pub fn adapted_parameters(policy: &Policy) -> HashMap<ParamId, Vec<usize>> {
    let mut shapes = parameter_shapes(policy);
    shapes.remove(&policy.critic.weight.id);
    shapes.remove(&policy.critic.bias.id);
    if let Some(phi) = &policy.learned_loss {
        for id in parameter_shapes(phi).keys() {
            shapes.remove(id);
        }
    }
    shapes
}

/// A window to replay: the recurrent state it started from (one row), and each of its 6 steps'
/// features [49 × d_v] and the target's word vector.
#[derive(Clone, Debug)]
pub struct Window {
    pub h: Vec<f32>,
    pub c: Vec<f32>,
    pub prev_probs: Vec<f32>,
    pub features: Vec<Vec<f32>>,
    pub word: Vec<f32>,
}

/// A replay's outputs, per step and at the end.
pub struct Replayed {
    /// [B, T, 518]: each step's [h_t, π_t], L_φ's input.
    pub rows: Tensor<3>,
    pub logits: Vec<Tensor<2>>,
    pub values: Vec<Tensor<2>>,
    /// The state the windows started from (autodiff leaves when asked for) and ended in.
    pub start: Recurrent,
    pub end: Recurrent,
}

/// Replays `steps` steps of each window (one per batch row) from its start state, at the rows'
/// θ_0 + Δ, on `device`; with `start_leaves`, the start state's tensors are autodiff leaves
/// (for the gradient with respect to the carried-in state).
#[allow(clippy::too_many_arguments)]
pub fn replay(
    policy: &Policy,
    windows: &[&Window],
    deltas: &BatchDeltas,
    steps: usize,
    mut dropout: Dropout,
    mut tape: Option<&mut InputTape>,
    device: &Device,
    start_leaves: bool,
) -> Replayed {
    let b = windows.len();
    let dv = policy.config.feature_dim;
    let stack = |f: &dyn Fn(&Window) -> &[f32], width: usize| {
        let mut v = Vec::with_capacity(b * width);
        for w in windows {
            v.extend_from_slice(f(w));
        }
        Tensor::<2>::from_data(TensorData::new(v, [b, width]), device)
    };
    let leaf = |t: Tensor<2>| if start_leaves { t.require_grad() } else { t };
    let start = Recurrent {
        h: leaf(stack(&|w| &w.h, HIDDEN)),
        c: leaf(stack(&|w| &w.c, HIDDEN)),
        prev_probs: leaf(stack(&|w| &w.prev_probs, Action::COUNT)),
    };
    let words = stack(&|w| &w.word, policy.config.word_dim);
    let mut state = start.clone();
    let (mut rows, mut logits, mut values) = (Vec::new(), Vec::new(), Vec::new());
    for t in 0..steps {
        let mut f = Vec::with_capacity(b * CELLS * dv);
        for w in windows {
            f.extend_from_slice(&w.features[t]);
        }
        let feats = Tensor::<3>::from_data(TensorData::new(f, [b, CELLS, dv]), device);
        let drop = dropout.reborrow();
        let out = policy.step_adapted(
            feats,
            words.clone(),
            &state,
            drop,
            tape.as_deref_mut(),
            deltas,
        );
        let probs = softmax(out.logits.clone(), 1);
        rows.push(Tensor::cat(vec![out.state.h.clone(), probs], 1).unsqueeze_dim::<3>(1));
        logits.push(out.logits);
        values.push(out.value);
        state = out.state;
    }
    Replayed {
        rows: Tensor::cat(rows, 1),
        logits,
        values,
        start,
        end: state,
    }
}

/// The replay's result: each episode's gradient of L_φ (one step per window, in order), each
/// window's L_φ, and the leaky slopes it was evaluated with.
pub struct InnerGradients {
    pub grads: HashMap<ParamId, Gradient>,
    pub losses: Vec<f32>,
    pub slopes: LeakySlopes,
}

/// ∇_θ L_φ(H) of each window, at each episode's current θ_k (`deltas`, one per window): the
/// windows replayed as one batch through the tape on the autodiff device `ad`, with the masks
/// of `dropout` (one stream per window, cloned at its start; `Dropout::Off` at test time).
/// `slopes` holds L_φ's leaky slopes fixed (the finite-difference check); `None` takes them at
/// the point, as L_φ itself does. The tape reads and keeps the weight copies of `copies`, which
/// must be `policy`'s.
#[allow(clippy::too_many_arguments)]
pub fn inner_gradients(
    policy: &Policy,
    loss: &LearnedLoss,
    windows: &[Window],
    deltas: &[&EpisodeDelta],
    dropout: Dropout,
    slopes: Option<&LeakySlopes>,
    ad: &Device,
    copies: &mut WeightCopies,
) -> InnerGradients {
    let b = windows.len();
    let batch = batch_deltas(deltas, ad);
    let mut tape = InputTape::with_copies(std::mem::take(copies));
    let refs: Vec<&Window> = windows.iter().collect();
    let played = replay(
        policy,
        &refs,
        &batch,
        WINDOW,
        dropout,
        Some(&mut tape),
        ad,
        false,
    );
    let (weights, biases) = loss.constant().tensors();
    let (per_window, slopes) = learned_loss_with_slopes(played.rows, weights, biases, slopes);
    let losses = per_window
        .clone()
        .into_data()
        .try_to_vec::<f32>()
        .expect("f32 loss");
    let mut raw = per_window.sum().backward();
    *copies = tape.take_copies();
    let grads = tape.episode_gradients(&mut raw, b);
    InnerGradients {
        grads,
        losses,
        slopes,
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::model::{Adaptation, ModelConfig, ModelKind};
    use crate::rng::Rng;

    const DV: usize = 8;
    const DW: usize = 5;

    fn adaptive_policy(kind: ModelKind, device: &Device) -> Policy {
        let mut config = ModelConfig::new(kind, DV, DW);
        config.adaptation = Some(Adaptation::for_kind(kind));
        Policy::new(config, 5, device)
    }

    fn randoms(n: usize, seed: u64) -> Vec<f32> {
        let mut rng = Rng::new(seed);
        (0..n).map(|_| rng.range(-1.0, 1.0)).collect()
    }

    fn window(seed: u64) -> Window {
        Window {
            h: randoms(HIDDEN, seed).iter().map(|v| v * 0.5).collect(),
            c: randoms(HIDDEN, seed + 1),
            prev_probs: vec![1.0 / 6.0; Action::COUNT],
            features: (0..WINDOW)
                .map(|t| randoms(CELLS * DV, seed * 10 + t as u64))
                .collect(),
            word: randoms(DW, seed + 2),
        }
    }

    /// θ_0 + Δ formed into a policy of its own, as if the episode's weights were copied.
    fn materialised(policy: &Policy, delta: &EpisodeDelta) -> Policy {
        struct AddDelta<'a>(&'a EpisodeDelta);
        impl burn::module::ModuleMapper for AddDelta<'_> {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let Some(d) = self.0.by_param.get(&p.id) else {
                    return p;
                };
                let formed = d.formed();
                p.map(|t| {
                    let shape = t.shape();
                    let device = t.device();
                    t + Tensor::from_data(TensorData::new(formed.clone(), shape), &device)
                })
            }
        }
        policy.clone().map(&mut AddDelta(delta))
    }

    /// The policy's parameters as autodiff leaves on `ad`.
    fn tracked(policy: &Policy, ad: &Device) -> Policy {
        struct Leaves<'a>(&'a Device);
        impl burn::module::ModuleMapper for Leaves<'_> {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let device = self.0.clone();
                p.map(move |t| Tensor::from_data(t.into_data(), &device).require_grad())
            }
        }
        policy.clone().map(&mut Leaves(ad))
    }

    fn floats<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn a_low_rank_deltas_norm_equals_the_formed_matrixs() {
        // Rank 37 (over the dot's chunks and lanes, with remainders), against Δ formed.
        let (r, d_in, d_out) = (37, 301, 130);
        let delta = HostDelta::LowRank {
            u: randoms(r * d_in, 3),
            v: randoms(r * d_out, 4),
            d_in,
            d_out,
        };
        let formed: f64 = delta.formed().iter().map(|&x| x as f64 * x as f64).sum();
        let got = delta.squared_norm();
        assert!(
            (got - formed).abs() <= 1e-5 * formed,
            "{got} against {formed}"
        );
        let dense = HostDelta::Bias(randoms(1000, 5));
        let want: f64 = randoms(1000, 5).iter().map(|&x| x as f64 * x as f64).sum();
        assert!((dense.squared_norm() - want).abs() <= 1e-6 * want);
    }

    /// The premise of an inner step's replay: the window replayed through the tape, on the
    /// autodiff device, computes the played (plain) steps' numbers to rounding (not bit for bit:
    /// the tape multiplies by its own weight copies, laid out for backward), so the gradient is
    /// taken where the episode played.
    #[test]
    fn a_taped_adapted_step_equals_the_plain_step_to_rounding() {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        // Every kind `train --adapt` accepts (Scene Prior and the detector kinds train
        // non-adaptive).
        let adaptive = ModelKind::ALL
            .into_iter()
            .filter(|&k| k != ModelKind::ScenePrior && !k.uses_detections());
        for kind in adaptive {
            let policy = adaptive_policy(kind, &device);
            let phi = policy.learned_loss.as_ref().unwrap();
            let windows: Vec<Window> = (0..3).map(|e| window(7 + e)).collect();
            let refs: Vec<&Window> = windows.iter().collect();
            // θ_0 for every row, then each row's own θ_1 after one inner step (α large enough
            // that Δ moves the outputs).
            let mut deltas = vec![EpisodeDelta::default(); 3];
            for adapted in [false, true] {
                if adapted {
                    let rows: Vec<&EpisodeDelta> = deltas.iter().collect();
                    let inner = inner_gradients(
                        &policy,
                        phi,
                        &windows,
                        &rows,
                        Dropout::Off,
                        None,
                        &ad,
                        &mut WeightCopies::default(),
                    );
                    let shapes = adapted_parameters(&policy);
                    for (e, d) in deltas.iter_mut().enumerate() {
                        d.take_inner_step(&inner.grads, e, 0.05, &shapes);
                    }
                }
                let rows: Vec<&EpisodeDelta> = deltas.iter().collect();
                let plain = replay(
                    &policy,
                    &refs,
                    &batch_deltas(&rows, &device),
                    WINDOW,
                    Dropout::Off,
                    None,
                    &device,
                    false,
                );
                let mut tape = InputTape::default();
                let taped = replay(
                    &policy,
                    &refs,
                    &batch_deltas(&rows, &ad),
                    WINDOW,
                    Dropout::Off,
                    Some(&mut tape),
                    &ad,
                    false,
                );
                for (t, (p, q)) in plain.logits.iter().zip(&taped.logits).enumerate() {
                    let relative = crate::model::relative_difference(
                        &floats(p.clone()),
                        &floats(q.clone().inner()),
                    );
                    assert!(
                        relative < 1e-5,
                        "{kind:?}, adapted {adapted}, step {t}: {relative}"
                    );
                }
            }
        }
    }

    /// Two inner steps on three episodes with their own windows, in the batch's low-rank form,
    /// then one more window: its outputs equal each episode's materialised copy θ_0 + Δ run
    /// alone, and so does each step's gradient (plain autodiff on the copy).
    #[test]
    fn low_rank_adapted_batch_equals_materialised_copies() {
        let ad = Device::flex().autodiff();
        for kind in [ModelKind::Ours, ModelKind::Baseline] {
            let policy = adaptive_policy(kind, &Device::flex());
            let phi = policy.learned_loss.as_ref().unwrap();
            let adapted = adapted_parameters(&policy);
            // α large enough that Δ changes the outputs visibly.
            let alpha = 0.05;
            let mut deltas = vec![EpisodeDelta::default(); 3];
            // One set of weight copies across both rounds' tapes, as the callers keep them.
            let mut copies = WeightCopies::default();
            for round in 0..2u64 {
                let windows: Vec<Window> = (0..3).map(|e| window(100 * round + e)).collect();
                let refs: Vec<&EpisodeDelta> = deltas.iter().collect();
                let inner = inner_gradients(
                    &policy,
                    phi,
                    &windows,
                    &refs,
                    Dropout::Off,
                    None,
                    &ad,
                    &mut copies,
                );
                // Each episode's gradient against plain autodiff on its materialised copy.
                for (e, w) in windows.iter().enumerate() {
                    let copy = tracked(&materialised(&policy, &deltas[e]), &ad);
                    let mut state = Recurrent {
                        h: Tensor::from_data(TensorData::new(w.h.clone(), [1, HIDDEN]), &ad),
                        c: Tensor::from_data(TensorData::new(w.c.clone(), [1, HIDDEN]), &ad),
                        prev_probs: Tensor::from_data(
                            TensorData::new(w.prev_probs.clone(), [1, Action::COUNT]),
                            &ad,
                        ),
                    };
                    let mut rows = Vec::new();
                    for t in 0..WINDOW {
                        let out = copy.step(
                            Tensor::from_data(
                                TensorData::new(w.features[t].clone(), [1, CELLS, DV]),
                                &ad,
                            ),
                            Tensor::from_data(TensorData::new(w.word.clone(), [1, DW]), &ad),
                            &state,
                            None,
                        );
                        rows.push(
                            Tensor::cat(vec![out.state.h.clone(), softmax(out.logits, 1)], 1)
                                .unsqueeze_dim::<3>(1),
                        );
                        state = out.state;
                    }
                    let l = copy
                        .learned_loss
                        .as_ref()
                        .unwrap()
                        .constant()
                        .forward(Tensor::cat(rows, 1));
                    let lv = floats(l.clone())[0];
                    assert!(
                        (lv - inner.losses[e]).abs() < 1e-5 * lv.abs().max(1.0),
                        "{kind:?} round {round} episode {e}: L_phi {lv} vs {}",
                        inner.losses[e]
                    );
                    let grads = l.sum().backward();
                    let plain = burn::optim::GradientsParams::from_grads(grads, &copy);
                    for (id, shape) in &adapted {
                        let want: Vec<f32> = match shape.len() {
                            2 => plain.get::<2>(*id).map(floats).unwrap_or_default(),
                            _ => plain.get::<1>(*id).map(floats).unwrap_or_default(),
                        };
                        let got = inner
                            .grads
                            .get(id)
                            .map(|g| g.dense_step(e))
                            .unwrap_or_default();
                        if want.is_empty() {
                            assert!(
                                got.iter().all(|&v| v == 0.0),
                                "{kind:?}: {id:?} has no gradient"
                            );
                            continue;
                        }
                        let diff = crate::model::relative_difference(&want, &got);
                        assert!(
                            diff < 1e-4,
                            "{kind:?} round {round} episode {e} {id:?} {shape:?}: {diff}"
                        );
                    }
                }
                for (e, d) in deltas.iter_mut().enumerate() {
                    d.take_inner_step(&inner.grads, e, alpha, &adapted);
                }
            }
            assert!(deltas.iter().all(|d| d.inner_steps == 2 && d.norm() > 0.0));
            // The LSTM's big weights stayed low-rank: 2 windows × 6 steps = rank 12.
            let w_ih = &deltas[0].by_param[&policy.lstm.w_ih.id];
            assert!(matches!(w_ih, HostDelta::LowRank { .. }) && w_ih.rank() == 12);
            assert!(!deltas[0].by_param.contains_key(&policy.critic.weight.id));

            // One step of the adapted batch against each materialised copy alone.
            let device = Device::flex();
            let refs: Vec<&EpisodeDelta> = deltas.iter().collect();
            let batch = batch_deltas(&refs, &device);
            let w: Vec<Window> = (0..3).map(|e| window(900 + e)).collect();
            let t2 = |f: &dyn Fn(&Window) -> Vec<f32>, width: usize| {
                Tensor::<2>::from_data(
                    TensorData::new(w.iter().flat_map(f).collect::<Vec<f32>>(), [3, width]),
                    &device,
                )
            };
            let state = Recurrent {
                h: t2(&|x| x.h.clone(), HIDDEN),
                c: t2(&|x| x.c.clone(), HIDDEN),
                prev_probs: t2(&|x| x.prev_probs.clone(), Action::COUNT),
            };
            let feats = Tensor::<3>::from_data(
                TensorData::new(
                    w.iter()
                        .flat_map(|x| x.features[0].clone())
                        .collect::<Vec<f32>>(),
                    [3, CELLS, DV],
                ),
                &device,
            );
            let words = t2(&|x| x.word.clone(), DW);
            let together = policy.step_adapted(
                feats.clone(),
                words.clone(),
                &state,
                Dropout::Off,
                None,
                &batch,
            );
            let base = policy.step(feats.clone(), words.clone(), &state, None);
            let (lt, ht) = (floats(together.logits), floats(together.state.h));
            assert!(
                crate::model::relative_difference(&floats(base.logits), &lt) > 1e-4,
                "{kind:?}: the deltas change nothing"
            );
            for e in 0..3 {
                let alone = materialised(&policy, &deltas[e]).step(
                    feats.clone().narrow(0, e, 1),
                    words.clone().narrow(0, e, 1),
                    &state.rows(&[e]),
                    None,
                );
                let la = floats(alone.logits);
                let ha = floats(alone.state.h);
                let n = Action::COUNT;
                for (j, (&x, &y)) in la.iter().zip(&lt[e * n..(e + 1) * n]).enumerate() {
                    assert!(
                        (x - y).abs() < 1e-5,
                        "{kind:?} episode {e} logit {j}: {x} vs {y}"
                    );
                }
                for (j, (&x, &y)) in ha.iter().zip(&ht[e * HIDDEN..(e + 1) * HIDDEN]).enumerate() {
                    assert!(
                        (x - y).abs() < 1e-5,
                        "{kind:?} episode {e} h {j}: {x} vs {y}"
                    );
                }
            }
        }
    }
}
