//! Rescales an encoder pretrained before `encoder::normalise_features` existed to unit-RMS
//! features (its predictions are unchanged), from 2,000 frames at uniformly drawn states of the
//! 80 training scenes, and rewrites its artifact in place. `train --stage encoder` does this
//! itself now; this is how the shipped encoder was migrated:
//! `cargo run --release --example normalise_encoder -- web/weights`.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use spatial_nav::artifacts::{load_encoder, module_bytes, write_atomic, Manifest};
use spatial_nav::encoder::normalise_features;
use spatial_nav::observe::observation_chw;
use spatial_nav::render::Frame;
use spatial_nav::rng::Rng;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::world::World;
use std::path::PathBuf;

fn main() -> Result<(), String> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "web/weights".into()),
    );
    let device = Device::flex();
    let read = |name: &str| {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))
    };
    let old = Manifest::from_json(&String::from_utf8_lossy(&read("encoder.json")?))?;
    let encoder = load_encoder(&old, &read("encoder.bpk")?, &device)?;
    let mut rng = Rng::new(21);
    let mut frame = Frame::default();
    let mut chw = Vec::new();
    let mut n = 0;
    for id in SceneId::all_in(Split::Train) {
        let w = World::generate(id);
        for _ in 0..25 {
            let s = rng.below(w.state_count()) as u32;
            chw.extend(observation_chw(&w.scene, w.pose(s), &mut frame));
            n += 1;
        }
    }
    let scaled = normalise_features(encoder, &chw, n, &device);
    let bytes = module_bytes(scaled.clone());
    let mut m = Manifest::new(old.kind, &bytes, scaled.num_params());
    m.encoder_val = old.encoder_val;
    m.training_episodes = old.training_episodes;
    write_atomic(&dir.join("encoder.bpk"), &bytes)?;
    write_atomic(&dir.join("encoder.json"), m.to_json().as_bytes())?;
    println!(
        "rescaled {} frames' features to unit RMS; new SHA-256 {}",
        n, m.sha256
    );
    Ok(())
}
