//! The parameter tape of a training rollout: every linear map of a policy step multiplies by an
//! untracked copy of its weights and adds a zero "probe" leaf, so that backward computes only
//! the inputs' gradients; after it each probe holds its output gradient G, and each weight's
//! gradient is Xᵀ·G over the rows that used it. The same rows grouped by episode give each
//! episode's gradient at no extra arithmetic: the paper's rounds (12 optimiser steps, one per
//! episode, each with that episode's own gradient) need exactly those.
//!
//! Why untracked copies: `Tensor::detach` in burn 0.22 keeps a leaf's `require_grad`, so a
//! detached parameter still gets a full gradient computed and thrown away; `inner()` makes a
//! constant of it for the graph.

use burn::module::{Param, ParamId};
use burn::prelude::*;
use std::collections::HashMap;

/// A parameter's gradient for one update.
#[derive(Clone, Debug)]
pub enum Gradient {
    /// `steps` gradients of the parameter's size, stacked (steps × len values).
    Stacked { values: Vec<f32>, steps: usize },
    /// A weight [d_in, d_out]'s per-step gradients as products: step e's gradient is
    /// `scale[e] · Σ_{r ∈ rows[e]} x_r ⊗ g_r`, with `xt` the inputs transposed ([d_in, N]) and
    /// `g` the output gradients ([N, d_out]); `offsets` (steps + 1) bound each step's rows.
    Factored {
        xt: Vec<f32>,
        g: Vec<f32>,
        offsets: Vec<usize>,
        d_in: usize,
        d_out: usize,
        scale: Vec<f32>,
    },
}

impl Gradient {
    pub fn steps(&self) -> usize {
        match self {
            Gradient::Stacked { steps, .. } => *steps,
            Gradient::Factored { offsets, .. } => offsets.len() - 1,
        }
    }

    /// Each step's squared norm.
    pub fn squared_norms(&self) -> Vec<f64> {
        match self {
            Gradient::Stacked { values, steps } => {
                let len = values.len() / steps;
                values
                    .chunks(len)
                    .map(|c| c.iter().map(|&v| v as f64 * v as f64).sum())
                    .collect()
            }
            Gradient::Factored {
                xt,
                g,
                offsets,
                d_in,
                d_out,
                scale,
            } => {
                let n = offsets[offsets.len() - 1];
                offsets
                    .windows(2)
                    .zip(scale)
                    .map(|(w, &s)| {
                        let (a, m) = (w[0], w[1] - w[0]);
                        // The episode's Gram matrices of inputs and of output gradients.
                        let mut gram_x = vec![0.0f64; m * m];
                        for i in 0..*d_in {
                            let row = &xt[i * n + a..i * n + a + m];
                            for (r, &xr) in row.iter().enumerate() {
                                for (q, &xq) in row.iter().enumerate() {
                                    gram_x[r * m + q] += xr as f64 * xq as f64;
                                }
                            }
                        }
                        let mut sum = 0.0;
                        for r in 0..m {
                            let gr = &g[(a + r) * d_out..(a + r + 1) * d_out];
                            for q in 0..m {
                                let gq = &g[(a + q) * d_out..(a + q + 1) * d_out];
                                let g_dot: f64 =
                                    gr.iter().zip(gq).map(|(&u, &v)| u as f64 * v as f64).sum();
                                sum += gram_x[r * m + q] * g_dot;
                            }
                        }
                        sum * (s as f64) * (s as f64)
                    })
                    .collect()
            }
        }
    }

