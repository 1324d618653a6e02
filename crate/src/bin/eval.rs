//! The native evaluator: scores an agent on the fixed validation or test episodes (or a given or
//! freshly sampled set) and prints the paper's table; its other subcommands probe the encoder,
//! print the tables of a reproduced grid, difference two agents' reports, chart training logs,
//! draw a scene and regenerate the committed data. The older spelling of each (`eval --tables
//! DIR`, ...) still works.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use clap::{Parser, Subcommand};
use rayon::prelude::*;
use spatial_nav::agents::{episode_seed, run_episode, Agent, OracleAgent, RandomAgent};
use spatial_nav::cli::{build_worlds, build_worlds_with, progress_bar};
use spatial_nav::detect::{target_detected_along, DetectorNoise};
use spatial_nav::episodes::{
    generate_set, generate_zero_shot_set, named_set, scene_episodes, Episode, EpisodeSet,
    ZERO_SHOT_NAME,
};
use spatial_nav::metrics::{FailureModes, Outcome, Report};
use spatial_nav::render::Frame;
use spatial_nav::results::{tables_markdown, RunResult};
use spatial_nav::rng::Rng;
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::topdown::scene_sheet;
use spatial_nav::world::World;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser, Debug)]
#[command(
    about = "Evaluate an agent on spatial-nav's episodes and print Success/SPL (docs/SPEC.md §3)",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: `eval episodes`'s flags, or one of the older mode flags.
    #[command(flatten)]
    flags: Flags,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Score an agent on episodes and print the paper's table (what `eval` does without a
    /// subcommand).
    Episodes(EpisodeArgs),
    /// Score a frozen encoder on the validation scenes: target-visibility ROC AUC (mean and per
    /// target) and depth MAE.
    ProbeEncoder(ProbeArgs),
    /// Print the paper's Tables 1 and 2 (Markdown) from a scripts/reproduce.sh folder.
    Tables(TablesArgs),
    /// Draw training runs' validation Success against training minutes (PNG).
    MinutesChart(MinutesArgs),
    /// Draw training runs' validation Success against the episodes their policies have trained,
    /// an adaptive phase after the episodes of the policy it started from (PNG).
    EpisodesChart(EpisodesChartArgs),
    /// Print two or more training runs' mean validation Success over stretches of the episodes
    /// their policies have trained, and each run's difference from the first (Markdown).
    ValidationGap(ValidationGapArgs),
    /// Print two or more agents' test reports on the same episodes and each one's difference
    /// from the first, with a paired-bootstrap 95% interval that says whether the difference is
    /// beyond the episodes' noise (Markdown).
    PairedGap(PairedGapArgs),
    /// Draw a scene's top-down map and a strip of egocentric frames (PNG).
    RenderScene(RenderArgs),
    /// Regenerate the committed data (validation and test episodes, scene fingerprints, the
    /// Scene Prior agent's object graph); run after a GENERATOR_VERSION bump.
    WriteData(WriteDataArgs),
    /// Store a trained policy's weights as int8 (a quarter of the bytes, for the page) beside
    /// it, as NAME-int8.bpk and .json, listed in that folder's index.json. `eval --weights` and
    /// the page load them as the same f32 weights.
    Quantise(QuantiseArgs),
    /// Measure the detector setting's degradation against perfect detections over a split's
    /// scenes: detections kept by visible area, box IoU, confidence, and how often a visible
    /// target is detected.
    Detections(DetectionArgs),
}

#[derive(clap::Args, Debug)]
struct DetectionArgs {
    /// Split whose scenes are viewed: val or test.
    #[arg(long, default_value = "test", value_parser = ["val", "test"])]
    split: String,
    /// View every N-th state of each scene.
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..))]
    stride: u32,
    /// Visible area (fraction of the view) at which a detection is missed half the time (0: none).
    #[arg(long, default_value_t = DetectorNoise::DEGRADED.miss_half_area)]
    miss_half_area: f32,
    /// Box edges move by up to this fraction of the box's side (0: exact boxes).
    #[arg(long, default_value_t = DetectorNoise::DEGRADED.box_jitter)]
    box_jitter: f32,
    /// Visible area from which confidence is 1 (0: always 1).
    #[arg(long, default_value_t = DetectorNoise::DEGRADED.full_confidence_area)]
    full_confidence_area: f32,
    /// Seed of the degradation's streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(clap::Args, Debug)]
