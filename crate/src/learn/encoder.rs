//! The frozen visual encoder (SPEC §4): a small CNN from the 112×112 RGB view to the 7×7×d_v grid,
//! pretrained with the simulator's supervision (per cell: which classes cover it, and its depth)
//! and then frozen, as the paper freezes its ImageNet ResNet18.

use crate::catalog::ObjectClass;
use crate::observe::{GRID_CELLS, OBS_SIZE};
use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::TensorData;

/// d_v: channels of the grid the policies read.
pub const FEATURE_DIM: usize = 64;

#[derive(Module, Debug)]
pub struct Encoder {
    pub c1: Conv2d,
    pub c2: Conv2d,
    pub c3: Conv2d,
    pub c4: Conv2d,
    /// 3×3 at the 7×7 level: each cell also sees its neighbours (how far, what is around).
    pub c5: Conv2d,
    /// 1×1 projection to d_v: its ReLU output is the feature grid.
    pub feat: Conv2d,
    /// 1×1 supervision head: class logits and depth per cell (used only in pretraining).
    pub head: Conv2d,
    /// 1×1 head, per cell and class: the cell shows an instance of the class that is visible
    /// by SAVN's rule (within 1 m, enough pixels) — the fact the Done decision rests on.
    /// Absent in encoders pretrained before it (they load as they were).
    pub visible: Option<Conv2d>,
}

fn conv(c_in: usize, c_out: usize, k: usize, stride: usize, device: &Device) -> Conv2d {
    let pad = k / 2;
    Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .init(device)
}

impl Encoder {
    /// An encoder with the visibility head (what `train --stage encoder` pretrains).
    pub fn new(device: &Device) -> Encoder {
        Encoder::with_visibility_head(true, device)
    }

    /// An encoder with or without the visibility head (an artifact's manifest says which).
    pub fn with_visibility_head(visible: bool, device: &Device) -> Encoder {
        Encoder {
            c1: conv(3, 16, 3, 2, device),
            c2: conv(16, 32, 3, 2, device),
            c3: conv(32, 64, 3, 2, device),
            c4: conv(64, 128, 3, 2, device),
            c5: conv(128, 128, 3, 1, device),
            feat: conv(128, FEATURE_DIM, 1, 1, device),
            head: conv(FEATURE_DIM, ObjectClass::count() + 1, 1, 1, device),
            visible: visible.then(|| conv(FEATURE_DIM, ObjectClass::count(), 1, 1, device)),
        }
    }

    /// [N, 3, 112, 112] → feature grid [N, d_v, 7, 7].
    pub fn grid(&self, x: Tensor<4>) -> Tensor<4> {
        let x = relu(self.c1.forward(x));
        let x = relu(self.c2.forward(x));
        let x = relu(self.c3.forward(x));
        let x = relu(self.c4.forward(x));
        let x = relu(self.c5.forward(x));
        relu(self.feat.forward(x))
    }

    /// [N, 3, 112, 112] → cell features [N, 49, d_v] (cells row-major, channels last).
    pub fn features(&self, x: Tensor<4>) -> Tensor<3> {
        let [n, _, _, _] = x.dims();
        self.grid(x)
            .reshape([n, FEATURE_DIM, GRID_CELLS * GRID_CELLS])
            .swap_dims(1, 2)
    }

    /// Supervision outputs: class logits [N, 49, classes] and depth [N, 49].
    pub fn predict(&self, x: Tensor<4>) -> (Tensor<3>, Tensor<2>) {
        let (logits, depth, _) = self.predict_all(x);
        (logits, depth)
    }

    /// Every supervision output: class logits and depth as [`Encoder::predict`], and the
    /// visibility head's logits [N, 49, classes] when the encoder has one.
    pub fn predict_all(&self, x: Tensor<4>) -> (Tensor<3>, Tensor<2>, Option<Tensor<3>>) {
        self.heads(self.grid(x))
    }