    /// Step `k`'s gradient, formed (for tests and diagnostics; the optimiser never forms a
    /// factored one).
    pub fn dense_step(&self, k: usize) -> Vec<f32> {
        match self {
            Gradient::Stacked { values, steps } => {
                let len = values.len() / steps;
                values[k * len..(k + 1) * len].to_vec()
            }
            Gradient::Factored {
                xt,
                g,
                offsets,
                d_in,
                d_out,
                scale,
            } => {
                let n = offsets[offsets.len() - 1];
                let mut out = vec![0.0f32; d_in * d_out];
                for r in offsets[k]..offsets[k + 1] {
                    for i in 0..*d_in {
                        let a = xt[i * n + r] * scale[k];
                        for j in 0..*d_out {
                            out[i * d_out + j] += a * g[r * d_out + j];
                        }
                    }
                }
                out
            }
        }
    }

    /// Multiplies step e's gradient by `factors[e]`.
    pub fn scale(&mut self, factors: &[f32]) {
        match self {
            Gradient::Stacked { values, steps } => {
                let len = values.len() / *steps;
                for (c, &f) in values.chunks_mut(len).zip(factors) {
                    c.iter_mut().for_each(|v| *v *= f);
                }
            }
            Gradient::Factored { scale, .. } => {
                scale.iter_mut().zip(factors).for_each(|(s, &f)| *s *= f)
            }
        }
    }
}

/// One probe and the inputs that feed its output: `y = Σ_k x_k·W_k (+ b) + probe`.
struct Record {
    probe: Tensor<2>,
    /// (weight id, untracked input [N, d_in]).
    inputs: Vec<(ParamId, Tensor<2>)>,
    bias: Option<ParamId>,
    /// The episode of each of the N rows.
    episodes: Vec<usize>,
}

/// An attended LSTM input whose gradient toward its cells is left until after backward
/// ([`InputTape::lstm_gates_attended`]).
struct AttendedInput {
    /// The record of the gates it feeds, and of the linear map that made its cells `s`.
    gates: usize,
    cells: usize,
    w_ih: ParamId,
    /// W_ihᵀ [4·512, 49·d], untracked and contiguous (shared by every step of the rollout).
    w_ih_t: Tensor<2>,
    /// The attention p [B, 49] and `scale · 1[s > 0]` [B, 49, d], both untracked.
    p: Tensor<2>,
    active: Tensor<3>,
}

/// The tape of one rollout (see the module doc).
#[derive(Default)]
pub struct InputTape {
    /// The episode of each batch row at the current step; empty means row b is episode b.
    rows: Vec<usize>,
    /// Untracked weight copies made once per rollout (for the LSTM: contiguous Wᵀ).
    untracked: HashMap<ParamId, Tensor<2>>,
    /// W_ih as 49 untracked blocks [49, d, 4·512], for the attended input's per-cell products.
    cell_blocks: HashMap<ParamId, Tensor<3>>,
    records: Vec<Record>,
    attended: Vec<AttendedInput>,
    /// Terms that depend on θ alone, computed once per episode of the rollout (the Scene Prior
    /// branch's node terms: [`InputTape::episode_constant`]).
    episode_constants: HashMap<usize, Tensor<3>>,
    /// Outputs that depend on θ and an input the episode has met before, by episode and the
    /// input's bits (the Scene Prior branch on a repeated view: [`InputTape::episode_output`]).
    episode_outputs: HashMap<(usize, Vec<u32>), Tensor<2>>,
}

/// Untracked copies of a policy's weights that tapes read (for the LSTM, contiguous copies of
/// Wᵀ: 25.7 MB for ours' W_ih), handed from one tape to the next so that the many tapes of one
/// θ_0 (each inner step's replay, the meta-gradient's windows) copy each weight once. Valid only
/// while the weights they copy are unchanged: a caller keeps them no longer than its θ_0.
#[derive(Default)]
pub struct WeightCopies(HashMap<ParamId, Tensor<2>>);

impl WeightCopies {
    /// No copy made yet (or all dropped).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl InputTape {
    /// A tape that reads the weights' copies from `copies` (and adds those it makes).
    pub fn with_copies(copies: WeightCopies) -> InputTape {
        InputTape {
            untracked: copies.0,
            ..InputTape::default()
        }
    }

