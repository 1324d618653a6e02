//! The policies' building blocks: the linear map with SAVN's initialisations and the LSTM cell
//! (the recurrent core, SPEC §4).

use super::attention::ATTENDED_SCALE;
use super::HIDDEN;
use super::{LinearPath, LstmInput};
use crate::rng::Rng;
use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::sigmoid;
use burn::tensor::TensorData;

/// A linear map initialised like SAVN's `weights_init` (uniform ±√(6/(fan_in+fan_out)), zero
/// bias), or with normalised columns of a given norm for the actor and critic.
#[derive(Module, Debug)]
pub struct Dense {
    pub weight: Param<Tensor<2>>,
    pub bias: Param<Tensor<1>>,
}

impl Dense {
    pub(super) fn uniform(rng: &mut Rng, d_in: usize, d_out: usize, device: &Device) -> Dense {
        let w = savn_uniform(rng, d_in, d_out);
        Dense::from_parts(w, vec![0.0; d_out], d_in, d_out, device)
    }

    /// SAVN's `normalized_columns_initializer`: every output unit's weights have norm `std`.
    pub(super) fn normalised_columns(
        rng: &mut Rng,
        d_in: usize,
        d_out: usize,
        std: f32,
        device: &Device,
    ) -> Dense {
        let mut w: Vec<f32> = (0..d_in * d_out).map(|_| gaussian(rng)).collect();
        for o in 0..d_out {
            let norm: f32 = (0..d_in)
                .map(|i| w[i * d_out + o] * w[i * d_out + o])
                .sum::<f32>()
                .sqrt();
            for i in 0..d_in {
                w[i * d_out + o] *= std / norm;
            }
        }
        Dense::from_parts(w, vec![0.0; d_out], d_in, d_out, device)
    }

    pub(super) fn from_parts(
        w: Vec<f32>,
        b: Vec<f32>,
        d_in: usize,
        d_out: usize,
        device: &Device,
    ) -> Dense {
        Dense {
            weight: Param::from_tensor(Tensor::from_data(
                TensorData::new(w, [d_in, d_out]),
                device,
            )),
            bias: Param::from_tensor(Tensor::from_data(TensorData::new(b, [d_out]), device)),
        }
    }

    pub fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        burn::tensor::module::linear(x, self.weight.val(), Some(self.bias.val()))
    }

    /// [`Dense::forward`], through the tape when there is one, with the row's adapted
    /// parameters when there are any.
    pub fn forward_taped<const D: usize>(&self, x: Tensor<D>, path: &mut LinearPath) -> Tensor<D> {
        let y = match path.tape.as_deref_mut() {
            Some(t) => t.linear(&self.weight, Some(&self.bias), x.clone()),
            None => self.forward(x.clone()),
        };
        path.adapted(y, &self.weight, Some(&self.bias), x)
    }
}

/// A linear map without a bias: `x·W` (the Scene Prior agent's graph layers, SAVN's
/// `Linear(bias=False)`, and its trainable adjacency).
#[derive(Module, Debug)]
pub struct BiasFree {
    pub weight: Param<Tensor<2>>,
}

impl BiasFree {
    /// SAVN's `weights_init` (uniform ±√(6/(fan_in+fan_out))).
    pub(super) fn uniform(rng: &mut Rng, d_in: usize, d_out: usize, device: &Device) -> BiasFree {
        BiasFree::from_values(savn_uniform(rng, d_in, d_out), d_in, d_out, device)
    }

    pub(super) fn from_values(w: Vec<f32>, d_in: usize, d_out: usize, device: &Device) -> BiasFree {
        BiasFree {
            weight: Param::from_tensor(Tensor::from_data(
                TensorData::new(w, [d_in, d_out]),
                device,
            )),
        }
    }

    /// [`BiasFree::uniform`] with every weight's magnitude: uniform on [0, √(6/(fan_in+fan_out))].
    pub(super) fn uniform_non_negative(
        rng: &mut Rng,
        d_in: usize,
        d_out: usize,
        device: &Device,
    ) -> BiasFree {
        let w = savn_uniform(rng, d_in, d_out)
            .iter()
            .map(|w| w.abs())
            .collect();
        BiasFree::from_values(w, d_in, d_out, device)
    }

