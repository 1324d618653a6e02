//! What the binaries share (native only): progress bars, building worlds in parallel, and the
//! process's peak memory. No rule, model or file format lives here.

use crate::scene::SceneId;
use crate::world::World;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// A progress bar of `len` steps drawn with indicatif's `template`.
pub fn progress_bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("the binaries' templates are valid")
            .progress_chars("=> "),
    );
    bar
}

/// Generates the worlds (scene, pose graph, visibility) of `ids` in parallel, with a bar.
pub fn build_worlds(ids: &[SceneId]) -> HashMap<SceneId, Arc<World>> {
    build_worlds_with(ids, World::generate)
}

/// [`build_worlds`] with each world made by `make` (such as [`World::generate_zero_shot`]).
pub fn build_worlds_with(
    ids: &[SceneId],
    make: fn(SceneId) -> World,
) -> HashMap<SceneId, Arc<World>> {
    let bar = progress_bar(
        ids.len() as u64,
        "{msg:>14} [{bar:40}] {pos}/{len} {elapsed_precise}",
    );
    bar.set_message("scenes");
    let worlds = ids
        .par_iter()
        .map(|&id| {
            let world = Arc::new(make(id));
            bar.inc(1);
            (id, world)
        })
        .collect();
    bar.finish_and_clear();
    worlds
}

/// The process's peak resident memory in MB (Linux's VmHWM; `None` elsewhere).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::scene::Split;

    #[test]
    fn build_worlds_builds_each_scene_asked_for() {
        let ids: Vec<SceneId> = SceneId::all_in(Split::Val).into_iter().take(3).collect();
        let worlds = build_worlds(&ids);
        assert_eq!(worlds.len(), 3);
        for id in &ids {
            assert_eq!(worlds[id].scene.id, *id);
        }
    }

    #[test]
    fn peak_rss_is_positive_on_linux() {
        if cfg!(target_os = "linux") {
            assert!(peak_rss_mb().is_some_and(|mb| mb > 0.0));
        }
    }
}