struct EpisodeArgs {
    /// Agent to evaluate: random (uniform over the 6 actions), oracle (shortest path, then
    /// Done) or model (a trained policy, with --weights).
    #[arg(long, default_value = "random", value_parser = ["random", "oracle", "model"])]
    agent: String,
    /// Trained policy for --agent model: its manifest (.json) or weights (.bpk); the encoder is
    /// read from encoder.json/.bpk in the same folder.
    #[arg(long, value_name = "PATH")]
    weights: Option<PathBuf>,
    /// Expected model kind of --weights (refused if the weights are another model).
    #[arg(long, value_parser = spatial_nav::model::ModelKind::parse)]
    model: Option<spatial_nav::model::ModelKind>,
    /// Compute backend for --agent model (and --probe-encoder): flex or ndarray on the CPU,
    /// wgpu on a GPU, wgpu-cpu on a software adapter (Mesa's lavapipe).
    #[arg(long, default_value = "flex", value_parser = spatial_nav::backend::BACKENDS)]
    backend: String,
    /// Episodes run in lockstep through the policy (--agent model).
    #[arg(long, default_value_t = 25)]
    batch: usize,
    /// Evaluate an adaptive policy's θ_0 without its test-time inner steps (for comparison;
    /// by default an adaptive policy adapts every episode as in training).
    #[arg(long)]
    no_adapt: bool,
    /// Tell a model another class than its target: each class's word vector is the next
    /// class's in catalogue order (success is still judged on the true target). A control for
    /// what the target's word vector earns; ORG, which reads no word vector, is unchanged.
    #[arg(long)]
    told_wrong_class: bool,
    /// Split whose fixed episodes (or scenes, with --sample) are used: val, test, or zeroshot
    /// (250 episodes in the test scenes whose targets are never training targets).
    #[arg(long, default_value = "test", value_parser = ["val", "test", "zeroshot"])]
    split: String,
    /// Evaluate the episodes of this file instead of the committed set.
    #[arg(long, value_name = "FILE")]
    episodes: Option<PathBuf>,
    /// Draw N fresh episodes over the split's scenes instead of the committed set.
    #[arg(long, value_name = "N")]
    sample: Option<usize>,
    /// Seed for --sample and for the random agent's action streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the report as JSON to this path (with --probe-encoder: the probe's figures).
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Write one JSON line per episode (episode, actions, P, L, success) to this path.
    #[arg(long, value_name = "PATH")]
    trace: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct ProbeArgs {
    /// The encoder's manifest, ENCODER.json, with its .bpk beside it.
    #[arg(value_name = "ENCODER.json")]
    encoder: PathBuf,
    /// Score every N-th state of each validation scene.
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..))]
    stride: u32,
    /// Also write `{"target_visibility_auc", "per_target", "depth_mae_m", "frames"}` here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Compute backend: flex or ndarray on the CPU, wgpu on a GPU, wgpu-cpu on a software
    /// adapter (Mesa's lavapipe).
    #[arg(long, default_value = "flex", value_parser = spatial_nav::backend::BACKENDS)]
    backend: String,
}

