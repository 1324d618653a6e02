//! The simulator: scenes, the generator, the renderer, AI2-THOR/SAVN's rules, the pose graph,
//! the episode sets, the environment, the metrics, the scripted agents and object detections.
//! No burn, no threads, no files and no clocks (the test
//! `layers::sim_uses_no_burn_threads_files_or_clocks` checks it), so every line runs unchanged in
//! wasm.

pub mod agents;
pub mod catalog;
pub mod checksum;
pub mod detect;
pub mod env;
pub mod episodes;
pub mod generate;
pub mod metrics;
pub mod observe;
pub mod render;
pub mod rng;
pub mod rules;
pub mod scene;
pub mod scene_graph;
pub mod world;
