//! The paper's Figures 2, 4 and 5 on our test episodes, as PNG, drawn from the shipped weights:
//! Fig. 5 the β proportions over the steps of the test episodes, and against the optimal
//! actions left to the target (the paper's claim that target attention grows near the target),
//! Fig. 2 a path-sampling strip of one episode (map, views and the four attention maps at chosen
//! steps), Fig. 4 four top-down comparisons of ours and SAVN (or any agent) on the same episodes.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use spatial_nav::app::App;
use spatial_nav::figures::{
    attention_overlay, beta_bars, beta_chart, beta_shares, captioned, column, row, BarAxis,
};
use spatial_nav::image::Image;
use spatial_nav::live::StepView;
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    about = "Draw the paper's Figures 2, 4 and 5 (PNG) from trained weights on the fixed episodes"
)]
struct Args {
    /// Folder holding the encoder (encoder.json + .bpk) and the agents named by --ours and
    /// --against.
    #[arg(long, default_value = "web/weights")]
    weights: PathBuf,
    /// The agent with attention drawn in Figs. 2 and 5 and in red in Fig. 4: a policy's name in
    /// --weights (NAME.json + NAME.bpk), or the path of its manifest (PATH.json, PATH.bpk beside).
    #[arg(long, default_value = "ours-adaptive")]
    ours: String,
    /// The agent compared in blue in Fig. 4 (the paper's is SAVN), named as --ours.
    #[arg(long, default_value = "savn-int8")]
    against: String,
    /// Output folder for fig2_path.png, fig4_side_by_side.png, fig5_beta.png,
    /// fig5_beta_distance.png and figures.json.
    #[arg(long, default_value = "docs/figures")]
    out: PathBuf,
    /// Split whose fixed episodes are played: val or test.
    #[arg(long, default_value = "test", value_parser = ["val", "test"])]
    split: String,
    /// Play every K-th episode of the split (1 = all 1000; the set is ordered by room and scene,
    /// so any K keeps every room and scene).
    #[arg(long, default_value_t = 1)]
    stride: usize,
    /// Steps shown in the β chart (later steps are rare).
    #[arg(long, default_value_t = 60)]
    beta_steps: usize,
    /// The distance chart shows the optimal actions left from 1 up to the largest count with at
    /// least this many views.
    #[arg(long, default_value_t = 50)]
    min_views: usize,
}

/// One played episode: every step's view (before the action) and what the agent computed.
struct Played {
    index: usize,
    steps: Vec<StepView>,
    success: bool,
}