#[derive(clap::Args, Debug)]
struct TablesArgs {
    /// The folder scripts/reproduce.sh wrote: random.json, oracle.json,
    /// <system>-s<seed>/test.json.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Also draw every run's validation Success against training episodes (from
    /// <system>-s<seed>/run/log.jsonl) into this SVG.
    #[arg(long, value_name = "SVG")]
    curves: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct MinutesArgs {
    /// The PNG to write.
    #[arg(value_name = "PNG")]
    out: PathBuf,
    /// A run's training log as LABEL=PATH/log.jsonl (repeat per run).
    #[arg(long, value_name = "LABEL=LOG", required = true)]
    log: Vec<String>,
    /// The chart's title.
    #[arg(long, default_value = MINUTES_TITLE)]
    title: String,
}

#[derive(clap::Args, Debug)]
struct ValidationGapArgs {
    /// A run's training log as LABEL=PATH/log.jsonl (at least two; the first is the one the
    /// others are compared with). An `--init` run's episodes start after its start policy's, as
    /// in `episodes-chart`.
    #[arg(long, value_name = "LABEL=LOG", required = true)]
    log: Vec<String>,
    /// The stretches' edges in episodes trained, comma-separated and increasing (for example
    /// 40000,48000,72000,96000): a validation at x counts in the stretch lo < x ≤ hi.
    #[arg(long, value_name = "E0,E1,...", required = true, value_delimiter = ',')]
    edges: Vec<f64>,
}

#[derive(clap::Args, Debug)]
struct PairedGapArgs {
    /// An agent's report as LABEL=PATH (`eval --json PATH`, or a run's test.json), at least
    /// twice, all on the same episodes; each later one is compared with the first.
    #[arg(long, value_name = "LABEL=REPORT", required = true)]
    report: Vec<String>,
}

#[derive(clap::Args, Debug)]
struct EpisodesChartArgs {
    /// The PNG to write.
    #[arg(value_name = "PNG")]
    out: PathBuf,
    /// A run's training log as LABEL=PATH/log.jsonl (repeat per run). A run started from
    /// another policy (`train --init`) is drawn after that policy's episodes, read from the
    /// `init_episodes` of the progress.json beside the log (or in checkpoint/ beside it).
    #[arg(long, value_name = "LABEL=LOG", required = true)]
    log: Vec<String>,
    /// The chart's title.
    #[arg(long, default_value = "Validation Success against episodes trained")]
    title: String,
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// The scene, ROOM:INDEX (e.g. kitchen:26).
    #[arg(value_name = "ROOM:INDEX")]
    scene: String,
    /// The PNG to write.
    #[arg(long, value_name = "PNG", default_value = "scene.png")]
    out: PathBuf,
}

#[derive(clap::Args, Debug)]
struct WriteDataArgs {
    /// The folder to write the committed data to: episodes_val.json, episodes_test.json,
    /// episodes_zeroshot.json, scene_fingerprints.json and scene_prior_graph.json.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
}

#[derive(clap::Args, Debug)]
struct QuantiseArgs {
    /// The f32 policy: its manifest (.json) or weights (.bpk), the other beside it.
    #[arg(value_name = "WEIGHTS")]
    weights: PathBuf,
}

const MINUTES_TITLE: &str = "Validation Success against training minutes";

/// The flags of `eval` without a subcommand: `eval episodes`'s, and the older spelling of the
/// other subcommands (`--tables DIR` is `tables DIR`), which scripts and docs already call.
#[derive(clap::Args, Debug)]
struct Flags {
    #[command(flatten)]
    episodes: EpisodeArgs,
    /// `render-scene ROOM:INDEX`: draw the top-down map and a strip of egocentric frames.
    #[arg(long, value_name = "ROOM:INDEX")]
    render_scene: Option<String>,
    /// Output PNG for --render-scene.
    #[arg(long, value_name = "PNG", default_value = "scene.png")]
    out: PathBuf,
    /// `write-data DIR`: regenerate the committed data into DIR and exit.
    #[arg(long, value_name = "DIR")]
    write_data: Option<PathBuf>,
    /// `tables DIR`: print the paper's Tables 1 and 2 from a scripts/reproduce.sh folder.
    #[arg(long, value_name = "DIR")]
    tables: Option<PathBuf>,
    /// With --tables: also draw every run's validation Success against episodes into this SVG.
    #[arg(long, value_name = "SVG", requires = "tables")]
    curves: Option<PathBuf>,
    /// `minutes-chart PNG`: draw the --log runs' validation Success against training minutes.
    #[arg(long, value_name = "PNG", requires = "log")]
    minutes_chart: Option<PathBuf>,
    /// With --minutes-chart: a run's training log as LABEL=PATH/log.jsonl (repeat per run).
    #[arg(long, value_name = "LABEL=LOG")]
    log: Vec<String>,
    /// Title of --minutes-chart.
    #[arg(long, default_value = MINUTES_TITLE)]
    title: String,
    /// `probe-encoder ENCODER.json`: score the frozen encoder (figures to --json too).
    #[arg(long, value_name = "ENCODER.json")]
    probe_encoder: Option<PathBuf>,
    /// With --probe-encoder: score every N-th state of each validation scene.
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..))]
    stride: u32,
}

impl Flags {
    /// The subcommand these flags spell, in the order the modes were tried before subcommands.
    fn into_command(self) -> Command {
        let Flags {
            episodes,
            render_scene,
            out,
            write_data,
            tables,
            curves,
            minutes_chart,
            log,
            title,
            probe_encoder,
            stride,
        } = self;
        if let Some(encoder) = probe_encoder {
            Command::ProbeEncoder(ProbeArgs {
                encoder,
                stride,
                json: episodes.json,
                backend: episodes.backend,
            })
        } else if let Some(out) = minutes_chart {
            Command::MinutesChart(MinutesArgs { out, log, title })
        } else if let Some(dir) = tables {
            Command::Tables(TablesArgs { dir, curves })
        } else if let Some(scene) = render_scene {
            Command::RenderScene(RenderArgs { scene, out })
        } else if let Some(dir) = write_data {
            Command::WriteData(WriteDataArgs { dir })
        } else {
            Command::Episodes(episodes)
        }
    }
}

