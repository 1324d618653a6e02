//! SAVN's learned interaction loss L_φ (Wortsman et al. 2019; docs/ADAPTIVE.md §1): a two-layer
//! causal 1-D convolution over the last 6 steps of an episode, in which the 6 time steps are the
//! input channels and the kernel slides along the 518 features of each row [h_t, π_t] (a quirk
//! of the original, reproduced). Its 151 parameters φ are saved with the policy.

use crate::rng::Rng;
use burn::module::Param;
use burn::prelude::*;
use burn::tensor::TensorData;

/// Steps of one adaptation window: the conv's input channels.
pub const WINDOW: usize = 6;
/// Channels of the first layer.
const HIDDEN_CHANNELS: usize = 10;
/// Slope of both leaky ReLUs (PyTorch's default).
const LEAKY_SLOPE: f64 = 0.01;

/// φ, in PyTorch's Conv1d shapes: `conv1` [10, 6, 2] (kernel 2, dilation 1), `conv2` [1, 10, 2]
/// (kernel 2, dilation 2), each with its bias.
#[derive(Module, Debug)]
pub struct LearnedLoss {
    pub conv1_weight: Param<Tensor<3>>,
    pub conv1_bias: Param<Tensor<1>>,
    pub conv2_weight: Param<Tensor<3>>,
    pub conv2_bias: Param<Tensor<1>>,
}

impl LearnedLoss {
    /// PyTorch's default Conv1d initialisation: weights and biases U(±1/√fan_in), fan_in =
    /// in_channels · kernel.
    pub fn new(rng: &mut Rng, device: &Device) -> LearnedLoss {
        let mut uniform = |shape: Vec<usize>, fan_in: usize| {
            let bound = 1.0 / (fan_in as f32).sqrt();
            let n: usize = shape.iter().product();
            let values: Vec<f32> = (0..n).map(|_| rng.range(-bound, bound)).collect();
            TensorData::new(values, shape)
        };
        let (f1, f2) = (WINDOW * 2, HIDDEN_CHANNELS * 2);
        let w1 = uniform(vec![HIDDEN_CHANNELS, WINDOW, 2], f1);
        let b1 = uniform(vec![HIDDEN_CHANNELS], f1);
        let w2 = uniform(vec![1, HIDDEN_CHANNELS, 2], f2);
        let b2 = uniform(vec![1], f2);
        LearnedLoss {
            conv1_weight: Param::from_tensor(Tensor::from_data(w1, device)),
            conv1_bias: Param::from_tensor(Tensor::from_data(b1, device)),
            conv2_weight: Param::from_tensor(Tensor::from_data(w2, device)),
            conv2_bias: Param::from_tensor(Tensor::from_data(b2, device)),
        }
    }

    /// L_φ of each episode's window: `h` [B, 6, F] (row t = [h_t, π_t], time order, F = 518 in
    /// the policies; any F ≥ 3 here) → [B].
    pub fn forward(&self, h: Tensor<3>) -> Tensor<1> {
        learned_interaction_loss(
            h,
            self.conv1_weight.val(),
            self.conv1_bias.val(),
            self.conv2_weight.val(),
            self.conv2_bias.val(),
        )
    }

    /// The weights and the biases, for the loss functions' arguments.
    pub fn tensors(&self) -> ([Tensor<3>; 2], [Tensor<1>; 2]) {
        (
            [self.conv1_weight.val(), self.conv2_weight.val()],
            [self.conv1_bias.val(), self.conv2_bias.val()],
        )
    }

    /// φ as constants of the graph (the inner steps adapt θ, never φ).
    pub fn constant(&self) -> LearnedLoss {
        let c3 = |p: &Param<Tensor<3>>| Param::from_tensor(p.val().inner());
        let c1 = |p: &Param<Tensor<1>>| Param::from_tensor(p.val().inner());
        LearnedLoss {
            conv1_weight: c3(&self.conv1_weight),
            conv1_bias: c1(&self.conv1_bias),
            conv2_weight: c3(&self.conv2_weight),
            conv2_bias: c1(&self.conv2_bias),
        }
    }
}

/// The leaky ReLUs' slopes of one evaluation (1 where the pre-activation is positive, 0.01
/// elsewhere): [B, F, 10] for the first layer, [B, F] for the second. Held fixed, they make L_φ
/// smooth around the point they were taken at (a finite-difference check needs that: L_φ's
/// gradient jumps where a pre-activation crosses zero).
#[derive(Clone, Debug)]
pub struct LeakySlopes {
    pub first: Tensor<3>,
    pub second: Tensor<2>,
}