    /// The supervision heads on a feature grid [N, d_v, 7, 7] ([`Encoder::predict_all`]).
    fn heads(&self, grid: Tensor<4>) -> (Tensor<3>, Tensor<2>, Option<Tensor<3>>) {
        let [n, _, _, _] = grid.dims();
        let cells = GRID_CELLS * GRID_CELLS;
        let visible = self.visible.as_ref().map(|v| {
            v.forward(grid.clone())
                .reshape([n, ObjectClass::count(), cells])
                .swap_dims(1, 2)
        });
        let out = self
            .head
            .forward(grid)
            .reshape([n, ObjectClass::count() + 1, GRID_CELLS * GRID_CELLS])
            .swap_dims(1, 2);
        let classes = ObjectClass::count();
        let logits = out.clone().narrow(2, 0, classes);
        let depth = out
            .narrow(2, classes, 1)
            .reshape([n, GRID_CELLS * GRID_CELLS]);
        (logits, depth, visible)
    }

    /// Per frame and class, the score the target-visibility probe ranks: the most confident
    /// cell of the visibility head, or of the class head for an encoder without one [N, classes].
    pub fn visibility_scores(&self, x: Tensor<4>) -> Tensor<2> {
        let (logits, _, visible) = self.predict_all(x);
        let [n, _, classes] = logits.dims();
        visible.unwrap_or(logits).max_dim(1).reshape([n, classes])
    }

    /// Features of a batch of CHW frames given as one flat slice (`n` frames).
    pub fn features_of(&self, frames: &[f32], n: usize, device: &Device) -> Vec<f32> {
        let x = Tensor::<4>::from_data(
            TensorData::new(frames.to_vec(), [n, 3, OBS_SIZE, OBS_SIZE]),
            device,
        );
        self.features(x)
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 features")
    }
}

/// The encoder as pretraining trains it: a batch norm after each of the five 3×3 convs (before
/// its ReLU), which a plain CNN of this depth needs to train in the minutes allowed (without,
/// it was still underfitting its training frames after 130k of them). Frozen, each batch norm is
/// an affine map per channel and folds into its conv ([`TrainingEncoder::folded`]), so the
/// policies, the page and every saved encoder see a plain [`Encoder`].
#[derive(Module, Debug)]
pub struct TrainingEncoder {
    pub convs: Encoder,
    pub norms: Vec<BatchNorm>,
}

impl TrainingEncoder {
    pub fn new(device: &Device) -> TrainingEncoder {
        let convs = Encoder::new(device);
        let norms = [&convs.c1, &convs.c2, &convs.c3, &convs.c4, &convs.c5]
            .into_iter()
            .map(|conv| BatchNormConfig::new(conv.weight.dims()[0]).init(device))
            .collect();
        TrainingEncoder { convs, norms }
    }

    /// [`Encoder::grid`] with the batch norms (batch statistics on an autodiff device, running
    /// statistics otherwise).
    pub fn grid(&self, x: Tensor<4>) -> Tensor<4> {
        let e = &self.convs;
        let mut x = x;
        for (conv, norm) in [&e.c1, &e.c2, &e.c3, &e.c4, &e.c5]
            .into_iter()
            .zip(&self.norms)
        {
            x = relu(norm.forward(conv.forward(x)));
        }
        relu(e.feat.forward(x))
    }

    /// [`Encoder::predict_all`] with the batch norms.
    pub fn predict_all(&self, x: Tensor<4>) -> (Tensor<3>, Tensor<2>, Option<Tensor<3>>) {
        self.convs.heads(self.grid(x))
    }

    /// The plain encoder that computes what this one computes with its running statistics:
    /// each conv's output channel o scaled by γ_o / √(var_o + ε) and shifted to
    /// β_o − mean_o · γ_o / √(var_o + ε). Call it on the frozen module (`valid()`).
    pub fn folded(self) -> Encoder {
        let TrainingEncoder { mut convs, norms } = self;
        let fold = |conv: &mut Conv2d, norm: &BatchNorm| {
            let scale = norm.gamma.val() / (norm.running_var.value() + norm.epsilon as f32).sqrt();
            let shift = norm.beta.val() - norm.running_mean.value() * scale.clone();
            let [c_out, _, _, _] = conv.weight.dims();
            let w = conv.weight.val() * scale.clone().reshape([c_out, 1, 1, 1]);
            let b = match &conv.bias {
                Some(b) => b.val() * scale + shift,
                None => shift,
            };
            conv.weight = Param::from_tensor(w);
            conv.bias = Some(Param::from_tensor(b));
        };
        for (conv, norm) in [
            &mut convs.c1,
            &mut convs.c2,
            &mut convs.c3,
            &mut convs.c4,
            &mut convs.c5,
        ]
        .into_iter()
        .zip(&norms)
        {
            fold(conv, norm);
        }
        convs
    }
}

