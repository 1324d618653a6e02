//! Diagnostic: Random's Success on training episodes drawn under each curriculum cap on L
//! (training step cap 30), the floor a policy in a capped phase of training must beat.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use spatial_nav::agents::{run_episode, RandomAgent};
use spatial_nav::episodes::TrainingSampler;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::world::World;
use std::sync::Arc;

fn main() {
    let worlds: Vec<Arc<World>> = SceneId::all_in(Split::Train)
        .into_iter()
        .filter(|id| id.index % 5 == 1)
        .map(|id| Arc::new(World::generate(id)))
        .collect();
    for cap in [2u32, 4, 6, 9, 12, 16, 20, 30] {
        let mut sampler = TrainingSampler::new(worlds.clone(), u64::from(cap));
        sampler.set_max_optimal(Some(cap));
        let n = 2000;
        let mut wins = 0;
        for i in 0..n {
            let (w, e) = sampler.sample();
            let mut agent = RandomAgent::new();
            let (o, _) = run_episode(&w, &mut agent, &e, i as u64).expect("episode runs");
            wins += o.success as usize;
        }
        println!(
            "L <= {cap:2}: Random Success {:.1}%",
            100.0 * wins as f64 / n as f64
        );
    }
}