/// SAVN's learned loss (ADAPTIVE.md §1), for `h` [B, 6, F]:
/// y[o, j] = leaky(b1[o] + Σ_c W1[o,c,0]·H[c, j−1] + W1[o,c,1]·H[c, j]),
/// z[j] = leaky(b2 + Σ_o W2[o,0]·y[o, j−2] + W2[o,1]·y[o, j]) (zero where the index is < 0),
/// L = ‖z‖₂ over the F positions.
pub fn learned_interaction_loss(
    h: Tensor<3>,
    w1: Tensor<3>,
    b1: Tensor<1>,
    w2: Tensor<3>,
    b2: Tensor<1>,
) -> Tensor<1> {
    learned_loss_with_slopes(h, [w1, w2], [b1, b2], None).0
}

/// [`learned_interaction_loss`] with the leaky ReLUs' slopes given (or taken at this point when
/// `None`), and the slopes it used. leaky(x) = x · slope(x), the slope a constant of the graph,
/// which is also leaky's derivative almost everywhere.
pub fn learned_loss_with_slopes(
    h: Tensor<3>,
    [w1, w2]: [Tensor<3>; 2],
    [b1, b2]: [Tensor<1>; 2],
    slopes: Option<&LeakySlopes>,
) -> (Tensor<1>, LeakySlopes) {
    let [b, _, f] = h.dims();
    let o = w1.dims()[0];
    let pre1 = (first_layer(h, &w1) + b1.unsqueeze_dim(0)).reshape([b, f, o]);
    let s1 = slopes.map_or_else(|| slope_of(&pre1), |s| s.first.clone());
    let y = pre1 * s1.clone();
    let pre2 = (second_layer(y, &w2) + b2.unsqueeze_dim(0)).reshape([b, f]);
    let s2 = slopes.map_or_else(|| slope_of(&pre2), |s| s.second.clone());
    let z = pre2 * s2.clone();
    let loss = z.powf_scalar(2.0).sum_dim(1).sqrt().reshape([b]);
    (
        loss,
        LeakySlopes {
            first: s1,
            second: s2,
        },
    )
}

/// The directional derivative ⟨Ḣ, ∇_H L_φ(H)⟩ of each row, by forward mode with the leaky
/// slopes taken at H. Differentiating it (first-order autodiff) gives L_φ's second derivatives
/// exactly where they exist: with respect to φ, the mixed ∂²L_φ/∂φ∂H · Ḣ; with respect to H,
/// ∇²_H L_φ · Ḣ; with respect to Ḣ, ∇_H L_φ.
pub fn learned_loss_directional(
    h: Tensor<3>,
    h_dot: Tensor<3>,
    [w1, w2]: [Tensor<3>; 2],
    [b1, b2]: [Tensor<1>; 2],
) -> Tensor<1> {
    let [b, _, f] = h.dims();
    let o = w1.dims()[0];
    let pre1 = (first_layer(h, &w1) + b1.unsqueeze_dim(0)).reshape([b, f, o]);
    let s1 = slope_of(&pre1);
    let y = pre1 * s1.clone();
    let y_dot = first_layer(h_dot, &w1).reshape([b, f, o]) * s1;
    let pre2 = (second_layer(y, &w2) + b2.unsqueeze_dim(0)).reshape([b, f]);
    let s2 = slope_of(&pre2);
    let z = pre2 * s2.clone();
    let z_dot = second_layer(y_dot, &w2).reshape([b, f]) * s2;
    let norm = z.clone().powf_scalar(2.0).sum_dim(1).sqrt();
    ((z * z_dot).sum_dim(1) / norm).reshape([b])
}

/// Kernel tap `k` of a conv weight [O, C, 2] as a [C, O] matrix.
fn tap(w: &Tensor<3>, k: usize) -> Tensor<2> {
    let [o, c, _] = w.dims();
    w.clone().narrow(2, k, 1).reshape([o, c]).transpose()
}

/// The first layer's products without bias, for `h` [B, C, F] → [B·F, O]: positions as rows,
/// channels as columns, one product per kernel tap (the earlier tap reads position j − 1).
fn first_layer(h: Tensor<3>, w1: &Tensor<3>) -> Tensor<2> {
    let [b, c, f] = h.dims();
    let rows = h.swap_dims(1, 2); // [B, F, C]
    causal_shift(rows.clone(), 1)
        .reshape([b * f, c])
        .matmul(tap(w1, 0))
        + rows.reshape([b * f, c]).matmul(tap(w1, 1))
}

/// The second layer's products without bias, for `y` [B, F, O] → [B·F, 1] (dilation 2: the
/// earlier tap reads position j − 2).
fn second_layer(y: Tensor<3>, w2: &Tensor<3>) -> Tensor<2> {
    let [b, f, o] = y.dims();
    causal_shift(y.clone(), 2)
        .reshape([b * f, o])
        .matmul(tap(w2, 0))
        + y.reshape([b * f, o]).matmul(tap(w2, 1))
}

