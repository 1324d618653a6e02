//! Diagnostic: the scale of the frozen encoder's features (mean, RMS, share of zeros) over
//! frames of the validation scenes — what the policies' first layers are initialised against.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use spatial_nav::artifacts::{load_encoder, Manifest};
use spatial_nav::observe::{observation_chw, OBS_SIZE};
use spatial_nav::render::Frame;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::world::World;

fn main() {
    let device = Device::flex();
    let read = |p: &str| std::fs::read(p).unwrap_or_else(|e| panic!("{p}: {e}"));
    let m =
        Manifest::from_json(&String::from_utf8(read("web/weights/encoder.json")).unwrap()).unwrap();
    let enc = load_encoder(&m, &read("web/weights/encoder.bpk"), &device).unwrap();
    let mut frame = Frame::default();
    let (mut sum, mut sq, mut zeros, mut n) = (0.0f64, 0.0f64, 0usize, 0usize);
    for id in SceneId::all_in(Split::Val).into_iter().step_by(4) {
        let w = World::generate(id);
        let mut x = Vec::new();
        let states: Vec<u32> = (0..w.state_count() as u32).step_by(97).take(32).collect();
        for &s in &states {
            x.extend(observation_chw(&w.scene, w.pose(s), &mut frame));
        }
        let _ = OBS_SIZE;
        for v in enc.features_of(&x, states.len(), &device) {
            sum += v as f64;
            sq += (v * v) as f64;
            zeros += (v == 0.0) as usize;
            n += 1;
        }
    }
    println!(
        "features: mean {:.3}, rms {:.3}, zeros {:.1}% over {n} values",
        sum / n as f64,
        (sq / n as f64).sqrt(),
        100.0 * zeros as f64 / n as f64
    );
}
