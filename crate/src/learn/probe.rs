//! The frozen encoder's quality on the validation scenes (`eval --probe-encoder`): how well it
//! tells whether each target is visible by SAVN's rule, and how well it reads depth.

use crate::catalog::ObjectClass;
use crate::encoder::Encoder;
use crate::metrics::roc_auc;
use crate::observe::{cell_labels, observation_chw, DEPTH_SCALE, GRID_CELLS, OBS_SIZE};
use crate::render::Frame;
use crate::world::{StateId, World};
use burn::prelude::*;
use burn::tensor::TensorData;
use serde::Serialize;
use std::collections::BTreeMap;

/// The probe's figures.
#[derive(Clone, Debug, Serialize)]
pub struct ProbeReport {
    /// ROC AUC of the target-visibility score (the most confident cell for the class: the
    /// visibility head's, or the class head's in an encoder without one) against SAVN's rule,
    /// averaged over the targets.
    pub target_visibility_auc: f64,
    /// The same AUC per target class.
    pub per_target: BTreeMap<String, f64>,
    /// Mean absolute error of the per-cell depth, metres.
    pub depth_mae_m: f64,
    /// Frames scored.
    pub frames: usize,
}

/// Scores `encoder` on every `stride`-th state of each world: for each state and each target of
/// its room, (score, visible by the pose graph), and the cell depths.
pub fn probe_encoder(
    encoder: &Encoder,
    worlds: &[&World],
    stride: usize,
    device: &Device,
) -> ProbeReport {
    let stride = stride.max(1);
    let classes = ObjectClass::count();
    let cells = GRID_CELLS * GRID_CELLS;
    let mut scored: BTreeMap<&'static str, Vec<(f32, bool)>> = BTreeMap::new();
    let (mut abs, mut total, mut frames) = (0.0f64, 0usize, 0usize);
    let mut frame = Frame::default();
    for w in worlds {
        let states: Vec<StateId> = (0..w.state_count() as StateId).step_by(stride).collect();
        for chunk in states.chunks(64) {
            let mut x = Vec::with_capacity(chunk.len() * 3 * OBS_SIZE * OBS_SIZE);
            let mut depth = Vec::with_capacity(chunk.len() * cells);
            for &s in chunk {
                x.extend(observation_chw(&w.scene, w.pose(s), &mut frame));
                depth.extend(cell_labels(&w.scene, &frame).1);
            }
            let t = Tensor::<4>::from_data(
                TensorData::new(x, [chunk.len(), 3, OBS_SIZE, OBS_SIZE]),
                device,
            );
            let (_, predicted) = encoder.predict(t.clone());
            let scores = encoder
                .visibility_scores(t)
                .into_data()
                .try_to_vec::<f32>()
                .expect("f32 scores");
            let predicted = predicted
                .into_data()
                .try_to_vec::<f32>()
                .expect("f32 depth");
            for (i, &s) in chunk.iter().enumerate() {
                for &c in w.scene.id.room.targets() {
                    scored
                        .entry(c.name())
                        .or_default()
                        .push((scores[i * classes + c.id()], w.sees(s, c)));
                }
            }
            for (p, d) in predicted.iter().zip(&depth) {
                abs += ((p - d) / DEPTH_SCALE).abs() as f64;
                total += 1;
            }
            frames += chunk.len();
        }
    }
    let per_target: BTreeMap<String, f64> = scored
        .iter_mut()
        .filter_map(|(name, v)| Some((name.to_string(), roc_auc(v)?)))
        .collect();
    ProbeReport {
        target_visibility_auc: per_target.values().sum::<f64>() / per_target.len().max(1) as f64,
        per_target,
        depth_mae_m: abs / total.max(1) as f64,
        frames,
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::scene::{SceneId, Split};

    /// The probe of an untrained encoder scores every target of the room and reads the AUC as a
    /// probability; on a probe of one scene, every frame is counted once.
    #[test]
    fn the_probe_scores_every_target_of_the_scenes_rooms() {
        let device = Device::flex();
        let id = SceneId::all_in(Split::Val)[0];
        let world = World::generate(id);
        let report = probe_encoder(&Encoder::new(&device), &[&world], 40, &device);
        assert_eq!(report.frames, world.state_count().div_ceil(40));
        let targets: Vec<&str> = id.room.targets().iter().map(|c| c.name()).collect();
        assert!(!report.per_target.is_empty(), "no target was scored");
        let mean = report.per_target.values().sum::<f64>() / report.per_target.len() as f64;
        assert!((report.target_visibility_auc - mean).abs() < 1e-12);
        for (name, auc) in &report.per_target {
            assert!(
                targets.contains(&name.as_str()),
                "{name} is not a target of {id}"
            );
            assert!((0.0..=1.0).contains(auc));
        }
        assert!(report.depth_mae_m.is_finite() && report.depth_mae_m > 0.0);
    }
}
