// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use spatial_nav::encoder::Encoder;
use spatial_nav::observe::OBS_SIZE;
use std::time::Instant;

fn main() {
    let device = Device::flex();
    let enc = Encoder::new(&device);
    for n in [1usize, 10, 40, 64] {
        let frames = vec![0.5f32; n * 3 * OBS_SIZE * OBS_SIZE];
        let _ = enc.features_of(&frames, n, &device);
        let t = Instant::now();
        for _ in 0..5 {
            let _ = enc.features_of(&frames, n, &device);
        }
        println!(
            "batch {n}: {:.2} ms per frame",
            t.elapsed().as_secs_f64() / 5.0 / n as f64 * 1e3
        );
    }
}
