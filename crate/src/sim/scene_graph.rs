//! The object-relation graph of the Scene Prior agent (Yang et al. 2018, as SAVN implements it;
//! docs/ADAPTIVE.md §7). SAVN's adjacency comes from Visual Genome's relations; ours comes from
//! our generator's training scenes: two object classes are related when instances of them stand
//! within [`NEAR_M`] of each other in at least [`NEAR_SHARE`] of the training scenes that hold
//! both (a toaster on a counter, a pillow on a bed, soap by a sink). Structure (floor, wall,
//! ceiling) is left out: it is in every frame and every room, so its edges would say nothing.
//!
//! The graph is committed (`crate/data/scene_prior_graph.json`, written by `eval write-data`)
//! and a test checks it against the training scenes.

use crate::catalog::ObjectClass;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// Two instances are near when their footprints are at most this far apart (metres).
pub const NEAR_M: f32 = 1.0;
/// Share of the training scenes holding both classes in which they must be near.
pub const NEAR_SHARE: f64 = 0.5;
/// A pair must be near in at least this many training scenes.
pub const MIN_SCENES: usize = 2;

/// The graph's nodes (object classes) and its undirected edges, as committed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneGraph {
    /// Class names, in `ObjectClass` order.
    pub nodes: Vec<String>,
    /// Pairs of node indices (i < j), sorted.
    pub edges: Vec<(usize, usize)>,
    /// Training scenes counted.
    pub scenes: usize,
}

/// The committed graph's JSON.
pub const COMMITTED_JSON: &str = include_str!("../../data/scene_prior_graph.json");

/// The graph's node classes: every class but the structure.
pub fn node_classes() -> Vec<ObjectClass> {
    ObjectClass::ALL
        .iter()
        .copied()
        .filter(|c| {
            !matches!(
                c,
                ObjectClass::Floor | ObjectClass::Wall | ObjectClass::Ceiling
            )
        })
        .collect()
}

impl SceneGraph {
    /// The graph of `scenes` (the training scenes) by the rule of the module doc.
    pub fn from_scenes(scenes: &[&Scene]) -> SceneGraph {
        let nodes = node_classes();
        let n = nodes.len();
        let index = |c: ObjectClass| nodes.iter().position(|&k| k == c);
        let (mut both, mut near) = (vec![0usize; n * n], vec![0usize; n * n]);
        for scene in scenes {
            let mut present = vec![false; n];
            let mut close = vec![false; n * n];
            for a in &scene.instances {
                let Some(i) = index(a.class) else { continue };
                present[i] = true;
                for b in &scene.instances {
                    let Some(j) = index(b.class) else { continue };
                    if i != j && a.footprint.gap_to(&b.footprint) <= NEAR_M {
                        close[i * n + j] = true;
                    }
                }
            }
            for i in 0..n {
                for j in 0..n {
                    if present[i] && present[j] {
                        both[i * n + j] += 1;
                    }
                    if close[i * n + j] {
                        near[i * n + j] += 1;
                    }
                }
            }
        }
        let edges = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .filter(|&(i, j)| {
                let (k, m) = (near[i * n + j], both[i * n + j]);
                k >= MIN_SCENES && k as f64 >= NEAR_SHARE * m as f64
            })
            .collect();
        SceneGraph {
            nodes: nodes.iter().map(|c| c.name().to_string()).collect(),
            edges,
            scenes: scenes.len(),
        }
    }

    /// The committed graph; an error when it does not name this build's node classes.
    pub fn committed() -> Result<SceneGraph, String> {
        let g: SceneGraph = serde_json::from_str(COMMITTED_JSON)
            .map_err(|e| format!("scene_prior_graph.json: {e}"))?;
        let expected: Vec<String> = node_classes()
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        if g.nodes != expected {
            return Err("scene_prior_graph.json names other classes than this build's catalogue; regenerate it with `cargo run --release --bin eval -- write-data crate/data`".into());
        }
        if g.edges.iter().any(|&(i, j)| i >= j || j >= g.nodes.len()) {
            return Err("scene_prior_graph.json has an edge outside its nodes".into());
        }
        Ok(g)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the graph serialises") + "\n"
    }

    /// SAVN's `normalize_adj`: D^{-1/2} Aᵀ D^{-1/2} with D the degrees of the 0/1 adjacency A,
    /// no self-loops, a node without edges a zero row (row-major, nodes × nodes). A is
    /// symmetric, so Aᵀ = A.
    pub fn normalised_adjacency(&self) -> Vec<f32> {
        let n = self.nodes.len();
        let mut degree = vec![0.0f64; n];
        for &(i, j) in &self.edges {
            degree[i] += 1.0;
            degree[j] += 1.0;
        }
        let inv_sqrt: Vec<f64> = degree
            .iter()
            .map(|&d| if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 })
            .collect();
        let mut a = vec![0.0f32; n * n];
        for &(i, j) in &self.edges {
            let v = (inv_sqrt[i] * inv_sqrt[j]) as f32;
            a[i * n + j] = v;
            a[j * n + i] = v;
        }
        a
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::scene::Split;

    /// The committed graph is the one the training scenes give today.
    #[test]
    fn the_committed_graph_is_the_training_scenes_graph() {
        let worlds = crate::testutil::worlds(Split::Train);
        let scenes: Vec<&Scene> = worlds.iter().map(|w| &w.scene).collect();
        let fresh = SceneGraph::from_scenes(&scenes);
        assert_eq!(
            SceneGraph::committed().unwrap(),
            fresh,
            "regenerate crate/data with `eval write-data crate/data`"
        );
        // Relations a reader expects hold, and unrelated rooms' objects are not joined.
        let id = |name: &str| fresh.nodes.iter().position(|n| n == name).unwrap();
        let edge = |a: &str, b: &str| {
            let (i, j) = (id(a).min(id(b)), id(a).max(id(b)));
            fresh.edges.contains(&(i, j))
        };
        assert!(edge("Toaster", "CounterTop"));
        assert!(edge("Pillow", "Bed"));
        assert!(!edge("Toilet", "Fridge"));
    }

    /// D^{-1/2} A D^{-1/2} by hand on a path 0 – 1 – 2 plus an isolated node 3.
    #[test]
    fn normalised_adjacency_by_hand() {
        let g = SceneGraph {
            nodes: vec!["a".into(), "b".into(), "c".into(), "d".into()],
            edges: vec![(0, 1), (1, 2)],
            scenes: 0,
        };
        let a = g.normalised_adjacency();
        let r = 1.0 / 2f32.sqrt(); // degrees 1, 2, 1: 1/√(1·2)
        let expected = [
            0.0, r, 0.0, 0.0, //
            r, 0.0, r, 0.0, //
            0.0, r, 0.0, 0.0, //
            0.0, 0.0, 0.0, 0.0,
        ];
        for (x, y) in a.iter().zip(expected) {
            assert!((x - y).abs() < 1e-6, "{a:?}");
        }
    }
}
