//! The frozen visual encoder (SPEC §4): a small CNN from the 112×112 RGB view to the 7×7×d_v grid,
//! pretrained with the simulator's supervision (per cell: which classes cover it, and its depth)
//! and then frozen, as the paper freezes its ImageNet ResNet18.

use crate::catalog::ObjectClass;
use crate::observe::{GRID_CELLS, OBS_SIZE};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::PaddingConfig2d;
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::TensorData;

/// d_v: channels of the grid the policies read.
pub const FEATURE_DIM: usize = 32;

#[derive(Module, Debug)]
pub struct Encoder {
    pub c1: Conv2d,
    pub c2: Conv2d,
    pub c3: Conv2d,
    pub c4: Conv2d,
    /// 1×1 projection to d_v: its ReLU output is the feature grid.
    pub feat: Conv2d,
    /// 1×1 supervision head: class logits and depth per cell (used only in pretraining).
    pub head: Conv2d,
}

fn conv(c_in: usize, c_out: usize, k: usize, stride: usize, device: &Device) -> Conv2d {
    let pad = k / 2;
    Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .init(device)
}

impl Encoder {
    pub fn new(device: &Device) -> Encoder {
        Encoder {
            c1: conv(3, 16, 3, 2, device),
            c2: conv(16, 32, 3, 2, device),
            c3: conv(32, 64, 3, 2, device),
            c4: conv(64, 64, 3, 2, device),
            feat: conv(64, FEATURE_DIM, 1, 1, device),
            head: conv(FEATURE_DIM, ObjectClass::count() + 1, 1, 1, device),
        }
    }

    /// [N, 3, 112, 112] → feature grid [N, d_v, 7, 7].
    pub fn grid(&self, x: Tensor<4>) -> Tensor<4> {
        let x = relu(self.c1.forward(x));
        let x = relu(self.c2.forward(x));
        let x = relu(self.c3.forward(x));
        let x = relu(self.c4.forward(x));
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
        let [n, _, _, _] = x.dims();
        let out = self
            .head
            .forward(self.grid(x))
            .reshape([n, ObjectClass::count() + 1, GRID_CELLS * GRID_CELLS])
            .swap_dims(1, 2);
        let classes = ObjectClass::count();
        let logits = out.clone().narrow(2, 0, classes);
        let depth = out
            .narrow(2, classes, 1)
            .reshape([n, GRID_CELLS * GRID_CELLS]);
        (logits, depth)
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

/// Pretraining loss: BCE on per-cell class coverage (soft targets) plus L1 on cell depth.
pub fn supervision_loss(
    logits: Tensor<3>,
    depth: Tensor<2>,
    cover: Tensor<3>,
    depth_target: Tensor<2>,
) -> Tensor<1> {
    // Stable BCE with logits: max(x, 0) - x y + log(1 + exp(-|x|)).
    let bce =
        relu(logits.clone()) - logits.clone() * cover + (logits.abs().neg().exp() + 1.0).log();
    bce.mean() * ObjectClass::count() as f32 + (depth - depth_target).abs().mean()
}
