//! spatial-nav: *Visual Navigation with Spatial Attention* (Mayo, Hazan, Tal, CVPR 2021) in Rust.
//!
//! The simulator half (catalog, scene, generate, render, rules, world, episodes, env, metrics,
//! agents, topdown, image) uses no threads, files or clocks, so it runs unchanged in wasm.
//! See ARCHITECTURE.md for the module map.

pub mod agents;
pub mod catalog;
pub mod env;
pub mod episodes;
pub mod generate;
pub mod image;
pub mod metrics;
pub mod render;
pub mod rng;
pub mod rules;
pub mod scene;
pub mod topdown;
pub mod world;