fn main() {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or_else(|| cli.flags.into_command());
    let outcome = match command {
        Command::Episodes(a) => score_episodes(a),
        Command::ProbeEncoder(a) => probe(a),
        Command::Tables(a) => tables(a),
        Command::MinutesChart(a) => minutes_chart(a),
        Command::EpisodesChart(a) => episodes_chart(a),
        Command::ValidationGap(a) => validation_gap(a),
        Command::PairedGap(a) => paired_gap(a),
        Command::RenderScene(a) => render_scene(a),
        Command::WriteData(a) => write_data(a),
        Command::Quantise(a) => quantise(a),
        Command::Detections(a) => detections(a),
    };
    if let Err(e) = outcome {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn progress(len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = progress_bar(
        len as u64,
        "{msg:>14} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
    );
    bar.set_message(what.to_string());
    bar
}

fn make_agent(name: &str) -> Result<Box<dyn Agent + Send>, String> {
    match name {
        "random" => Ok(Box::new(RandomAgent::new())),
        "oracle" => Ok(Box::new(OracleAgent::default())),
        other => Err(format!(
            "unknown agent '{other}' (expected random, oracle or model)"
        )),
    }
}

/// Loads a trained policy and its encoder, checking that they belong together.
fn load_model(
    args: &EpisodeArgs,
    device: &burn::prelude::Device,
) -> Result<
    (
        spatial_nav::model::Policy,
        spatial_nav::encoder::Encoder,
        String,
    ),
    String,
> {
    use spatial_nav::artifacts::{load_encoder, load_policy, Manifest};
    let path = args
        .weights
        .as_ref()
        .ok_or("--agent model needs --weights PATH")?;
    let (mp, bp) = (path.with_extension("json"), path.with_extension("bpk"));
    let read =
        |p: &PathBuf| std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()));
    let manifest = Manifest::from_json(&String::from_utf8_lossy(&read(&mp)?))
        .map_err(|e| format!("{}: {e}", mp.display()))?;
    let words = spatial_nav::words::WordVectors::builtin();
    let expect = args.model;
    let policy = load_policy(&manifest, &read(&bp)?, expect, words.id(), device)
        .map_err(|e| format!("{}: {e}", bp.display()))?;
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let (emp, ebp) = (dir.join("encoder.json"), dir.join("encoder.bpk"));
    let em = Manifest::from_json(&String::from_utf8_lossy(&read(&emp)?))
        .map_err(|e| format!("{}: {e}", emp.display()))?;
    if manifest.encoder_sha256.as_deref() != Some(em.sha256.as_str()) {
        return Err(format!(
            "{} was trained on another encoder than {} (SHA-256 differs)",
            bp.display(),
            ebp.display()
        ));
    }
    let encoder =
        load_encoder(&em, &read(&ebp)?, device).map_err(|e| format!("{}: {e}", ebp.display()))?;
    let name = manifest.policy_name().unwrap_or_default();
    Ok((policy, encoder, name))
}

/// The runs under a `scripts/reproduce.sh` folder: Random and Oracle reports, and each
/// `<system>-s<seed>/` with its test report, weights manifest and training progress, paired
/// with that folder (none for Random and Oracle).
fn reproduced_runs(dir: &std::path::Path) -> Result<Vec<(RunResult, Option<PathBuf>)>, String> {
    let mut runs = Vec::new();
    for scripted in ["random", "oracle"] {
        let p = dir.join(format!("{scripted}.json"));
        if p.exists() {
            let run = RunResult {
                system: scripted.into(),
                seed: 0,
                report: read_report(&p)?,
                parameters: None,
                trained_episodes: None,
                training_episodes: None,
                wall_minutes: None,
                best_val_success: None,
            };
            runs.push((run, None));
        }
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list {}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("test.json").exists())
        .collect();
    entries.sort();
    for run_dir in entries {
        let name = run_dir.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let (system, seed) = name
            .rsplit_once("-s")
            .and_then(|(s, n)| n.parse::<u64>().ok().map(|n| (s.to_string(), n)))
            .ok_or_else(|| format!("{} is not named <system>-s<seed>", run_dir.display()))?;
        // Ours (A3C) adapts, so its weights are named ours-adaptive (ours before 2026-12-21's
        // grid, when that row trained non-adaptive).
        let exported: &[&str] = if system == "ours-a3c" {
            &["ours-adaptive", "ours"]
        } else {
            &[system.as_str()]
        };
        let manifest = exported.iter().find_map(|name| {
            std::fs::read_to_string(run_dir.join("weights").join(format!("{name}.json")))
                .ok()
                .and_then(|t| spatial_nav::artifacts::Manifest::from_json(&t).ok())
        });
        let progress = run_progress(&run_dir.join("run")).ok().flatten();
        let minutes = progress
            .as_ref()
            .and_then(|v| v["elapsed_s"].as_f64())
            .map(|s| s / 60.0);
        let run = RunResult {
            report: read_report(&run_dir.join("test.json"))?,
            system,
            seed,
            parameters: manifest.as_ref().map(|m| m.parameters),
            trained_episodes: progress.as_ref().and_then(|v| v["episodes"].as_u64()),
            training_episodes: manifest.as_ref().map(|m| m.training_episodes),
            wall_minutes: minutes,
            best_val_success: manifest.and_then(|m| m.best_val_success),
        };
        runs.push((run, Some(run_dir)));
    }
    Ok(runs)
}