/// Rescales the feature grid to unit RMS per channel over `frames` (CHW, `n` of them) without
/// changing what the encoder computes otherwise: ReLU is positively homogeneous, so dividing
/// the 1×1 feature conv's output channel c (weights and bias) by its RMS r_c scales feature c by
/// 1/r_c, and multiplying the head's input channel c by r_c leaves its predictions as they were.
/// Why: the pretrained features have RMS ~9, which through W_v and the 3136-wide LSTM input
/// puts the LSTM's gate pre-activations at a standard deviation of ~9 under SAVN's
/// initialisation — saturated gates that barely pass a gradient. Unit-scale inputs are what
/// that initialisation assumes (the paper's ResNet18 features are batch-normalised).
pub fn normalise_features(encoder: Encoder, frames: &[f32], n: usize, device: &Device) -> Encoder {
    let per = 3 * OBS_SIZE * OBS_SIZE;
    let mut sum_sq = vec![0.0f64; FEATURE_DIM];
    let mut count = 0usize;
    for start in (0..n).step_by(64) {
        let k = (n - start).min(64);
        let f = encoder.features_of(&frames[start * per..(start + k) * per], k, device);
        for cell in f.chunks(FEATURE_DIM) {
            for (acc, v) in sum_sq.iter_mut().zip(cell) {
                *acc += (*v as f64) * (*v as f64);
            }
        }
        count += k * GRID_CELLS * GRID_CELLS;
    }
    let rms: Vec<f32> = sum_sq
        .iter()
        .map(|s| {
            let r = (s / count.max(1) as f64).sqrt() as f32;
            if r > 1e-6 {
                r
            } else {
                1.0
            }
        })
        .collect();
    let r = Tensor::<1>::from_data(TensorData::new(rms, [FEATURE_DIM]), device);
    let inv = r.clone().recip();
    let mut e = encoder;
    let out_scale = inv.clone().reshape([FEATURE_DIM, 1, 1, 1]);
    e.feat.weight = e.feat.weight.map(|w| w * out_scale);
    e.feat.bias = e.feat.bias.map(|b| b.map(|b| b * inv));
    let in_scale = r.reshape([1, FEATURE_DIM, 1, 1]);
    e.head.weight = e.head.weight.map(|w| w * in_scale.clone());
    if let Some(v) = e.visible.as_mut() {
        v.weight = v.weight.clone().map(|w| w * in_scale);
    }
    e
}

/// Binary cross-entropy with logits, summed over classes and averaged over frames and cells
/// (stable form: max(x, 0) − x·y + log(1 + e^−|x|)).
fn bce_per_cell(logits: Tensor<3>, target: Tensor<3>) -> Tensor<1> {
    let bce =
        relu(logits.clone()) - logits.clone() * target + (logits.abs().neg().exp() + 1.0).log();
    bce.mean() * ObjectClass::count() as f32
}

/// Weight of the depth term in [`supervision_loss`]: per-cell depth is what "within 1 m" is
/// judged from, and at weight 1 the class term (47 BCEs) drowned it (depth MAE 0.42 m).
pub const DEPTH_WEIGHT: f32 = 4.0;

/// Pretraining loss: BCE on per-cell class presence plus `DEPTH_WEIGHT` × L1 on cell depth.
pub fn supervision_loss(
    logits: Tensor<3>,
    depth: Tensor<2>,
    cover: Tensor<3>,
    depth_target: Tensor<2>,
) -> Tensor<1> {
    bce_per_cell(logits, cover) + (depth - depth_target).abs().mean() * DEPTH_WEIGHT
}

