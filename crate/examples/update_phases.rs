//! Diagnostic: one training round split into rollout (forward), backward with the tape's
//! gradients and clipping, and the optimiser, under an update rule (`-- rounds` (default) or
//! `-- mean`), on 8 training scenes, rounds 185–205 of an untrained ours.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use spatial_nav::a2c::{a2c_loss, round_gradients, UpdateRule};
use spatial_nav::amsgrad::Amsgrad;
use spatial_nav::encoder::{Encoder, FEATURE_DIM};
use spatial_nav::episodes::TrainingSampler;
use spatial_nav::model::{ModelConfig, ModelKind, Policy};
use spatial_nav::rng::Rng;
use spatial_nav::rollout::FeatureCache;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::words::WordVectors;
use spatial_nav::world::World;
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let rule = UpdateRule::parse(&std::env::args().nth(1).unwrap_or("rounds".into()))
        .unwrap_or_else(|e| panic!("{e}"));
    let device = Device::flex();
    let ad = device.clone().autodiff();
    let words = WordVectors::builtin();
    let config = ModelConfig::new(ModelKind::Ours, FEATURE_DIM, words.dim());
    let mut policy = Policy::new(config, 1, &ad);
    let mut optim = Amsgrad::savn();
    let mut rng = Rng::new(3);
    let ids: Vec<SceneId> = SceneId::all_in(Split::Train)
        .into_iter()
        .filter(|id| id.index <= 2)
        .collect();
    let worlds: Vec<Arc<World>> = ids
        .iter()
        .map(|&id| Arc::new(World::generate(id)))
        .collect();
    let mut sampler = TrainingSampler::new(worlds, 5);
    let mut cache = FeatureCache::new(Encoder::new(&device), device.clone());
    let (mut tf, mut tb, mut to, mut steps) = (0.0, 0.0, 0.0, 0);
    for k in 0..205 {
        let t = Instant::now();
        let (loss, tape, stats) =
            a2c_loss(&policy, &mut cache, &mut sampler, &words, &mut rng, 12, &ad);
        let t1 = t.elapsed().as_secs_f64();
        let (grads, _) = round_gradients(rule, loss, tape, stats.episodes);
        let t2 = t.elapsed().as_secs_f64();
        policy = optim.step(1e-4, policy, &grads);
        let t3 = t.elapsed().as_secs_f64();
        if k >= 185 {
            tf += t1;
            tb += t2 - t1;
            to += t3 - t2;
            steps += stats.steps;
        }
    }
    println!("per update: rollout+forward {:.0} ms, backward+dW {:.0} ms, adam {:.0} ms; {:.1} steps/update; {:.0} env steps/s",
        tf / 20.0 * 1e3, tb / 20.0 * 1e3, to / 20.0 * 1e3, steps as f64 / 20.0, steps as f64 / (tf + tb + to));
}