    /// `x·W`, through the tape when there is one, with the row's adapted weight when there is
    /// one.
    pub fn forward_taped<const D: usize>(&self, x: Tensor<D>, path: &mut LinearPath) -> Tensor<D> {
        let y = match path.tape.as_deref_mut() {
            Some(t) => t.linear(&self.weight, None, x.clone()),
            None => burn::tensor::module::linear(x.clone(), self.weight.val(), None),
        };
        path.adapted(y, &self.weight, None, x)
    }
}

/// SAVN's `weights_init` values for a [d_in, d_out] weight: uniform ±√(6/(fan_in+fan_out)).
fn savn_uniform(rng: &mut Rng, d_in: usize, d_out: usize) -> Vec<f32> {
    let bound = (6.0 / (d_in + d_out) as f32).sqrt();
    (0..d_in * d_out)
        .map(|_| rng.range(-bound, bound))
        .collect()
}

/// Standard normal by Box–Muller from the portable stream.
fn gaussian(rng: &mut Rng) -> f32 {
    let u1 = rng.unit_f32().max(1e-7);
    let u2 = rng.unit_f32();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
}

/// LSTMCell(d_in, 512) with the four gates in one matmul each for input and hidden
/// (PyTorch's gate order i, f, g, o; biases zero as SAVN sets them).
#[derive(Module, Debug)]
pub struct LstmCell {
    pub w_ih: Param<Tensor<2>>,
    pub w_hh: Param<Tensor<2>>,
    pub bias: Param<Tensor<1>>,
}

impl LstmCell {
    pub(super) fn new(rng: &mut Rng, d_in: usize, device: &Device) -> LstmCell {
        let k = 1.0 / (HIDDEN as f32).sqrt();
        let w_ih: Vec<f32> = (0..d_in * 4 * HIDDEN).map(|_| rng.range(-k, k)).collect();
        let w_hh: Vec<f32> = (0..HIDDEN * 4 * HIDDEN).map(|_| rng.range(-k, k)).collect();
        LstmCell {
            w_ih: Param::from_tensor(Tensor::from_data(
                TensorData::new(w_ih, [d_in, 4 * HIDDEN]),
                device,
            )),
            w_hh: Param::from_tensor(Tensor::from_data(
                TensorData::new(w_hh, [HIDDEN, 4 * HIDDEN]),
                device,
            )),
            bias: Param::from_tensor(Tensor::zeros([4 * HIDDEN], device)),
        }
    }

    /// One step: (h, c) from input `x` [B, d_in] and the previous (h, c) [B, 512].
    /// With a tape, the weights' gradients are left to the tape ([`InputTape`](crate::tape::InputTape));
    /// with adapted parameters, each row adds its own x·ΔW_ih + h·ΔW_hh + Δb.
    pub fn forward(
        &self,
        x: LstmInput,
        h: Tensor<2>,
        c: Tensor<2>,
        path: &mut LinearPath,
    ) -> (Tensor<2>, Tensor<2>) {
        let gates = match x {
            LstmInput::Attended { p, s, cells_record } if path.tape.is_some() => {
                assert!(path.deltas.is_none(), "an attended input is never adapted");
                let tape = path.tape.as_deref_mut().expect("checked");
                tape.lstm_gates_attended(
                    &self.w_ih,
                    &self.w_hh,
                    &self.bias,
                    p,
                    s,
                    ATTENDED_SCALE,
                    cells_record,
                    h.clone(),
                )
            }
            x => {
                let x = x.into_flat();
                let gates = match path.tape.as_deref_mut() {
                    None => {
                        x.clone().matmul(self.w_ih.val())
                            + h.clone().matmul(self.w_hh.val())
                            + self.bias.val().unsqueeze_dim(0)
                    }
                    Some(tape) => {
                        tape.lstm_gates(&self.w_ih, &self.w_hh, &self.bias, x.clone(), h.clone())
                    }
                };
                path.adapted(gates, &self.w_ih, Some(&self.bias), x)
            }
        };
        let gates = path.adapted(gates, &self.w_hh, None, h);
        let mut parts = gates.chunk(4, 1).into_iter();
        let (i, f, g, o) = (
            parts.next().unwrap(),
            parts.next().unwrap(),
            parts.next().unwrap(),
            parts.next().unwrap(),
        );
        let c_next = sigmoid(f) * c + sigmoid(i) * g.tanh();
        let h_next = sigmoid(o) * c_next.clone().tanh();
        (h_next, c_next)
    }
}