/// The visibility head's loss: BCE on "this cell shows an instance of the class that is visible
/// by SAVN's rule". Positive cells are rare (a target within 1 m), so they weigh `POSITIVE_WEIGHT`
/// times a negative one.
pub fn visibility_loss(logits: Tensor<3>, visible: Tensor<3>) -> Tensor<1> {
    const POSITIVE_WEIGHT: f32 = 4.0;
    let weights = visible.clone() * (POSITIVE_WEIGHT - 1.0) + 1.0;
    let bce =
        relu(logits.clone()) - logits.clone() * visible + (logits.abs().neg().exp() + 1.0).log();
    (bce * weights).mean() * ObjectClass::count() as f32
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn folded_batch_norms_compute_what_the_trained_encoder_computes() {
        let device = Device::flex();
        let ad = device.clone().autodiff();
        let mut rng = Rng::new(4);
        let n = 4;
        let frames: Vec<f32> = (0..n * 3 * OBS_SIZE * OBS_SIZE)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let x = |d: &Device| {
            Tensor::<4>::from_data(
                TensorData::new(frames.clone(), [n, 3, OBS_SIZE, OBS_SIZE]),
                d,
            )
        };
        // Three training-mode passes move the running statistics off their start (0 and 1),
        // so that the fold has real statistics to fold.
        let trained = TrainingEncoder::new(&ad);
        for _ in 0..3 {
            let _ = trained.grid(x(&ad) * 3.0 + 0.5);
        }
        let frozen = trained.valid();
        let mean = frozen.norms[0]
            .running_mean
            .value()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert!(
            mean.iter().any(|m| m.abs() > 1e-3),
            "running statistics never moved"
        );
        let expected = frozen.predict_all(x(&device));
        let plain = frozen.folded();
        let got = plain.predict_all(x(&device));
        let vec3 = |t: Tensor<3>| t.into_data().try_to_vec::<f32>().unwrap();
        for (a, b) in [
            (vec3(expected.0), vec3(got.0)),
            (
                vec3(expected.1.unsqueeze_dim(2)),
                vec3(got.1.unsqueeze_dim(2)),
            ),
            (vec3(expected.2.unwrap()), vec3(got.2.unwrap())),
        ] {
            let worst = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs() / (1.0 + x.abs()))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "folded output differs by {worst}");
        }
    }

    #[test]
    fn normalising_gives_unit_rms_features_and_keeps_predictions() {
        let device = Device::flex();
        let encoder = Encoder::new(&device);
        let mut rng = Rng::new(9);
        let n = 6;
        let frames: Vec<f32> = (0..n * 3 * OBS_SIZE * OBS_SIZE)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let x = || {
            Tensor::<4>::from_data(
                TensorData::new(frames.clone(), [n, 3, OBS_SIZE, OBS_SIZE]),
                &device,
            )
        };
        let (logits, depth, visible) = encoder.predict_all(x());
        let scaled = normalise_features(encoder, &frames, n, &device);
        let (logits2, depth2, visible2) = scaled.predict_all(x());
        let close = |a: Tensor<3>, b: Tensor<3>| {
            let (a, b) = (
                a.into_data().try_to_vec::<f32>().unwrap(),
                b.into_data().try_to_vec::<f32>().unwrap(),
            );
            a.iter()
                .zip(&b)
                .all(|(x, y)| (x - y).abs() <= 1e-4 * (1.0 + x.abs()))
        };
        assert!(close(logits, logits2), "class predictions changed");
        assert!(
            close(visible.unwrap(), visible2.unwrap()),
            "visibility predictions changed"
        );
        assert!(
            close(depth.unsqueeze_dim(2), depth2.unsqueeze_dim(2)),
            "depth changed"
        );
        let f = scaled.features_of(&frames, n, &device);
        let mut unit = 0;
        for c in 0..FEATURE_DIM {
            let sq: f64 = f
                .chunks(FEATURE_DIM)
                .map(|cell| (cell[c] as f64).powi(2))
                .sum();
            let rms = (sq / (f.len() / FEATURE_DIM) as f64).sqrt();
            assert!(
                rms == 0.0 || (rms - 1.0).abs() < 1e-3,
                "channel {c}: RMS {rms}"
            );
            unit += usize::from(rms > 0.0);
        }
        // Only a channel that is zero on every frame may stay at 0. On random frames an untrained
        // encoder's ReLU leaves about half of them dead (32 of 64 in one run; its initialisation
        // is not seeded), never nearly all.
        assert!(
            unit >= FEATURE_DIM / 8,
            "{unit} of {FEATURE_DIM} channels at unit RMS"
        );
    }
}