/// `quantise`: the int8 copy of a policy beside it, added to the folder's index.
fn quantise(args: QuantiseArgs) -> Result<(), String> {
    use spatial_nav::artifacts::{add_to_weights_index, quantise_policy, write_atomic, Manifest};
    let (mp, bp) = (
        args.weights.with_extension("json"),
        args.weights.with_extension("bpk"),
    );
    let text =
        std::fs::read_to_string(&mp).map_err(|e| format!("cannot read {}: {e}", mp.display()))?;
    let manifest = Manifest::from_json(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
    let bytes = std::fs::read(&bp).map_err(|e| format!("cannot read {}: {e}", bp.display()))?;
    let (qm, qb) =
        quantise_policy(&manifest, &bytes).map_err(|e| format!("{}: {e}", bp.display()))?;
    let name = qm.policy_name().expect("a policy manifest has a model");
    let stem = bp.file_stem().and_then(|s| s.to_str()).unwrap_or("policy");
    let dir = bp.parent().unwrap_or(std::path::Path::new("."));
    let out = dir.join(format!("{stem}-int8"));
    write_atomic(&out.with_extension("bpk"), &qb)?;
    write_atomic(&out.with_extension("json"), qm.to_json().as_bytes())?;
    add_to_weights_index(dir, &format!("{stem}-int8"))?;
    println!(
        "wrote {} ({name}: {} bytes, {:.1}% of {}) and its manifest",
        out.with_extension("bpk").display(),
        qb.len(),
        100.0 * qb.len() as f64 / bytes.len() as f64,
        bp.display()
    );
    Ok(())
}

/// `minutes-chart`: each `LABEL=LOG` run's validation Success by minutes.
fn minutes_chart(args: MinutesArgs) -> Result<(), String> {
    let (out, title) = (&args.out, &args.title);
    let mut runs = Vec::new();
    for spec in &args.log {
        let (label, path, text) = labelled_log(spec)?;
        if spatial_nav::plot::validation_points_by_minutes(&text).is_empty() {
            return Err(format!("{path} has no validation lines with elapsed_s"));
        }
        runs.push((label.to_string(), text));
    }
    let img = spatial_nav::plot::validation_by_minutes_image(title, &runs);
    std::fs::write(out, img.to_png())
        .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// A `--log LABEL=PATH` of the charts: the label, the path and the log's text.
fn labelled_log(spec: &str) -> Result<(&str, &str, String), String> {
    let (label, path) = spec
        .split_once('=')
        .ok_or_else(|| format!("--log wants LABEL=PATH, not '{spec}'"))?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    Ok((label, path, text))
}

/// `episodes-chart`: each `LABEL=LOG` run's validation Success by the episodes its policy has
/// trained.
fn episodes_chart(args: EpisodesChartArgs) -> Result<(), String> {
    let runs = args
        .log
        .iter()
        .map(|spec| run_after_its_start(spec))
        .collect::<Result<Vec<_>, _>>()?;
    let img = spatial_nav::plot::validation_by_episodes_image(&args.title, &runs);
    std::fs::write(&args.out, img.to_png())
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}

/// `validation-gap`: the runs' mean validation Success per stretch of episodes, and the
/// differences from the first run.
fn validation_gap(args: ValidationGapArgs) -> Result<(), String> {
    if args.log.len() < 2 {
        return Err("validation-gap compares runs: give --log at least twice".into());
    }
    if args.edges.len() < 2
        || args
            .edges
            .windows(2)
            .any(|e| e[0].partial_cmp(&e[1]) != Some(std::cmp::Ordering::Less))
    {
        return Err(format!(
            "--edges wants at least two increasing numbers, not {:?}",
            args.edges
        ));
    }
    let mut labels = Vec::new();
    let mut means = Vec::new();
    for spec in &args.log {
        let (label, text, start) = run_after_its_start(spec)?;
        let points: Vec<(f64, f64)> = spatial_nav::plot::validation_points(&text)
            .into_iter()
            .map(|(x, y)| (x + start, y))
            .collect();
        labels.push(label);
        means.push(spatial_nav::plot::validation_means_over(
            &points,
            &args.edges,
        ));
    }
    print!(
        "{}",
        spatial_nav::results::validation_gap_markdown(&labels, &means, &args.edges)
    );
    Ok(())
}

/// `paired-gap`: each later report's difference from the first on the same episodes, with its
/// paired-bootstrap interval.
fn paired_gap(args: PairedGapArgs) -> Result<(), String> {
    if args.report.len() < 2 {
        return Err("paired-gap compares agents: give --report at least twice".into());
    }
    let mut reports = Vec::new();
    for spec in &args.report {
        let (label, path) = spec
            .split_once('=')
            .ok_or_else(|| format!("--report wants LABEL=PATH, not '{spec}'"))?;
        reports.push((label, read_report(std::path::Path::new(path))?));
    }
    let (first, rest) = reports.split_first().expect("two or more");
    for (k, (label, report)) in rest.iter().enumerate() {
        if k > 0 {
            println!();
        }
        print!(
            "{}",
            spatial_nav::results::paired_gap_markdown((first.0, &first.1), (label, report))?
        );
    }
    Ok(())
}

/// An evaluation report (`eval --json`) read from its JSON file.
fn read_report(p: &std::path::Path) -> Result<Report, String> {
    let text =
        std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{} is not a report: {e}", p.display()))
}

/// A `LABEL=LOG` run for the charts and tables by episodes trained: its label, its log (which
/// must hold validation lines) and the episodes of the policy it started from.
fn run_after_its_start(spec: &str) -> Result<(String, String, f64), String> {
    let (label, path, text) = labelled_log(spec)?;
    if spatial_nav::plot::validation_points(&text).is_empty() {
        return Err(format!("{path} has no validation lines"));
    }
    let start = init_episodes_beside(path)? as f64;
    Ok((label.to_string(), text, start))
}

/// The episodes of the policy a run started from (`init_episodes` of the progress of the run
/// folder holding the log): 0 for a run from scratch or without a progress file.
fn init_episodes_beside(log: &str) -> Result<u64, String> {
    let dir = std::path::Path::new(log)
        .parent()
        .unwrap_or(std::path::Path::new("."));
    Ok(run_progress(dir)?
        .and_then(|v| v["init_episodes"].as_u64())
        .unwrap_or(0))
}

/// A run folder's progress: its checkpoint's (`checkpoint/progress.json`), or the copy
/// scripts/reproduce.sh publishes beside the log (`progress.json`); `None` without either.
fn run_progress(run: &std::path::Path) -> Result<Option<serde_json::Value>, String> {
    let Some(path) = [
        run.join(spatial_nav::checkpoint::CHECKPOINT_DIR)
            .join("progress.json"),
        run.join("progress.json"),
    ]
    .into_iter()
    .find(|p| p.exists()) else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| format!("{} is not JSON: {e}", path.display()))
}

/// `probe-encoder`: the encoder's figures on the validation scenes.
fn probe(args: ProbeArgs) -> Result<(), String> {
    let manifest_path = &args.encoder;
    let text = std::fs::read_to_string(manifest_path)
        .map_err(|e| format!("cannot read {}: {e}", manifest_path.display()))?;
    let m = spatial_nav::artifacts::Manifest::from_json(&text)?;
    let bpk = manifest_path.with_extension("bpk");
    let bytes = std::fs::read(&bpk).map_err(|e| format!("cannot read {}: {e}", bpk.display()))?;
    let device = spatial_nav::backend::backend_device(&args.backend)?;
    let encoder = spatial_nav::artifacts::load_encoder(&m, &bytes, &device)?;
    let ids = SceneId::all_in(Split::Val);
    let worlds = build_worlds(&ids);
    let refs: Vec<&World> = ids.iter().map(|id| worlds[id].as_ref()).collect();
    let report = spatial_nav::probe::probe_encoder(&encoder, &refs, args.stride as usize, &device);
    for (name, auc) in &report.per_target {
        println!("{name:14} AUC {auc:.3}");
    }
    println!(
        "target-visibility AUC {:.3} (mean of {} targets), depth MAE {:.3} m, {} frames",
        report.target_visibility_auc,
        report.per_target.len(),
        report.depth_mae_m,
        report.frames
    );
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        std::fs::write(path, json + "\n")
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}

/// `episodes` (the default): an agent scored on episodes, the table printed.
fn score_episodes(args: EpisodeArgs) -> Result<(), String> {
    if args.agent != "model" {
        make_agent(&args.agent)?;
    }
    let set: EpisodeSet = if let Some(path) = &args.episodes {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        EpisodeSet::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?
    } else if let Some(n) = args.sample {
        if args.split == ZERO_SHOT_NAME {
            return Err("--sample draws training-target episodes; --split zeroshot is a fixed set (leave out --sample)".into());
        }
        let split = Split::parse(&args.split)?;
        let ids = SceneId::all_in(split);
        let worlds = build_worlds(&ids);
        let mut rng = Rng::derived(args.seed, &[0x5a3]);
        let mut episodes = Vec::with_capacity(n);
        for _ in 0..n {
            let id = ids[rng.below(ids.len())];
            episodes.extend(scene_episodes(&worlds[&id], rng.next_u64(), 1));
        }
        EpisodeSet {
            split,
            zero_shot: false,
            seed: args.seed,
            episodes,
        }
    } else {
        named_set(&args.split)?
    };
    let worlds = if set.zero_shot {
        build_worlds_with(&set.scenes(), World::generate_zero_shot)
    } else {
        build_worlds(&set.scenes())
    };
    if args.episodes.is_some() {
        let mut lookup = |id: SceneId| worlds[&id].clone();
        set.verify(&mut lookup)?;
    }
    if args.told_wrong_class && args.agent != "model" {
        return Err(format!(
            "--told-wrong-class tells a model another target; '{}' reads none",
            args.agent
        ));
    }
    let bar = progress(set.episodes.len(), "episodes");
    let mut agent_name = args.agent.clone();
    // The detector a detector-setting policy reads, for the share of its views that show the
    // target detected.
    let mut detector = None;
    let results: Vec<(Outcome, Vec<spatial_nav::rules::Action>)> = if args.agent == "model" {
        let device = spatial_nav::backend::backend_device(&args.backend)?;
        let (policy, encoder, name) = load_model(&args, &device)?;
        agent_name = name;
        detector = policy.config.detector;
        let words = spatial_nav::words::WordVectors::builtin();
        let words = if args.told_wrong_class {
            agent_name += " (told the next class)";
            words.shifted_by_one_class()
        } else {
            words
        };
        let mut cache = spatial_nav::rollout::FeatureCache::new(encoder, device.clone());
        spatial_nav::rollout::run_policy_episodes(
            &policy,
            !args.no_adapt,
            &mut cache,
            &words,
            &worlds,
            &set.episodes,
            0,
            args.seed,
            args.batch.max(1),
            &device,
            |n| bar.inc(n as u64),
        )
    } else {
        let indexed: Vec<(usize, &Episode)> = set.episodes.iter().enumerate().collect();
        let results: Vec<Result<(Outcome, Vec<spatial_nav::rules::Action>), String>> = indexed
            .par_iter()
            .map_init(
                || make_agent(&args.agent).expect("checked above"),
                |agent, &(i, ep)| {
                    let r = run_episode(
                        &worlds[&ep.scene],
                        agent.as_mut(),
                        ep,
                        episode_seed(args.seed, i),
                    );
                    bar.inc(1);
                    r
                },
            )
            .collect();
        results.into_iter().collect::<Result<_, _>>()?
    };
    bar.finish_and_clear();
    let outcomes: Vec<Outcome> = results.iter().map(|(o, _)| o.clone()).collect();
    let label = match (&args.episodes, args.sample) {
        (Some(p), _) => p.display().to_string(),
        (None, Some(n)) => format!("{} (sample of {n}, seed {})", set.split.name(), args.seed),
        _ => set.name().to_string(),
    };
    let mut report = Report::new(&agent_name, &label, &outcomes);
    if let Some(detector) = detector {
        let counts: Vec<(usize, usize)> = results
            .par_iter()
            .zip(&set.episodes)
            .map_init(Frame::default, |frame, ((_, actions), ep)| {
                target_detected_along(&worlds[&ep.scene], ep, actions, detector, frame)
            })
            .collect();
        let (detected, views) = counts.iter().fold((0, 0), |(d, v), (a, b)| (d + a, v + b));
        report.target_detected = Some(100.0 * detected as f64 / views.max(1) as f64);
    }
    print!("{}", report.to_markdown());
    print!("\n{}", FailureModes::of(&results).to_line());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        std::fs::write(path, text + "\n")
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if let Some(path) = &args.trace {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?,
        );
        for (i, ((o, actions), ep)) in results.iter().zip(&set.episodes).enumerate() {
            let line = serde_json::json!({
                "episode": i,
                "scene": ep.scene.to_string(),
                "target": ep.target.name(),
                "actions": actions.iter().map(|a| a.name()).collect::<Vec<_>>(),
                "P": o.taken,
                "L": o.optimal,
                "success": o.success,
            });
            writeln!(f, "{line}").map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// `tables`: the paper's Tables 1 and 2 from a reproduced grid, and optionally its curves.
fn tables(args: TablesArgs) -> Result<(), String> {
    let dir = &args.dir;
    let (runs, run_dirs): (Vec<RunResult>, Vec<Option<PathBuf>>) =
        reproduced_runs(dir)?.into_iter().unzip();
    print!("{}", tables_markdown(&runs));
    if let Some(out) = &args.curves {
        let logs: Vec<(String, String)> = runs
            .iter()
            .zip(&run_dirs)
            .filter_map(|(r, run_dir)| {
                let log = run_dir.as_ref()?.join("run").join("log.jsonl");
                Some((
                    format!("{} s{}", r.system, r.seed),
                    std::fs::read_to_string(log).ok()?,
                ))
            })
            .collect();
        let svg = spatial_nav::plot::validation_curves_svg(
            "Validation Success (200 episodes) of every run",
            &logs,
        );
        std::fs::write(out, svg).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    }
    Ok(())
}

/// `detections`: the degraded detector against the perfect one over every `stride`-th state of
/// a split's scenes.
fn detections(args: DetectionArgs) -> Result<(), String> {
    use spatial_nav::detect::{detections_in, iou, pose_stream, render_instances};
    let noise = DetectorNoise {
        miss_half_area: args.miss_half_area,
        box_jitter: args.box_jitter,
        full_confidence_area: args.full_confidence_area,
    };
    noise.validate()?;
    // Each view is rendered once and detected both ways, from the stream a run's cache would use.
    let mut frame = spatial_nav::render::Frame::default();
    let ids = SceneId::all_in(Split::parse(&args.split)?);
    let worlds = build_worlds(&ids);
    // Area buckets (fraction of the view): detections found perfectly, and kept when degraded.
    const EDGES: [f32; 3] = [0.002, 0.01, 0.05];
    let mut found = [0usize; 4];
    let mut kept = [0usize; 4];
    let (mut iou_sum, mut conf_sum, mut pairs) = (0.0f64, 0.0f64, 0usize);
    let (mut target_views, mut target_detected, mut views) = (0usize, 0usize, 0usize);
    let view_area = (spatial_nav::observe::OBS_SIZE * spatial_nav::observe::OBS_SIZE) as f32;
    for id in &ids {
        let w = &worlds[id];
        for s in (0..w.state_count() as u32).step_by(args.stride as usize) {
            let pose = w.pose(s);
            views += 1;
            render_instances(&w.scene, pose, &mut frame);
            let stream = pose_stream(args.seed, *id, pose);
            let truth = detections_in(&w.scene, &frame, &DetectorNoise::PERFECT, stream);
            let got = detections_in(&w.scene, &frame, &noise, stream);
            for p in &truth {
                let area = p.pixels as f32 / view_area;
                let bucket = EDGES.iter().filter(|&&e| area >= e).count();
                found[bucket] += 1;
                if let Some(d) = got.iter().find(|d| d.class == p.class) {
                    kept[bucket] += 1;
                    iou_sum += iou(d.bbox, p.bbox) as f64;
                    conf_sum += d.confidence as f64;
                    pairs += 1;
                }
            }
            for &target in id.room.targets() {
                if w.sees(s, target) {
                    target_views += 1;
                    target_detected += got.iter().any(|d| d.class == target) as usize;
                }
            }
        }
    }
    let pct = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    println!(
        "### Detections on {} scenes of {} ({views} views, every {}th state)\n",
        ids.len(),
        args.split,
        args.stride
    );
    println!(
        "miss_half_area {}, box_jitter {}, full_confidence_area {}, seed {}\n",
        noise.miss_half_area, noise.box_jitter, noise.full_confidence_area, args.seed
    );
    println!("| visible area (share of the view) | perfect detections | kept | kept % |");
    println!("|---|---:|---:|---:|");
    let labels = ["< 0.2%", "0.2–1%", "1–5%", "≥ 5%"];
    for (k, label) in labels.iter().enumerate() {
        println!(
            "| {label} | {} | {} | {:.1} |",
            found[k],
            kept[k],
            pct(kept[k], found[k])
        );
    }
    let (all_found, all_kept) = (found.iter().sum::<usize>(), kept.iter().sum::<usize>());
    println!(
        "| all | {all_found} | {all_kept} | {:.1} |\n",
        pct(all_kept, all_found)
    );
    println!(
        "kept detections: mean box IoU with the perfect box {:.3}, mean confidence {:.3}",
        iou_sum / pairs.max(1) as f64,
        conf_sum / pairs.max(1) as f64
    );
    println!(
        "views where a target is visible by SAVN's rule: {target_views}; its class detected in {target_detected} ({:.1}%)",
        pct(target_detected, target_views)
    );
    Ok(())
}

/// `render-scene`: a scene's top-down map and a strip of its frames.
fn render_scene(args: RenderArgs) -> Result<(), String> {
    let scene = &args.scene;
    let id = SceneId::parse(scene)?;
    let world = World::generate(id);
    std::fs::write(&args.out, scene_sheet(&world).to_png())
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    println!(
        "wrote {} ({id}: {:.2} x {:.2} m, {} start cells)",
        args.out.display(),
        world.scene.width,
        world.scene.depth,
        world.start_cells().len()
    );
    Ok(())
}

/// `write-data`: the committed data regenerated: scene fingerprints, the Scene Prior graph, and the
/// validation, test and zero-shot episode sets.
fn write_data(args: WriteDataArgs) -> Result<(), String> {
    let dir = &args.dir;
    let all: Vec<SceneId> = [Split::Train, Split::Val, Split::Test]
        .into_iter()
        .flat_map(SceneId::all_in)
        .collect();
    let worlds = build_worlds(&all);
    let fingerprints: BTreeMap<String, String> = worlds
        .iter()
        .map(|(id, w)| (id.to_string(), format!("{:016x}", w.scene.fingerprint())))
        .collect();
    let path = dir.join("scene_fingerprints.json");
    let text = serde_json::to_string_pretty(&fingerprints).expect("fingerprints serialise");
    std::fs::write(&path, text + "\n")
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {} ({} scenes)", path.display(), fingerprints.len());
    let training: Vec<&spatial_nav::scene::Scene> = SceneId::all_in(Split::Train)
        .iter()
        .map(|id| &worlds[id].scene)
        .collect();
    let graph = spatial_nav::scene_graph::SceneGraph::from_scenes(&training);
    let path = dir.join("scene_prior_graph.json");
    std::fs::write(&path, graph.to_json())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!(
        "wrote {} ({} classes, {} edges)",
        path.display(),
        graph.nodes.len(),
        graph.edges.len()
    );
    let test_ids = SceneId::all_in(Split::Test);
    let zero_shot_worlds = build_worlds_with(&test_ids, World::generate_zero_shot);
    let test: Vec<Arc<World>> = test_ids
        .iter()
        .map(|id| zero_shot_worlds[id].clone())
        .collect();
    let mut sets: Vec<EpisodeSet> = [Split::Val, Split::Test]
        .into_iter()
        .map(|split| {
            let list: Vec<Arc<World>> = SceneId::all_in(split)
                .iter()
                .map(|id| worlds[id].clone())
                .collect();
            generate_set(split, &list)
        })
        .collect();
    sets.push(generate_zero_shot_set(&test));
    for set in sets {
        let path = dir.join(format!("episodes_{}.json", set.name()));
        std::fs::write(&path, set.to_json())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("wrote {} ({} episodes)", path.display(), set.episodes.len());
    }
    Ok(())
}
