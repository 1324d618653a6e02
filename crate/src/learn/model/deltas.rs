//! Per-episode adapted parameters inside one batch (docs/ADAPTIVE.md §6). Every episode of a
//! batch adapts its own θ_k = θ_0 + Δ, yet the batch still runs one product with θ_0 per linear
//! map: each map adds x·Δ_W + Δ_b row by row. The LSTM's two big weights keep Δ as the sum of
//! outer products its inner steps produced (Δ_W = −α Σ_t x_tᵀ δ_t, rank ≤ 24 after 4 windows of
//! 6 steps), so x·Δ_W = (x·Uᵀ)·V never forms a per-episode copy of W_ih; the small maps form
//! their Δ (a 1×1 conv over 49 cells would give rank 294 per window).

use super::InputTape;
use burn::module::{Param, ParamId};
use burn::prelude::*;
use std::collections::HashMap;

/// One parameter's Δ = θ_k − θ_0 for every row of a batch (a few per step, so the variants'
/// sizes do not matter).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum RowDelta {
    /// A weight's Δ per row, formed: [B, d_in, d_out].
    Dense(Tensor<3>),
    /// A weight's Δ per row as outer products, Δ_b = U_bᵀ·V_b: `u` [B, R, d_in], `v` [B, R, d_out];
    /// rows with fewer than R products are padded with zero rows.
    LowRank { u: Tensor<3>, v: Tensor<3> },
    /// A bias's Δ per row: [B, d_out].
    Bias(Tensor<2>),
}

/// The adapted parameters of a batch: θ_0's id → its Δ per row. A parameter that is absent is
/// not adapted in any row.
#[derive(Clone, Debug, Default)]
pub struct BatchDeltas {
    pub by_param: HashMap<ParamId, RowDelta>,
}

impl BatchDeltas {
    /// The deltas of the batch rows `rows` (in that order), e.g. the episodes still running.
    pub fn rows(self, rows: &[usize], device: &Device) -> BatchDeltas {
        let idx = Tensor::<1, Int>::from_data(
            burn::tensor::TensorData::new(rows.iter().map(|&r| r as i64).collect(), [rows.len()]),
            device,
        );
        let by_param = self
            .by_param
            .into_iter()
            .map(|(id, d)| {
                let d = match d {
                    RowDelta::Dense(w) => RowDelta::Dense(w.select(0, idx.clone())),
                    RowDelta::LowRank { u, v } => RowDelta::LowRank {
                        u: u.select(0, idx.clone()),
                        v: v.select(0, idx.clone()),
                    },
                    RowDelta::Bias(b) => RowDelta::Bias(b.select(0, idx.clone())),
                };
                (id, d)
            })
            .collect();
        BatchDeltas { by_param }
    }

    /// What x·Δ_W + Δ_b adds to the output of the linear map (`weight`, `bias`) for `x`
    /// [B, ..., d_in]; `None` when neither is adapted.
    pub fn linear<const D: usize>(
        &self,
        weight: ParamId,
        bias: Option<ParamId>,
        x: Tensor<D>,
    ) -> Option<Tensor<D>> {
        let w = self.by_param.get(&weight);
        let b = bias.and_then(|id| self.by_param.get(&id));
        if w.is_none() && b.is_none() {
            return None;
        }
        let dims = x.dims();
        let batch = dims[0];
        let d_in = dims[D - 1];
        let n = x.shape().num_elements() / (batch * d_in);
        let x3: Tensor<3> = x.reshape([batch, n, d_in]);
        let mut out: Option<Tensor<3>> = match w {
            Some(RowDelta::Dense(dw)) => Some(x3.matmul(dw.clone())),
            Some(RowDelta::LowRank { u, v }) => {
                Some(x3.matmul(u.clone().swap_dims(1, 2)).matmul(v.clone()))
            }
            Some(RowDelta::Bias(_)) => panic!("a weight's delta is a matrix"),
            None => None,
        };
        if let Some(RowDelta::Bias(db)) = b {
            let db = db.clone().unsqueeze_dim::<3>(1);
            out = Some(match out {
                Some(o) => o + db,
                None => db.repeat_dim(1, n),
            });
        }
        let out = out.expect("a weight or a bias is adapted");
        let d_out = out.dims()[2];
        let mut shape = dims;
        shape[D - 1] = d_out;
        Some(out.reshape(shape))
    }
}

/// How a step's linear maps run: through the training tape when there is one, and with the
/// batch's adapted parameters when there are any.
#[derive(Default)]
pub struct LinearPath<'a> {
    pub tape: Option<&'a mut InputTape>,
    pub deltas: Option<&'a BatchDeltas>,
}

impl LinearPath<'_> {
    /// `y + x·Δ_W + Δ_b` for the map (`weight`, `bias`), or `y` when it is not adapted.
    pub fn adapted<const D: usize>(
        &self,
        y: Tensor<D>,
        weight: &Param<Tensor<2>>,
        bias: Option<&Param<Tensor<1>>>,
        x: Tensor<D>,
    ) -> Tensor<D> {
        match self
            .deltas
            .and_then(|d| d.linear(weight.id, bias.map(|b| b.id), x))
        {
            Some(delta) => y + delta,
            None => y,
        }
    }
}