    /// The tape's weight copies, for the next tape of the same θ_0.
    pub fn take_copies(&mut self) -> WeightCopies {
        WeightCopies(std::mem::take(&mut self.untracked))
    }
}

/// A parameter's gradient from the tape: a matrix (weights) or a vector (biases).
pub enum TapedGradient {
    Matrix(ParamId, Tensor<2>),
    Vector(ParamId, Tensor<1>),
}

impl TapedGradient {
    pub fn id(&self) -> ParamId {
        match self {
            TapedGradient::Matrix(id, _) | TapedGradient::Vector(id, _) => *id,
        }
    }

    /// The parameter's id and its gradient's values, row-major.
    pub fn into_values(self) -> (ParamId, Vec<f32>) {
        let (id, data) = match self {
            TapedGradient::Matrix(id, t) => (id, t.into_data()),
            TapedGradient::Vector(id, t) => (id, t.into_data()),
        };
        (id, data.try_into_vec::<f32>().expect("f32 gradient"))
    }
}

/// The rows of one parameter's gradient, gathered over the records that use it.
struct Rows {
    id: ParamId,
    is_bias: bool,
    xs: Vec<Tensor<2>>,
    gs: Vec<Tensor<2>>,
    episodes: Vec<usize>,
}

impl InputTape {
    /// Declares which episode each batch row of the next steps belongs to (the live episodes,
    /// in batch order).
    pub fn set_rows(&mut self, episodes: &[usize]) {
        self.rows.clear();
        self.rows.extend_from_slice(episodes);
    }

    /// The episode of batch row `b` at the current step.
    pub fn row_episode(&self, b: usize) -> usize {
        if self.rows.is_empty() {
            b
        } else {
            self.rows[b]
        }
    }

    /// Episode `e`'s term that depends on θ alone, made by `make` once per rollout: `make`
    /// runs with the tape's rows set to `[e]`, so that its records are that episode's, and the
    /// rows are then restored. Every step that reuses the term adds its output gradient to the
    /// same records, so each episode's gradient stays its own (the rounds' per-episode steps).
    pub fn episode_constant(
        tape: &mut Option<&mut InputTape>,
        e: usize,
        make: impl FnOnce(&mut Option<&mut InputTape>) -> Tensor<3>,
    ) -> Tensor<3> {
        if let Some(term) = tape.as_deref().expect("a tape").episode_constants.get(&e) {
            return term.clone();
        }
        let term = InputTape::with_rows(tape, &[e], make);
        let t = tape.as_deref_mut().expect("a tape");
        t.episode_constants.insert(e, term.clone());
        term
    }

    /// Runs `make` on a batch whose row i is episode `episodes[i]` (records made meanwhile are
    /// those episodes'), then restores the step's rows.
    pub fn with_rows<T>(
        tape: &mut Option<&mut InputTape>,
        episodes: &[usize],
        make: impl FnOnce(&mut Option<&mut InputTape>) -> T,
    ) -> T {
        let t = tape.as_deref_mut().expect("a tape");
        let rows = std::mem::replace(&mut t.rows, episodes.to_vec());
        let out = make(tape);
        tape.as_deref_mut().expect("a tape").rows = rows;
        out
    }

    /// Episode `e`'s output [1, n] for an input whose bits are `key`, if the episode has made
    /// one ([`InputTape::keep_episode_output`]). Reusing it adds the new step's output gradient
    /// to the records that made it, all of them the episode's, so the gradients are those of
    /// computing it again.
    pub fn episode_output(&self, e: usize, key: &[u32]) -> Option<Tensor<2>> {
        // A borrowed key cannot look up a (usize, Vec) tuple; the copy is a few dozen words.
        self.episode_outputs.get(&(e, key.to_vec())).cloned()
    }

