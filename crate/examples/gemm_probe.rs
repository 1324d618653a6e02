// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use burn::tensor::Distribution;
use std::time::Instant;

fn time(a: &Tensor<2>, b: &Tensor<2>, reps: usize) -> f64 {
    let _ = a.clone().matmul(b.clone()).into_data();
    let t = Instant::now();
    for _ in 0..reps {
        let _ = a.clone().matmul(b.clone()).into_data();
    }
    t.elapsed().as_secs_f64() / reps as f64 * 1e3
}

fn main() {
    let device = Device::flex();
    let w = Tensor::<2>::random([3136, 2048], Distribution::Uniform(-1.0, 1.0), &device);
    let wt = Tensor::<2>::from_data(w.clone().transpose().into_data(), &device);
    let dg = |m| Tensor::<2>::random([m, 2048], Distribution::Uniform(-1.0, 1.0), &device);
    for m in [1usize, 3, 6, 12, 72] {
        let x = Tensor::<2>::random([m, 3136], Distribution::Uniform(-1.0, 1.0), &device);
        println!(
            "m={m}: x·W {:.2} ms, x·(Wᵀ)ᵀ {:.2} ms, dG·Wᵀ(view) {:.2} ms, dG·Wᵀ(copy) {:.2} ms",
            time(&x, &w, 30),
            time(&x, &wt.clone().transpose(), 30),
            time(&dg(m), &w.clone().transpose(), 30),
            time(&dg(m), &wt, 30),
        );
    }
}
