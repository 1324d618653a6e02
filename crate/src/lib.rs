//! spatial-nav: *Visual Navigation with Spatial Attention* (Mayo, Hazan, Tal, CVPR 2021) in Rust.
//!
//! The simulator half (catalog, scene, generate, render, rules, world, episodes, env, metrics,
//! agents, topdown, image) uses no threads, files or clocks, so it runs unchanged in wasm.
//! See ARCHITECTURE.md for the module map.

pub mod agents;
#[cfg(feature = "learn")]
pub mod app;
pub mod catalog;
pub mod checksum;
pub mod env;
pub mod episodes;
pub mod figures;
pub mod generate;
pub mod image;
pub mod metrics;
pub mod render;
pub mod results;
pub mod rng;
pub mod rules;
pub mod scene;
pub mod topdown;
#[cfg(target_arch = "wasm32")]
pub mod wasm_abi;
#[cfg(all(feature = "web", target_arch = "wasm32"))]
pub mod web;
pub mod world;

/// Worlds shared by tests: built once per process, in parallel.
#[cfg(test)]
pub(crate) mod testutil {
    use crate::scene::{SceneId, Split};
    use crate::world::World;
    use rayon::prelude::*;
    use std::sync::{Arc, OnceLock};

    pub fn worlds(split: Split) -> &'static [Arc<World>] {
        static SETS: [OnceLock<Vec<Arc<World>>>; 3] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new()];
        let k = match split {
            Split::Train => 0,
            Split::Val => 1,
            Split::Test => 2,
        };
        SETS[k].get_or_init(|| {
            SceneId::all_in(split)
                .par_iter()
                .map(|&id| Arc::new(World::generate(id)))
                .collect()
        })
    }
}
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod a2c;
#[cfg(feature = "learn")]
pub mod adapt;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod amsgrad;
#[cfg(feature = "learn")]
pub mod artifacts;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod checkpoint;
#[cfg(feature = "learn")]
pub mod encoder;
#[cfg(feature = "learn")]
pub mod live;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod meta;
#[cfg(feature = "learn")]
pub mod model;
pub mod observe;
pub mod plot;
#[cfg(feature = "learn")]
pub mod probe;
pub mod returns;
#[cfg(feature = "learn")]
pub mod rollout;
#[cfg(feature = "learn")]
pub mod tape;
pub mod words;