    /// Keeps episode `e`'s output [1, n] for the input whose bits are `key`.
    pub fn keep_episode_output(&mut self, e: usize, key: Vec<u32>, output: Tensor<2>) {
        self.episode_outputs.insert((e, key), output);
    }

    /// The episode of each of `n` rows of a step with `batch` rows (`n = batch × inner`, rows of
    /// one batch entry contiguous).
    fn row_episodes(&self, batch: usize, n: usize) -> Vec<usize> {
        let inner = n / batch;
        (0..n).map(|r| self.row_episode(r / inner)).collect()
    }

    fn untracked(&mut self, w: &Param<Tensor<2>>) -> Tensor<2> {
        self.untracked
            .entry(w.id)
            .or_insert_with(|| w.val().inner())
            .clone()
    }

    /// `x·W + b` for `x` [B, ..., d_in] through the tape; `x·W` without a bias (the Scene Prior
    /// agent's graph layers and adjacency).
    pub fn linear<const D: usize>(
        &mut self,
        weight: &Param<Tensor<2>>,
        bias: Option<&Param<Tensor<1>>>,
        x: Tensor<D>,
    ) -> Tensor<D> {
        let dims = x.dims();
        let d_in = dims[D - 1];
        let n = x.shape().num_elements() / d_in;
        let w = self.untracked(weight);
        let d_out = w.dims()[1];
        let flat: Tensor<2> = x.reshape([n, d_in]);
        // The probe lives on whichever side is tracked: the input in an adaptive replay (θ_0 on
        // the inner device), the weight when the input is a constant (Scene Prior's node words).
        let device = match flat.device() {
            d if d.is_autodiff() => d,
            _ => weight.val().device(),
        };
        let probe = Tensor::<2>::zeros([n, d_out], &device).require_grad();
        let product = flat.clone().matmul(w);
        let y = match bias {
            Some(b) => product + b.val().inner().unsqueeze_dim(0),
            None => product,
        } + probe.clone();
        self.records.push(Record {
            probe,
            inputs: vec![(weight.id, flat.detach().inner())],
            bias: bias.map(|b| b.id),
            episodes: self.row_episodes(dims[0], n),
        });
        let mut out = dims;
        out[D - 1] = d_out;
        y.reshape(out)
    }

    /// The LSTM's gate pre-activations `x·W_ih + h·W_hh + b` through the tape. Both products
    /// read untracked contiguous copies of Wᵀ through their transposed views: the same product,
    /// while backward's `dG·(Wᵀ)ᵀ` reads contiguous memory (2× faster in flex).
    pub fn lstm_gates(
        &mut self,
        w_ih: &Param<Tensor<2>>,
        w_hh: &Param<Tensor<2>>,
        bias: &Param<Tensor<1>>,
        x: Tensor<2>,
        h: Tensor<2>,
    ) -> Tensor<2> {
        let w_ih_t = self.transposed(w_ih);
        let input_part = x.clone().matmul(w_ih_t.transpose());
        self.record_gates(input_part, x.detach().inner(), w_ih, w_hh, bias, h)
    }

    /// The gates `input_part + h·W_hh + b` (+ the probe), recorded with `x`, the untracked
    /// input that made `input_part` (x·W_ih, however computed), for W_ih's gradient.
    fn record_gates(
        &mut self,
        input_part: Tensor<2>,
        x: Tensor<2>,
        w_ih: &Param<Tensor<2>>,
        w_hh: &Param<Tensor<2>>,
        bias: &Param<Tensor<1>>,
        h: Tensor<2>,
    ) -> Tensor<2> {
        let [b, gates_out] = input_part.dims();
        let w_hh_t = self.transposed(w_hh);
        // On the input part's device, the tracked one.
        let probe = Tensor::<2>::zeros([b, gates_out], &input_part.device()).require_grad();
        let y = input_part
            + h.clone().matmul(w_hh_t.transpose())
            + bias.val().inner().unsqueeze_dim(0)
            + probe.clone();
        self.records.push(Record {
            probe,
            inputs: vec![(w_ih.id, x), (w_hh.id, h.detach().inner())],
            bias: Some(bias.id),
            episodes: self.row_episodes(b, b),
        });
        y
    }