/// Loads a policy or the encoder named as `--ours` takes it: a name in `dir`, or a manifest's
/// path; returns the name the page knows the agent by.
fn load(app: &mut App, dir: &Path, name: &str) -> Result<String, String> {
    let stem = if name.ends_with(".json") || name.contains('/') {
        PathBuf::from(name.strip_suffix(".json").unwrap_or(name))
    } else {
        dir.join(name)
    };
    let read = |ext: &str| {
        let p = stem.with_extension(ext);
        std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let manifest = String::from_utf8(read("json")?).map_err(|e| format!("{name}.json: {e}"))?;
    let bytes = read("bpk")?;
    if name == "encoder" {
        app.load_encoder(&manifest, &bytes)
            .map(|_| name.to_string())
    } else {
        app.load_policy(&manifest, &bytes)
            .map(|info| info.name)
            .map_err(|e| format!("{}: {e}", stem.display()))
    }
}

/// Plays fixed episode `index` for `agent` to its end and leaves the run open (for its map);
/// with `frame_size`, also returns the view before each step (size² RGB).
fn play_open(
    app: &mut App,
    agent: &str,
    split: &str,
    index: usize,
    frame_size: Option<usize>,
) -> Result<(u32, Vec<Image>, Vec<StepView>), String> {
    let run = app.start_fixed(agent, split, index)?;
    let mut frames = Vec::new();
    let mut steps = Vec::new();
    loop {
        if let Some(size) = frame_size {
            frames.push(app.frame(run, size)?);
        }
        let v = app.step(run, None)?;
        let done = v.done;
        steps.push(v);
        if done {
            return Ok((run, frames, steps));
        }
    }
}

fn play(app: &mut App, agent: &str, split: &str, index: usize) -> Result<Played, String> {
    let (run, _, steps) = play_open(app, agent, split, index, None)?;
    app.close(run);
    let success = steps.last().is_some_and(|v| v.success);
    Ok(Played {
        index,
        steps,
        success,
    })
}

fn save(img: &Image, path: &Path) -> Result<(), String> {
    std::fs::write(path, img.to_png())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {} ({}×{})", path.display(), img.width, img.height);
    Ok(())
}

fn verdict(v: &StepView) -> String {
    format!(
        "{} P={} L={} SPL={:.0}%",
        if v.success { "success" } else { "failure" },
        v.step,
        v.optimal,
        100.0 * v.spl
    )
}

fn run(args: Args) -> Result<(), String> {
    let mut app = App::new();
    load(&mut app, &args.weights, "encoder")?;
    let ours_name = load(&mut app, &args.weights, &args.ours)?;
    let other_name = load(&mut app, &args.weights, &args.against)?;
    if ours_name == other_name {
        return Err(format!(
            "--ours and --against are the same agent ({ours_name})"
        ));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let episodes = app.episodes(&args.split)?;
    if args.stride == 0 {
        return Err("--stride must be at least 1".into());
    }
    let played: Vec<usize> = (0..episodes.len()).step_by(args.stride).collect();
    let n = played.len();
    let bar = ProgressBar::new(2 * n as u64).with_style(
        ProgressStyle::with_template("playing [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
            .expect("valid template"),
    );
    let mut ours = Vec::with_capacity(n);
    let mut other = Vec::with_capacity(n);
    for &i in &played {
        ours.push(play(&mut app, &ours_name, &args.split, i)?);
        bar.inc(1);
        other.push(play(&mut app, &other_name, &args.split, i)?);
        bar.inc(1);
    }
    bar.finish_and_clear();

    // Fig. 5: mean β shares at each step over the episodes still running.
    let t_max = args.beta_steps;
    let mut by_step = SharesByBucket::default();
    for p in &ours {
        for (t, v) in p.steps.iter().take(t_max).enumerate() {
            if let Some(s) = v.maps.as_ref().and_then(|m| beta_shares(&m.beta)) {
                by_step.add(t, s);
            }
        }
    }
    // The steps from the first up to the first that no episode reached.
    let steps: Vec<&BucketShares> = by_step
        .buckets()
        .enumerate()
        .take_while(|(t, b)| b.bucket == *t)
        .map(|(_, b)| b)
        .collect();
    let shares: Vec<[f32; 3]> = steps.iter().map(|b| b.mean()).collect();
    let counts: Vec<usize> = steps.iter().map(|b| b.views).collect();
    let overall = {
        let total: f64 = counts.iter().sum::<usize>() as f64;
        let o = steps.iter().fold([0.0f64; 3], |acc, b| {
            [acc[0] + b.sums[0], acc[1] + b.sums[1], acc[2] + b.sums[2]]
        });
        o.map(|x| x / total.max(1.0))
    };
    let title = format!(
        "Fig. 5: beta proportions per step, {ours_name}, {n} {} episodes",
        args.split
    );
    save(
        &beta_chart(&shares, &counts, &title),
        &args.out.join("fig5_beta.png"),
    )?;

    // Fig. 5 against the optimal actions left to the target from the view the step attends.
    let left_buckets = beta_by_actions_left(&ours, &episodes);
    let by_left: Vec<&BucketShares> = left_buckets.buckets().collect();
    let shown: Vec<&BucketShares> = {
        let far = by_left
            .iter()
            .filter(|b| b.views >= args.min_views)
            .map(|b| b.bucket)
            .max()
            .unwrap_or(1);
        by_left
            .iter()
            .rev()
            .filter(|b| b.bucket <= far)
            .copied()
            .collect()
    };
    let labels: Vec<u32> = shown.iter().map(|b| b.bucket as u32).collect();
    let axis = BarAxis {
        labels: &labels,
        title: "optimal actions left to the target (far to near)",
        counted: "views:",
    };
    let title = format!(
        "Fig. 5: beta proportions by distance, {ours_name}, {n} {} episodes",
        args.split
    );
    save(
        &beta_bars(
            &shown.iter().map(|b| b.mean()).collect::<Vec<_>>(),
            &shown.iter().map(|b| b.views).collect::<Vec<_>>(),
            &axis,
            &title,
        ),
        &args.out.join("fig5_beta_distance.png"),
    )?;

    // Fig. 2: the first successful episode of ours with 8 to 30 actions.
    let pick = ours
        .iter()
        .find(|p| p.success && (8..=30).contains(&p.steps.len()))
        .or_else(|| ours.iter().find(|p| p.success))
        .or_else(|| ours.first())
        .ok_or("no episodes played")?;
    let fig2_index = pick.index;
    let (run, frames, views) = play_open(&mut app, &ours_name, &args.split, fig2_index, Some(160))?;
    let map = app.map(run, None, 40.0)?;
    app.close(run);
    let last = views.last().expect("an episode has a step");
    let picks: Vec<usize> = {
        let len = views.len();
        let mut v: Vec<usize> = (0..4).map(|k| k * (len - 1) / 3).collect();
        v.dedup();
        v
    };
    let info = &episodes[fig2_index];
    let mut rows = Vec::new();
    for &t in &picks {
        let maps = views[t]
            .maps
            .as_ref()
            .ok_or(format!("{ours_name} reports no attention"))?;
        let mut cells = vec![captioned(
            &frames[t],
            &[
                format!("step {}: {}", t + 1, views[t].action),
                String::from("view"),
            ],
        )];
        for (name, m) in [
            ("p", &maps.p),
            ("p_g", &maps.p_g),
            ("p_a", &maps.p_a),
            ("p_m", &maps.p_m),
        ] {
            let (im, lo, hi) = attention_overlay(&frames[t], m, 0.55);
            cells.push(captioned(
                &im,
                &[name.to_string(), format!("{lo:.4}..{hi:.4}")],
            ));
        }
        rows.push(row(&cells, 6));
    }
    let strip = column(&rows, 8);
    let head = captioned(
        &map,
        &[
            format!("Fig. 2: {} episode {}", args.split, fig2_index),
            format!("{} {}, {ours_name}", info.scene, info.target),
            verdict(last),
        ],
    );
    save(&row(&[head, strip], 12), &args.out.join("fig2_path.png"))?;

    // Fig. 4: four episodes in different rooms where ours succeeds and the other fails
    // (then any where ours succeeds), ours red, the other blue.
    let mut chosen: Vec<usize> = Vec::new();
    for want_other_fail in [true, false] {
        for (o, b) in ours.iter().zip(&other) {
            let room = episodes[o.index].room;
            if chosen.len() < 4
                && o.success
                && (!want_other_fail || !b.success)
                && !chosen.contains(&o.index)
                && !chosen.iter().any(|&c| episodes[c].room == room)
            {
                chosen.push(o.index);
            }
        }
    }
    let mut panels = Vec::new();
    for &i in &chosen {
        let (o_run, _, o_steps) = play_open(&mut app, &ours_name, &args.split, i, None)?;
        let (b_run, _, b_steps) = play_open(&mut app, &other_name, &args.split, i, None)?;
        let map = app.map(o_run, Some(b_run), 40.0)?;
        app.close(o_run);
        app.close(b_run);
        let e = &episodes[i];
        panels.push(captioned(
            &map,
            &[
                format!("{} episode {i}: {} {}", args.split, e.scene, e.target),
                format!(
                    "{ours_name} (red): {}",
                    verdict(o_steps.last().expect("a step"))
                ),
                format!(
                    "{other_name} (blue): {}",
                    verdict(b_steps.last().expect("a step"))
                ),
            ],
        ));
    }
    if panels.is_empty() {
        return Err(format!(
            "{ours_name} succeeded on no episode: nothing to compare in Fig. 4"
        ));
    }
    save(&row(&panels, 14), &args.out.join("fig4_side_by_side.png"))?;

    let summary = serde_json::json!({
        "split": args.split,
        "episodes": n,
        "stride": args.stride,
        "ours": ours_name,
        "against": other_name,
        "ours_success": ours.iter().filter(|p| p.success).count(),
        "against_success": other.iter().filter(|p| p.success).count(),
        "beta_share_mean": {"target": overall[0], "action": overall[1], "memory": overall[2]},
        "beta_share_by_step": shares.iter().zip(&counts).enumerate().map(|(t, (m, views))| {
            serde_json::json!({
                "step": t + 1, "views": views,
                "target": m[0], "action": m[1], "memory": m[2],
            })
        }).collect::<Vec<_>>(),
        "beta_share_by_actions_left": by_left.iter().map(|b| {
            let m = b.mean();
            serde_json::json!({
                "left": b.bucket, "views": b.views,
                "target": m[0], "action": m[1], "memory": m[2],
            })
        }).collect::<Vec<_>>(),
        "beta_distance_chart_min_views": args.min_views,
        "fig2_episode": fig2_index,
        "fig2_steps": picks.iter().map(|t| t + 1).collect::<Vec<_>>(),
        "fig4_episodes": chosen,
    });
    let path = args.out.join("figures.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary).expect("json"))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("{summary}");
    Ok(())
}

/// β shares summed per bucket (a step of the episode, the optimal actions left), for their means.
#[derive(Default)]
struct SharesByBucket(Vec<BucketShares>);

/// One bucket's summed β shares and how many steps they are over.
#[derive(Default)]
struct BucketShares {
    bucket: usize,
    views: usize,
    sums: [f64; 3],
}

impl BucketShares {
    fn mean(&self) -> [f32; 3] {
        self.sums.map(|s| (s / self.views as f64) as f32)
    }
}

impl SharesByBucket {
    fn add(&mut self, bucket: usize, shares: [f32; 3]) {
        while self.0.len() <= bucket {
            let next = self.0.len();
            self.0.push(BucketShares {
                bucket: next,
                ..BucketShares::default()
            });
        }
        let b = &mut self.0[bucket];
        for (sum, share) in b.sums.iter_mut().zip(shares) {
            *sum += share as f64;
        }
        b.views += 1;
    }

    /// The buckets that hold a step, in order.
    fn buckets(&self) -> impl Iterator<Item = &BucketShares> {
        self.0.iter().filter(|b| b.views > 0)
    }
}

/// β shares grouped by the optimal actions left from the view each step attends (the pose
/// before its action: L for the first step, the previous step's `remaining` after it); views
/// from which the target cannot be reached are left out.
fn beta_by_actions_left(
    played: &[Played],
    episodes: &[spatial_nav::app::EpisodeInfo],
) -> SharesByBucket {
    let mut by_left = SharesByBucket::default();
    for p in played {
        let mut left = Some(episodes[p.index].optimal);
        for v in &p.steps {
            if let (Some(d), Some(s)) = (left, v.maps.as_ref().and_then(|m| beta_shares(&m.beta))) {
                by_left.add(d as usize, s);
            }
            left = v.remaining;
        }
    }
    by_left
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
