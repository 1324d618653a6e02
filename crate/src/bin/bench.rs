//! Benchmarks of the simulator, written as named figures to JSON (`--json PATH`).

use clap::Parser;
use spatial_nav::agents::OracleAgent;
use spatial_nav::checksum::{checksum_poses, checksum_worlds, render_checksum};
use spatial_nav::env::{Env, EnvConfig};
use spatial_nav::episodes::fixed_set;
use spatial_nav::render::{render, Channels, Frame};
use spatial_nav::rng::Rng;
use spatial_nav::rules::{Action, Pose};
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::world::World;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Measure render, environment and BFS speed on one thread")]
struct Args {
    /// Write the figures as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Seconds to spend on each figure.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Print only the pixel checksum of COUNT fixed poses at 128² (compared with the wasm build).
    #[arg(long, value_name = "COUNT")]
    checksum: Option<u32>,
}

/// Poses spread over every test scene: the mix a policy sees.
fn sample_poses(worlds: &[Arc<World>], n: usize) -> Vec<(usize, Pose)> {
    let mut rng = Rng::new(17);
    (0..n)
        .map(|_| {
            let w = rng.below(worlds.len());
            let cells = worlds[w].start_cells();
            let (col, row) = cells[rng.below(cells.len())];
            (
                w,
                Pose {
                    col,
                    row,
                    heading: rng.below(8) as u8,
                    horizon: rng.below(2) as u8,
                },
            )
        })
        .collect()
}

fn render_fps(worlds: &[Arc<World>], poses: &[(usize, Pose)], size: usize, seconds: f64) -> f64 {
    let mut frame = Frame::new(size);
    let start = Instant::now();
    let mut n = 0usize;
    while start.elapsed().as_secs_f64() < seconds {
        for &(w, p) in poses {
            render(
                &worlds[w].scene,
                &p.camera(),
                size,
                Channels::All,
                &mut frame,
            );
        }
        n += poses.len();
    }
    n as f64 / start.elapsed().as_secs_f64()
}

fn main() {
    let args = Args::parse();
    if let Some(count) = args.checksum {
        let worlds = checksum_worlds();
        println!(
            "{}",
            render_checksum(&worlds, &checksum_poses(&worlds, count as usize), 128)
        );
        return;
    }
    let ids = SceneId::all_in(Split::Test);
    eprintln!("building {} test scenes...", ids.len());
    let worlds: Vec<Arc<World>> = ids
        .iter()
        .map(|&id| Arc::new(World::generate(id)))
        .collect();
    let poses = sample_poses(&worlds, 2000);
    let mut figures: BTreeMap<&str, f64> = BTreeMap::new();
    figures.insert(
        "render_fps_128",
        render_fps(&worlds, &poses, 128, args.seconds),
    );
    eprintln!("render_fps_128 {:.0}", figures["render_fps_128"]);
    figures.insert(
        "render_fps_300",
        render_fps(&worlds, &poses, 300, args.seconds),
    );
    eprintln!("render_fps_300 {:.0}", figures["render_fps_300"]);

    // Environment steps with random actions, rendering 128² RGB observations.
    let set = fixed_set(Split::Test).expect("committed test set");
    let mut rng = Rng::new(5);
    let start = Instant::now();
    let mut steps = 0usize;
    let mut k = 0usize;
    while start.elapsed().as_secs_f64() < args.seconds {
        let ep = &set.episodes[k % set.episodes.len()];
        k += 1;
        let w = &worlds[ids.iter().position(|&i| i == ep.scene).expect("test scene")];
        let mut env = Env::new(
            w.clone(),
            EnvConfig {
                frame_size: 128,
                training: true,
            },
        );
        env.reset(ep).expect("valid episode");
        loop {
            // Done is excluded so episodes run to the cap: this measures stepping, not resets.
            let a = Action::ALL[rng.below(5)];
            steps += 1;
            let s = env.step(a).expect("step");
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    figures.insert(
        "env_steps_per_s",
        steps as f64 / start.elapsed().as_secs_f64(),
    );
    eprintln!("env_steps_per_s {:.0}", figures["env_steps_per_s"]);

    // BFS: distance field of one episode's target over its scene's pose graph.
    let start = Instant::now();
    let mut n = 0usize;
    let mut oracle = OracleAgent::default();
    while start.elapsed().as_secs_f64() < args.seconds {
        let ep = &set.episodes[n % set.episodes.len()];
        let w = &worlds[ids.iter().position(|&i| i == ep.scene).expect("test scene")];
        spatial_nav::agents::Agent::begin(&mut oracle, w, ep, 0);
        n += 1;
    }
    figures.insert(
        "bfs_ms_per_episode",
        1000.0 * start.elapsed().as_secs_f64() / n as f64,
    );
    eprintln!("bfs_ms_per_episode {:.3}", figures["bfs_ms_per_episode"]);

    // Whole-scene build (generation + pose graph + visibility renders), for reference.
    let start = Instant::now();
    for &id in ids.iter().take(8) {
        let _ = World::generate(id);
    }
    figures.insert(
        "world_build_ms",
        1000.0 * start.elapsed().as_secs_f64() / 8.0,
    );
    eprintln!("world_build_ms {:.1}", figures["world_build_ms"]);

    let json = serde_json::to_string_pretty(&figures).expect("figures serialise");
    println!("{json}");
    if let Some(path) = args.json {
        std::fs::write(&path, json + "\n")
            .unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    }
}