    /// The index the next record will have: a map's record, read right after the map, names
    /// it for [`InputTape::lstm_gates_attended`].
    pub fn next_record(&self) -> usize {
        self.records.len()
    }

    /// The LSTM's gates for the attended input x = `scale` · p ⊙ ReLU(s) (eq. 2, flattened
    /// cell-major), equal to [`InputTape::lstm_gates`] on that x, with `s` [B, 49, d] the output
    /// of the taped map recorded as `cells_record`.
    ///
    /// Why: x·W_ih = Σ_c p_c·u_c with u_c = scale·ReLU(s_c)·W_ih,c (W_ih's 49 row blocks), and
    /// s hangs off the observation, not the recurrence. So backward needs from W_ih only
    /// dp_c = dG·u_c, read from the step's u (B × 49 × 2048 values, in cache), while s's share
    /// of the gradient, scale · 1[s > 0] ⊙ p ⊙ (dG·W_ihᵀ), waits until after backward and is one
    /// product over all the rollout's rows. Each lockstep step then streams W_ih once (the
    /// forward's u) instead of twice (x·W_ih forward, dG·W_ihᵀ backward).
    #[allow(clippy::too_many_arguments)]
    pub fn lstm_gates_attended(
        &mut self,
        w_ih: &Param<Tensor<2>>,
        w_hh: &Param<Tensor<2>>,
        bias: &Param<Tensor<1>>,
        p: Tensor<2>,
        s: Tensor<3>,
        scale: f32,
        cells_record: usize,
        h: Tensor<2>,
    ) -> Tensor<2> {
        let [b, n, d] = s.dims();
        // The transposed copy serves the deferred product dG·W_ihᵀ after backward.
        let w_ih_t = self.transposed(w_ih);
        let gates_out = w_ih_t.dims()[0];
        let blocks = self
            .cell_blocks
            .entry(w_ih.id)
            .or_insert_with(|| w_ih.val().inner().reshape([n, d, gates_out]))
            .clone();
        let s_value = s.inner();
        let active = s_value.clone().greater_elem(0.0).float() * scale;
        let r = s_value * active.clone();
        // u [B, 49, 2048]: each cell's input through its own block of W_ih.
        let u = r.clone().swap_dims(0, 1).matmul(blocks).swap_dims(0, 1);
        let p_value = p.clone().inner();
        let x = (r * p_value.clone().unsqueeze_dim(2)).reshape([b, n * d]);
        let input_part = p.unsqueeze_dim::<3>(1).matmul(u).reshape([b, gates_out]);
        let y = self.record_gates(input_part, x, w_ih, w_hh, bias, h);
        self.attended.push(AttendedInput {
            gates: self.records.len() - 1,
            cells: cells_record,
            w_ih: w_ih.id,
            w_ih_t,
            p: p_value,
            active,
        });
        y
    }

    fn transposed(&mut self, w: &Param<Tensor<2>>) -> Tensor<2> {
        self.untracked
            .entry(w.id)
            .or_insert_with(|| contiguous_transpose(w.val()))
            .clone()
    }

