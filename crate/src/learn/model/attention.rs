//! The paper's attention (SPEC §4, eqs. 2–9): the attention units' parameters, the baseline's
//! and MHA's embeddings, and one function per equation.

use super::layers::Dense;
use super::{CELLS, DROPOUT};
use crate::rng::Rng;
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};
use burn::tensor::TensorData;

/// The paper's attention units (eqs. 2–9), used by ours and the ablations.
#[derive(Module, Debug)]
pub struct SpatialAttention {
    pub w_v: Dense,
    /// Absent in the ablation that removes the term (so its parameters are not counted).
    pub w_g: Option<Dense>,
    pub w_a: Option<Dense>,
    pub w_m: Option<Dense>,
    /// Absent when β is fixed to 1.
    pub w_beta: Option<Dense>,
}

/// Baseline's embedding (SAVN's non-adaptive A3C).
#[derive(Module, Debug)]
pub struct BaselineEmbed {
    pub conv1: Dense,
    pub word: Dense,
    pub action: Dense,
    pub conv2: Dense,
}

/// Multi-head attention ablation: 3 queries (target, action, memory) over the 49 cells.
#[derive(Module, Debug)]
pub struct MhaEmbed {
    pub w_v: Dense,
    pub w_g: Dense,
    pub w_a: Dense,
    pub w_m: Dense,
    pub q: Dense,
    pub k: Dense,
    pub v: Dense,
    pub out: Dense,
}

pub const MHA_HEADS: usize = 4;

/// L2-normalises over the last dimension. The ε inside the root keeps the gradient finite
/// at zero vectors (the first step's u_a and h are zeros), where √ has an infinite slope.
pub(super) fn l2_normalise<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let norm = (x.clone().powf_scalar(2.0).sum_dim(D - 1) + 1e-12).sqrt();
    x / norm
}

/// Where a step's dropout masks come from.
pub enum Dropout<'a> {
    /// No dropout (inference).
    Off,
    /// One stream for the whole batch, drawn in row-major order (A2C's rollouts).
    Shared(&'a mut Rng),
    /// One stream per batch row, so a row's masks do not depend on the batch it runs in: an
    /// adaptive episode's window replays with the masks it was played with.
    PerRow(&'a mut [Rng]),
}

impl<'a> Dropout<'a> {
    /// The same source for one more step, borrowed.
    pub fn reborrow(&mut self) -> Dropout<'_> {
        match self {
            Dropout::Off => Dropout::Off,
            Dropout::Shared(r) => Dropout::Shared(r),
            Dropout::PerRow(r) => Dropout::PerRow(r),
        }
    }

    pub fn from_option(rng: Option<&'a mut Rng>) -> Dropout<'a> {
        match rng {
            Some(r) => Dropout::Shared(r),
            None => Dropout::Off,
        }
    }
}

/// Inverted dropout with a mask drawn from the portable stream (same on every backend).
pub(super) fn dropout<const D: usize>(x: Tensor<D>, source: &mut Dropout) -> Tensor<D> {
    let shape = x.shape();
    let n = shape.num_elements();
    let keep = 1.0 / (1.0 - DROPOUT as f32);
    let draw = |rng: &mut Rng, k: usize, mask: &mut Vec<f32>| {
        mask.extend((0..k).map(|_| {
            if rng.unit_f32() < DROPOUT as f32 {
                0.0
            } else {
                keep
            }
        }))
    };
    let mut mask: Vec<f32> = Vec::with_capacity(n);
    match source {
        Dropout::Off => return x,
        Dropout::Shared(rng) => draw(rng, n, &mut mask),
        Dropout::PerRow(rngs) => {
            let per_row = n / rngs.len();
            for rng in rngs.iter_mut() {
                draw(rng, per_row, &mut mask);
            }
        }
    }
    let device = x.device();
    x * Tensor::<D>::from_data(TensorData::new(mask, shape), &device)
}

/// Eqs. 3, 5, 7: cosine potential of each cell with a query: φ(i,j) = ⟨ŝ_ij, q̂⟩. `s_hat` is
/// [B, 49, d] (normalised), `q_hat` [B, d] (normalised); returns [B, 49].
pub fn cosine_potential(s_hat: Tensor<3>, q_hat: Tensor<2>) -> Tensor<2> {
    let [b, n, _] = s_hat.dims();
    s_hat.matmul(q_hat.unsqueeze_dim(2)).reshape([b, n])
}

/// Eqs. 4, 6, 8: a unit's attention distribution, softmax of its potential over the cells.
pub fn unit_attention(phi: Tensor<2>) -> Tensor<2> {
    softmax(phi, 1)
}

/// Eq. 9: the fused attention p ∝ p_g^β_g · p_a^β_a · p_m^β_m, computed as the softmax of the
/// β-weighted sum of the potentials (the normalisers cancel). `phis` [B, 49] each, `beta` [B, 3];
/// a `None` term is left out (the ablations).
pub fn fused_attention(phis: [Option<Tensor<2>>; 3], beta: Tensor<2>) -> Tensor<2> {
    let mut sum: Option<Tensor<2>> = None;
    for (k, phi) in phis.into_iter().enumerate() {
        if let Some(phi) = phi {
            let b_k = beta.clone().narrow(1, k, 1);
            let term = phi * b_k;
            sum = Some(match sum {
                Some(s) => s + term,
                None => term,
            });
        }
    }
    softmax(sum.expect("at least one attention term"), 1)
}

/// Scale of the attended embedding: n_v² = 49, so that uniform attention passes ReLU(s)
/// unchanged. Eq. 2 as written feeds p · ReLU(s), about 1/49 of ReLU(s), into an LSTM initialised
/// for unit-scale inputs; at our budget (~1% of the paper's episodes) such a policy never came
/// to depend on the image (a run of 30k episodes ended at Random's Success, entropy ≈ ln 6).
/// The factor is a reparametrisation of W_ih (the same function class), not a new term.
pub const ATTENDED_SCALE: f32 = CELLS as f32;

/// Eq. 2: the attended embedding v̂_ij = p(i,j) · ReLU(s_ij), flattened to [B, 49·d] (times
/// `ATTENDED_SCALE`).
pub fn attended_embedding(p: Tensor<2>, s: Tensor<3>) -> Tensor<2> {
    let [b, n, d] = s.dims();
    (relu(s) * p.unsqueeze_dim(2) * ATTENDED_SCALE).reshape([b, n * d])
}
