//! Diagnostic: does a trained agent use the target? Plays every `stride`-th fixed test episode
//! twice with the same action streams: once with the target's word vector, once with the vector
//! of another target class (a fixed derangement of the 18 targets), success still judged against
//! the true target. An agent that ignores its target scores the same both ways.
//!
//! `cargo run --release --example target_sensitivity -- web/weights/ours.json 2`
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use spatial_nav::artifacts::{load_encoder, load_policy, Manifest};
use spatial_nav::catalog::ObjectClass;
use spatial_nav::episodes::fixed_set;
use spatial_nav::rollout::{run_policy_episodes, FeatureCache};
use spatial_nav::scene::Split;
use spatial_nav::words::WordVectors;
use spatial_nav::world::World;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The built-in table with every target class given the vector of the next target class (in
/// catalog order, cyclically); non-target classes keep their own.
fn swapped_targets(table: &str) -> WordVectors {
    let mut t: serde_json::Value = serde_json::from_str(table).expect("built-in table is JSON");
    let names: Vec<String> = t["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let vectors = t["vectors"].as_array().unwrap().clone();
    let targets: Vec<usize> = ObjectClass::ALL
        .iter()
        .filter(|c| c.is_target())
        .map(|c| {
            names
                .iter()
                .position(|n| n == c.name())
                .expect("class in table")
        })
        .collect();
    for (k, &i) in targets.iter().enumerate() {
        t["vectors"][i] = vectors[targets[(k + 1) % targets.len()]].clone();
    }
    WordVectors::from_json(&t.to_string()).expect("swapped table parses")
}

fn main() {
    let mut args = std::env::args().skip(1);
    let weights = args
        .next()
        .unwrap_or_else(|| "web/weights/ours.json".into());
    let stride: usize = args.next().map(|s| s.parse().unwrap()).unwrap_or(2);
    let device = Device::flex();
    let read_manifest =
        |p: &Path| Manifest::from_json(&std::fs::read_to_string(p).unwrap()).unwrap();
    let policy_path = Path::new(&weights);
    let dir = policy_path.parent().unwrap();
    let words = WordVectors::builtin();
    let policy = load_policy(
        &read_manifest(policy_path),
        &std::fs::read(policy_path.with_extension("bpk")).unwrap(),
        None,
        words.id(),
        &device,
    )
    .unwrap();
    let encoder = load_encoder(
        &read_manifest(&dir.join("encoder.json")),
        &std::fs::read(dir.join("encoder.bpk")).unwrap(),
        &device,
    )
    .unwrap();
    let set = fixed_set(Split::Test).unwrap();
    let episodes: Vec<_> = set.episodes.iter().step_by(stride).cloned().collect();
    let worlds: HashMap<_, _> = set
        .scenes()
        .into_iter()
        .map(|id| (id, Arc::new(World::generate(id))))
        .collect();
    let swapped = swapped_targets(include_str!("../data/word_vectors_minilm.json"));
    let mut cache = FeatureCache::new(encoder, device.clone());
    for (label, table) in [
        ("true target word", &words),
        ("another target's word", &swapped),
    ] {
        let results = run_policy_episodes(
            &policy,
            true,
            &mut cache,
            table,
            &worlds,
            &episodes,
            0,
            0,
            25,
            &device,
            |_| {},
        );
        let n = results.len() as f64;
        let wins = results.iter().filter(|(o, _)| o.success).count() as f64;
        let steps: usize = results.iter().map(|(_, a)| a.len()).sum();
        println!(
            "{weights}: {label}: Success {:.1}% over {} test episodes, {:.1} actions per episode",
            100.0 * wins / n,
            results.len(),
            steps as f64 / n
        );
    }
}