    /// Adds each attended input's deferred gradient toward its cells (see
    /// [`InputTape::lstm_gates_attended`]) to the probe gradient of the map that made them: one
    /// product dG·W_ihᵀ over all the rows of each W_ih.
    fn add_attended_gradients(&self, probe_grads: &mut [Option<Tensor<2>>]) {
        let mut weights: Vec<ParamId> = Vec::new();
        for a in &self.attended {
            if !weights.contains(&a.w_ih) {
                weights.push(a.w_ih);
            }
        }
        for w in weights {
            let inputs: Vec<&AttendedInput> = self
                .attended
                .iter()
                .filter(|a| a.w_ih == w && probe_grads[a.gates].is_some())
                .collect();
            if inputs.is_empty() {
                continue;
            }
            let dg = Tensor::cat(
                inputs
                    .iter()
                    .map(|a| probe_grads[a.gates].clone().expect("filtered"))
                    .collect(),
                0,
            );
            let dx = dg.matmul(inputs[0].w_ih_t.clone());
            let mut row = 0;
            for a in inputs {
                let [b, n, d] = a.active.dims();
                let ds = (dx.clone().narrow(0, row, b).reshape([b, n, d])
                    * a.p.clone().unsqueeze_dim(2)
                    * a.active.clone())
                .reshape([b * n, d]);
                row += b;
                let g = &mut probe_grads[a.cells];
                *g = Some(match g.take() {
                    Some(g) => g + ds,
                    None => ds,
                });
            }
        }
    }

    /// Takes each probe's gradient out of `grads` and groups the rows by parameter, in the
    /// order the parameters were first used.
    fn rows_by_parameter(self, grads: &mut burn::tensor::Gradients) -> Vec<Rows> {
        let mut probe_grads: Vec<Option<Tensor<2>>> = self
            .records
            .iter()
            .map(|rec| rec.probe.grad_remove(grads))
            .collect();
        self.add_attended_gradients(&mut probe_grads);
        let mut order: Vec<Rows> = Vec::new();
        let mut index: HashMap<ParamId, usize> = HashMap::new();
        for (rec, g) in self.records.into_iter().zip(probe_grads) {
            let Some(g) = g else {
                continue;
            };
            let mut push = |id: ParamId, is_bias: bool, x: Option<Tensor<2>>| {
                let k = *index.entry(id).or_insert_with(|| {
                    order.push(Rows {
                        id,
                        is_bias,
                        xs: Vec::new(),
                        gs: Vec::new(),
                        episodes: Vec::new(),
                    });
                    order.len() - 1
                });
                let r = &mut order[k];
                if let Some(x) = x {
                    r.xs.push(x);
                }
                r.gs.push(g.clone());
                r.episodes.extend_from_slice(&rec.episodes);
            };
            for (id, x) in rec.inputs {
                push(id, false, Some(x));
            }
            if let Some(id) = rec.bias {
                push(id, true, None);
            }
        }
        order
    }

    /// Every taped parameter's gradient summed over all rows: dW = Xᵀ·G, db = Σ_rows G.
    pub fn gradients(self, grads: &mut burn::tensor::Gradients) -> Vec<TapedGradient> {
        self.rows_by_parameter(grads)
            .into_iter()
            .map(|r| {
                let g = Tensor::cat(r.gs, 0);
                if r.is_bias {
                    let n = g.dims()[1];
                    TapedGradient::Vector(r.id, g.sum_dim(0).reshape([n]))
                } else {
                    TapedGradient::Matrix(r.id, Tensor::cat(r.xs, 0).transpose().matmul(g))
                }
            })
            .collect()
    }

