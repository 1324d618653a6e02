//! Diagnostic: how well does the frozen encoder's supervision head tell whether a target is
//! visible (SAVN's rule) in a state? ROC AUC of the most confident cell's presence score, per
//! target, over every `stride`-th state of the 20 validation scenes (`-- 5` for every 5th).
use burn::prelude::*;
use burn::tensor::activation::sigmoid;
use burn::tensor::TensorData;
use spatial_nav::artifacts::{load_encoder, Manifest};
use spatial_nav::metrics::roc_auc;
use spatial_nav::observe::{observation_chw, OBS_SIZE};
use spatial_nav::render::Frame;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::world::World;

fn main() {
    let device = Device::flex();
    let m =
        Manifest::from_json(&std::fs::read_to_string("web/weights/encoder.json").unwrap()).unwrap();
    let bytes = std::fs::read("web/weights/encoder.bpk").unwrap();
    let enc = load_encoder(&m, &bytes, &device).unwrap();
    let stride: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(7);
    // Per target: (most confident cell's sigmoid score, visible by SAVN's rule) of every state.
    let mut results: std::collections::BTreeMap<String, Vec<(f32, bool)>> = Default::default();
    for id in SceneId::all_in(Split::Val) {
        let w = World::generate(id);
        let mut frame = Frame::default();
        let states: Vec<u32> = (0..w.state_count() as u32).step_by(stride).collect();
        for chunk in states.chunks(64) {
            let mut x = Vec::new();
            for &s in chunk {
                x.extend(observation_chw(&w.scene, w.pose(s), &mut frame));
            }
            let t = Tensor::<4>::from_data(
                TensorData::new(x, [chunk.len(), 3, OBS_SIZE, OBS_SIZE]),
                &device,
            );
            let (logits, _) = enc.predict(t);
            let pr = sigmoid(logits)
                .max_dim(1)
                .into_data()
                .try_to_vec::<f32>()
                .unwrap();
            let nc = spatial_nav::catalog::ObjectClass::count();
            for (i, &s) in chunk.iter().enumerate() {
                for &c in id.room.targets() {
                    results
                        .entry(c.name().to_string())
                        .or_default()
                        .push((pr[i * nc + c.id()], w.sees(s, c)));
                }
            }
        }
        eprintln!("{id} done");
    }
    let mut mean = Vec::new();
    for (k, scored) in results.iter_mut() {
        let visible = scored.iter().filter(|x| x.1).count();
        let auc = roc_auc(scored).unwrap_or(f64::NAN);
        mean.push(auc);
        println!(
            "{k:14} visible {visible:5} of {:6} ({:4.1}%)  AUC {auc:.3}",
            scored.len(),
            100.0 * visible as f64 / scored.len() as f64,
        );
    }
    println!(
        "mean AUC {:.3}",
        mean.iter().sum::<f64>() / mean.len() as f64
    );
}