/// leaky's slope at each pre-activation, as a constant: 1 above zero, 0.01 elsewhere.
fn slope_of<const D: usize>(pre: &Tensor<D>) -> Tensor<D> {
    let values = pre.clone().inner();
    let below = values.clone().lower_equal_elem(0.0);
    values.ones_like().mask_fill(below, LEAKY_SLOPE)
}

/// `x` [B, F, C] moved `by` positions along F, zeros entering at the start: row j holds
/// x[j − by] (the causal conv's earlier tap).
fn causal_shift(x: Tensor<3>, by: usize) -> Tensor<3> {
    let [b, f, c] = x.dims();
    let device = x.device();
    Tensor::cat(
        vec![Tensor::zeros([b, by, c], &device), x.narrow(1, 0, f - by)],
        1,
    )
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    /// A small window (F = 4) with hand-picked values: the loss and its gradients from the
    /// definition written out as loops (forward and the chain rule by hand, in f64).
    #[test]
    fn learned_loss_and_its_gradients_match_the_definition_by_hand() {
        const F: usize = 4;
        let mut rng = Rng::new(11);
        let h: Vec<f64> = (0..WINDOW * F)
            .map(|_| rng.range(-1.0, 1.0) as f64)
            .collect();
        let w1: Vec<f64> = (0..HIDDEN_CHANNELS * WINDOW * 2)
            .map(|_| rng.range(-0.5, 0.5) as f64)
            .collect();
        let b1: Vec<f64> = (0..HIDDEN_CHANNELS)
            .map(|_| rng.range(-0.3, 0.3) as f64)
            .collect();
        let w2: Vec<f64> = (0..HIDDEN_CHANNELS * 2)
            .map(|_| rng.range(-0.5, 0.5) as f64)
            .collect();
        let b2 = [0.07f64];

        // By hand: forward.
        let leaky = |v: f64| if v > 0.0 { v } else { 0.01 * v };
        let dleaky = |v: f64| if v > 0.0 { 1.0 } else { 0.01 };
        let hv = |c: usize, j: isize| if j < 0 { 0.0 } else { h[c * F + j as usize] };
        let mut pre_y = vec![0.0; HIDDEN_CHANNELS * F];
        for o in 0..HIDDEN_CHANNELS {
            for j in 0..F {
                let mut s = b1[o];
                for c in 0..WINDOW {
                    s += w1[(o * WINDOW + c) * 2] * hv(c, j as isize - 1)
                        + w1[(o * WINDOW + c) * 2 + 1] * hv(c, j as isize);
                }
                pre_y[o * F + j] = s;
            }
        }
        let y: Vec<f64> = pre_y.iter().map(|&v| leaky(v)).collect();
        let yv = |o: usize, j: isize| if j < 0 { 0.0 } else { y[o * F + j as usize] };
        let mut pre_z = [0.0; F];
        for (j, pz) in pre_z.iter_mut().enumerate() {
            let mut s = b2[0];
            for o in 0..HIDDEN_CHANNELS {
                s += w2[o * 2] * yv(o, j as isize - 2) + w2[o * 2 + 1] * yv(o, j as isize);
            }
            *pz = s;
        }
        let z: Vec<f64> = pre_z.iter().map(|&v| leaky(v)).collect();
        let loss = z.iter().map(|v| v * v).sum::<f64>().sqrt();
        // By hand: backward.
        let dz: Vec<f64> = (0..F).map(|j| z[j] / loss * dleaky(pre_z[j])).collect();
        let mut dw2 = vec![0.0; HIDDEN_CHANNELS * 2];
        let mut dy = vec![0.0; HIDDEN_CHANNELS * F];
        for j in 0..F {
            for o in 0..HIDDEN_CHANNELS {
                dw2[o * 2] += dz[j] * yv(o, j as isize - 2);
                dw2[o * 2 + 1] += dz[j] * yv(o, j as isize);
                if j >= 2 {
                    dy[o * F + j - 2] += dz[j] * w2[o * 2];
                }
                dy[o * F + j] += dz[j] * w2[o * 2 + 1];
            }
        }
        let db2 = dz.iter().sum::<f64>();
        let dpre_y: Vec<f64> = (0..HIDDEN_CHANNELS * F)
            .map(|i| dy[i] * dleaky(pre_y[i]))
            .collect();
        let mut dw1 = vec![0.0; HIDDEN_CHANNELS * WINDOW * 2];
        let mut db1 = vec![0.0; HIDDEN_CHANNELS];
        let mut dh = vec![0.0; WINDOW * F];
        for o in 0..HIDDEN_CHANNELS {
            for j in 0..F {
                let g = dpre_y[o * F + j];
                db1[o] += g;
                for c in 0..WINDOW {
                    dw1[(o * WINDOW + c) * 2] += g * hv(c, j as isize - 1);
                    dw1[(o * WINDOW + c) * 2 + 1] += g * hv(c, j as isize);
                    if j >= 1 {
                        dh[c * F + j - 1] += g * w1[(o * WINDOW + c) * 2];
                    }
                    dh[c * F + j] += g * w1[(o * WINDOW + c) * 2 + 1];
                }
            }
        }

        // The module, through autodiff.
        let device = Device::flex().autodiff();
        let t = |v: &[f64], shape: Vec<usize>| {
            let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            Tensor::<3>::from_data(TensorData::new(v, shape), &device).require_grad()
        };
        let t1 = |v: &[f64]| {
            let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            let n = v.len();
            Tensor::<1>::from_data(TensorData::new(v, [n]), &device).require_grad()
        };
        let (th, tw1, tw2) = (
            t(&h, vec![1, WINDOW, F]),
            t(&w1, vec![HIDDEN_CHANNELS, WINDOW, 2]),
            t(&w2, vec![1, HIDDEN_CHANNELS, 2]),
        );
        let (tb1, tb2) = (t1(&b1), t1(&b2));
        let out = learned_interaction_loss(
            th.clone(),
            tw1.clone(),
            tb1.clone(),
            tw2.clone(),
            tb2.clone(),
        );
        let got = out.clone().into_data().try_to_vec::<f32>().unwrap()[0];
        assert!(
            (got as f64 - loss).abs() < 1e-5 * loss.max(1.0),
            "L_phi {got} vs {loss} by hand"
        );
        let grads = out.sum().backward();
        let check = |name: &str, got: Vec<f32>, want: &[f64]| {
            assert_eq!(got.len(), want.len(), "{name}");
            for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
                assert!(
                    (g as f64 - w).abs() < 1e-5,
                    "d{name}[{i}]: {g} vs {w} by hand"
                );
            }
        };
        let v3 = |x: &Tensor<3>| {
            x.grad(&grads)
                .unwrap()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap()
        };
        let v1 = |x: &Tensor<1>| {
            x.grad(&grads)
                .unwrap()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap()
        };
        check("H", v3(&th), &dh);
        // The directional derivative along a random Ḣ is ⟨Ḣ, ∂L/∂H⟩ by hand.
        let h_dot: Vec<f64> = (0..WINDOW * F)
            .map(|_| rng.range(-1.0, 1.0) as f64)
            .collect();
        let along = learned_loss_directional(
            t(&h, vec![1, WINDOW, F]),
            t(&h_dot, vec![1, WINDOW, F]),
            [
                t(&w1, vec![HIDDEN_CHANNELS, WINDOW, 2]),
                t(&w2, vec![1, HIDDEN_CHANNELS, 2]),
            ],
            [t1(&b1), t1(&b2)],
        )
        .into_data()
        .try_to_vec::<f32>()
        .unwrap()[0] as f64;
        let want: f64 = h_dot.iter().zip(&dh).map(|(a, b)| a * b).sum();
        assert!(
            (along - want).abs() < 1e-5,
            "directional derivative {along} vs {want} by hand"
        );
        check("W1", v3(&tw1), &dw1);
        check("b1", v1(&tb1), &db1);
        check("W2", v3(&tw2), &dw2);
        check("b2", v1(&tb2), &[db2]);
        // Some units sit on each side of the leaky ReLU's kink, so both slopes were checked.
        assert!(pre_y.iter().any(|&v| v < 0.0) && pre_y.iter().any(|&v| v > 0.0));
    }

    #[test]
    fn learned_loss_has_151_parameters_and_scores_each_episode_alone() {
        let device = Device::flex();
        let phi = LearnedLoss::new(&mut Rng::new(3), &device);
        assert_eq!(crate::model::parameter_count(&phi), 151);
        let mut rng = Rng::new(4);
        let rows: Vec<f32> = (0..3 * WINDOW * 518)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let h = Tensor::<3>::from_data(TensorData::new(rows, [3, WINDOW, 518]), &device);
        let all = phi
            .forward(h.clone())
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        for (e, &together) in all.iter().enumerate() {
            let one = phi
                .forward(h.clone().narrow(0, e, 1))
                .into_data()
                .try_to_vec::<f32>()
                .unwrap()[0];
            assert!(
                (one - together).abs() < 1e-5 * together.abs().max(1.0),
                "episode {e}"
            );
            assert!(together.is_finite() && together > 0.0);
        }
    }
}