    /// Every taped parameter's gradient per episode, for a round's per-episode optimiser
    /// steps: a weight's as its rows grouped by episode ([`Gradient::Factored`], never formed),
    /// a bias's as the episodes' sums stacked ([`Gradient::Stacked`]). An episode without rows
    /// for a parameter gets a zero gradient.
    pub fn episode_gradients(
        self,
        grads: &mut burn::tensor::Gradients,
        episodes: usize,
    ) -> HashMap<ParamId, Gradient> {
        let floats = |t: Tensor<2>| t.into_data().try_into_vec::<f32>().expect("f32 tensor");
        self.rows_by_parameter(grads)
            .into_iter()
            .map(|r| {
                let g = Tensor::cat(r.gs, 0);
                let [n, d_out] = g.dims();
                let g = floats(g);
                // Rows sorted by episode (stable), so each episode's rows are one range.
                let mut sorted: Vec<usize> = (0..n).collect();
                sorted.sort_by_key(|&i| r.episodes[i]);
                let mut offsets = vec![0usize; episodes + 1];
                for &e in &r.episodes {
                    offsets[e + 1] += 1;
                }
                for e in 0..episodes {
                    offsets[e + 1] += offsets[e];
                }
                let g_sorted: Vec<f32> = sorted
                    .iter()
                    .flat_map(|&i| g[i * d_out..(i + 1) * d_out].iter().copied())
                    .collect();
                let gradient = if r.is_bias {
                    let mut values = vec![0.0f32; episodes * d_out];
                    for (e, w) in offsets.windows(2).enumerate() {
                        let sum = &mut values[e * d_out..(e + 1) * d_out];
                        for row in g_sorted[w[0] * d_out..w[1] * d_out].chunks(d_out) {
                            sum.iter_mut().zip(row).for_each(|(s, &v)| *s += v);
                        }
                    }
                    Gradient::Stacked {
                        values,
                        steps: episodes,
                    }
                } else {
                    let x = Tensor::cat(r.xs, 0);
                    let d_in = x.dims()[1];
                    if d_in * d_out < FACTORED_MIN_SIZE {
                        small_weight_gradients(x, &g_sorted, &sorted, &offsets, d_out)
                    } else {
                        let x = floats(x);
                        // Xᵀ with the rows in episode order: [d_in, n].
                        let mut xt = vec![0.0f32; d_in * n];
                        for (col, &i) in sorted.iter().enumerate() {
                            for (k, &v) in x[i * d_in..(i + 1) * d_in].iter().enumerate() {
                                xt[k * n + col] = v;
                            }
                        }
                        Gradient::Factored {
                            xt,
                            g: g_sorted,
                            offsets,
                            d_in,
                            d_out,
                            scale: vec![1.0; episodes],
                        }
                    }
                };
                (r.id, gradient)
            })
            .collect()
    }
}

/// Weights of at least this many values keep their round gradient factored (W_ih, W_hh); the
/// smaller ones form each episode's gradient, which costs less than the factored form's Gram
/// norms when many rows share a step (the 49 cells of a 1×1 conv).
const FACTORED_MIN_SIZE: usize = 1 << 18;

/// A small weight's per-episode gradients Xₑᵀ·Gₑ, stacked, by one product per episode.
fn small_weight_gradients(
    x: Tensor<2>,
    g_sorted: &[f32],
    sorted: &[usize],
    offsets: &[usize],
    d_out: usize,
) -> Gradient {
    let device = x.device();
    let [n, d_in] = x.dims();
    let idx = Tensor::<1, Int>::from_data(
        burn::tensor::TensorData::new(sorted.iter().map(|&i| i as i64).collect(), [n]),
        &device,
    );
    let x = x.select(0, idx);
    let g = Tensor::<2>::from_data(
        burn::tensor::TensorData::new(g_sorted.to_vec(), [n, d_out]),
        &device,
    );
    let steps = offsets.len() - 1;
    let parts: Vec<Tensor<2>> = offsets
        .windows(2)
        .map(|w| {
            let m = w[1] - w[0];
            if m == 0 {
                Tensor::zeros([d_in, d_out], &device)
            } else {
                x.clone()
                    .narrow(0, w[0], m)
                    .transpose()
                    .matmul(g.clone().narrow(0, w[0], m))
            }
        })
        .collect();
    let values = Tensor::cat(parts, 0)
        .into_data()
        .try_into_vec::<f32>()
        .expect("f32 gradient");
    Gradient::Stacked { values, steps }
}

/// An untracked, contiguous copy of `wᵀ`.
fn contiguous_transpose(w: Tensor<2>) -> Tensor<2> {
    let inner = w.inner();
    let device = inner.device();
    Tensor::from_data(inner.transpose().into_data(), &device)
}
