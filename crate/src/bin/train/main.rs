//! Native training: pretrains the frozen encoder (when none is found), then trains a policy
//! with A2C on cached encoder features, keeps the best-validation checkpoint, and exports the
//! weights the page loads.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use clap::Parser;
use spatial_nav::a2c::{a3c_worker, A3cRecipe, A3cShared, A3cUpdate, A3cWorker, UpdateRule};
use spatial_nav::artifacts::{
    add_to_weights_index, load_encoder, module_bytes, write_atomic, ArtifactKind, Manifest,
};
use spatial_nav::checkpoint::{self, Checkpoint, Progress};
use spatial_nav::cli::build_worlds;
use spatial_nav::encoder::{Encoder, FEATURE_DIM};
use spatial_nav::episodes::{fixed_set, Episode, TrainingSampler};
use spatial_nav::meta::SecondOrder;
use spatial_nav::metrics::{Outcome, Report};
use spatial_nav::model::{Adaptation, Detector, ModelConfig, ModelKind};
use spatial_nav::plot::learning_curve_svg;
use spatial_nav::rng::Rng;
use spatial_nav::rollout::{run_policy_episodes, FeatureCache};
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::words::WordVectors;
use spatial_nav::world::World;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::sync::Mutex;
use std::time::Instant;

mod log;
mod pretrain;
mod resume;
mod updates;
use log::TrainingLog;
use pretrain::pretrain_encoder;
use resume::{start_run, Start};
use updates::UpdateSource;

#[derive(Parser, Debug, Clone)]
#[command(
    about = "Train the encoder and a navigation policy with A2C (SPEC §4-5); export weights for the page"
)]
struct Args {
    /// Policy: ours, baseline, no-target, no-action, no-memory, beta1, mha, concat, scene-prior,
    /// or the detector setting's org (Du et al.'s ORG) and ours-org (ours over ORG's class maps).
    #[arg(long, default_value = "ours", value_parser = ModelKind::parse)]
    model: ModelKind,
    /// The detector org and ours-org read: degraded (the tables' default: small objects missed,
    /// jittered boxes, confidence from the visible area) or perfect. Refused for other models.
    #[arg(long, value_parser = Detector::parse)]
    detector: Option<Detector>,
    /// Seed of the policy's initialisation, dropout and the training episode stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Training budget in episodes (12 per A2C update).
    #[arg(long, default_value_t = 80_000)]
    episodes: u64,
    /// Stop after this many minutes of policy training even if the budget is not spent (0 = no limit).
    #[arg(long, default_value_t = 70.0)]
    max_minutes: f64,
    /// What to run: all (encoder if missing, then policy), encoder, or policy.
    #[arg(long, value_enum, default_value_t = Stage::All)]
    stage: Stage,
    /// Folder the page loads weights from: <out>/<model>.bpk + .json and encoder.bpk + .json.
    #[arg(long, default_value = "web/weights")]
    out: PathBuf,
    /// Folder for checkpoints, the JSONL log and the learning curve (default runs/<model>-s<seed>).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// Continue from the run folder's last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start from this trained policy (<name>.bpk with its <name>.json beside it) instead of a
    /// fresh initialisation: same model and encoder as this run. With --adapt a non-adaptive
    /// policy gains a freshly initialised learned loss (fine-tuning a trained agent into an
    /// adaptive one). Ignored when --resume finds a checkpoint.
    #[arg(long, value_name = "BPK")]
    init: Option<PathBuf>,
    /// Compute backend: flex or ndarray on the CPU, wgpu on a GPU, wgpu-cpu on a software
    /// adapter (Mesa's lavapipe).
    #[arg(long, default_value = "flex", value_parser = spatial_nav::backend::BACKENDS)]
    backend: String,
    /// Synchronous environments per update.
    #[arg(long, default_value_t = 12)]
    envs: usize,
    /// A3C workers: 1 trains with synchronous A2C; N > 1 runs N asynchronous workers, each with
    /// --envs episodes per update, applying their gradients to shared parameters (the paper's
    /// A3C row; SAVN's workers run one episode each, here each batches --envs of them).
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// How a round of --envs episodes updates the parameters: mean (one AMSGrad step on the
    /// episodes' mean gradient) or rounds (the paper's runner: each episode's own gradient,
    /// clipped alone, one step per episode in sequence). A3C workers apply the same rule to their
    /// episodes. Mean is the default because it learned more per episode and per minute at our
    /// budget (docs/TRAINING.md, "The update rule").
    #[arg(long, default_value = "mean", value_parser = parse_update)]
    update: UpdateRule,
    /// Train SAVN's adaptive agent (docs/ADAPTIVE.md): every episode adapts with inner SGD
    /// steps on a learned loss, and each episode's update is its meta-gradient through them
    /// (α 0.01 for ours and the ablations, 1e-4 for the baseline, which adaptive is SAVN).
    /// Needs --update rounds; with --workers N each A3C worker steps on its own episodes'
    /// meta-gradients (SAVN's runner). Nothing is clipped, as in SAVN.
    #[arg(long)]
    adapt: bool,
    /// The adaptive meta-gradient's second-order terms: exact (all of them) or
    /// first-order-theta (first-order MAML for θ; φ keeps its terms, without which it never
    /// learns).
    #[arg(long, default_value = "exact", value_parser = parse_meta)]
    meta: SecondOrder,
    /// AMSGrad learning rate [default: 5e-4 for mean, the paper's 1e-4 for rounds].
    #[arg(long, value_parser = parse_lr)]
    lr: Option<f64>,
    /// Validate every this many updates.
    #[arg(long, default_value_t = 500)]
    val_every: u64,
    /// Validation episodes per check: N of the fixed validation set, every k-th, so that every
    /// room type and scene is in it.
    #[arg(long, default_value_t = 200)]
    val_episodes: usize,
    /// Use this GloVe text file (word v1 v2 ...) instead of the shipped MiniLM vectors.
    #[arg(long)]
    glove: Option<PathBuf>,
    /// Only train on the first N training scenes of each room type (quick runs, tests).
    #[arg(long)]
    scenes_per_room: Option<u32>,
    /// Encoder pretraining frames per epoch, rendered afresh each epoch at new poses of the
    /// training scenes (at least 32, one Adam batch).
    #[arg(long, default_value_t = 12_000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(32..))]
    encoder_frames: usize,
    /// Only redraw <run-dir>/curve.svg from its log.jsonl (title from --model and --seed), then exit.
    #[arg(long)]
    replot: bool,
    /// Curriculum on the optimal length L over the first FRACTION of the episode budget: L ≤ 2
    /// at first, rising linearly to 30, then SAVN's uniform draw (0 = no curriculum).
    #[arg(long, default_value_t = 0.5, value_name = "FRACTION")]
    curriculum: f64,
    /// Encoder pretraining epochs (at least 1): with 12,000 frames each, 15 took 16.7 minutes on
    /// this 2-core machine (docs/TRAINING.md, "Encoder").
    #[arg(long, default_value_t = 15, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    encoder_epochs: usize,
}

/// `--stage`: what a call of `train` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Stage {
    /// Pretrain the encoder when the weights folder has none, then train the policy.
    All,
    /// Pretrain the encoder (again) and stop.
    Encoder,
    /// Train the policy on the weights folder's encoder (pretrained first when missing).
    Policy,
}

fn parse_update(s: &str) -> Result<UpdateRule, String> {
    UpdateRule::parse(s)
}

fn parse_meta(s: &str) -> Result<SecondOrder, String> {
    match s {
        "exact" => Ok(SecondOrder::All),
        "first-order-theta" => Ok(SecondOrder::PhiOnly),
        _ => Err(format!(
            "unknown meta-gradient '{s}' (expected exact or first-order-theta)"
        )),
    }
}

/// `--lr`, or the update rule's default: 5e-4 for the mean step (measured, docs/TRAINING.md),
/// SAVN's and the paper's 1e-4 for rounds.
fn learning_rate(args: &Args) -> f64 {
    args.lr.unwrap_or(match args.update {
        UpdateRule::Mean => MEAN_LR,
        UpdateRule::Rounds => ROUNDS_LR,
    })
}

/// The mean step's learning rate: the best of those measured at our budget (docs/TRAINING.md).
const MEAN_LR: f64 = 5e-4;
/// The rounds' learning rate: SAVN's and the paper's.
const ROUNDS_LR: f64 = 1e-4;

fn parse_lr(s: &str) -> Result<f64, String> {
    let lr: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if lr.is_finite() && lr > 0.0 && lr < 1.0 {
        Ok(lr)
    } else {
        Err(format!("the learning rate must be in (0, 1), not {s}"))
    }
}

/// Seed of validation's per-episode action streams (the same checks in every run).
const VALIDATION_SEED: u64 = 7;
/// Validation episodes played at a time (a finished one's slot takes the next).
const VALIDATION_BATCH: usize = 50;

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn train_ids(args: &Args) -> Vec<SceneId> {
    SceneId::all_in(Split::Train)
        .into_iter()
        .filter(|id| args.scenes_per_room.is_none_or(|n| id.index <= n))
        .collect()
}

fn read_artifact(dir: &Path, name: &str) -> Result<Option<(Manifest, Vec<u8>)>, String> {
    let (mp, bp) = (
        dir.join(format!("{name}.json")),
        dir.join(format!("{name}.bpk")),
    );
    if !mp.exists() || !bp.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&mp).map_err(|e| format!("cannot read {}: {e}", mp.display()))?;
    let m = Manifest::from_json(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
    let bytes = std::fs::read(&bp).map_err(|e| format!("cannot read {}: {e}", bp.display()))?;
    Ok(Some((m, bytes)))
}

fn write_artifact(dir: &Path, name: &str, manifest: &Manifest, bytes: &[u8]) -> Result<(), String> {
    write_atomic(&dir.join(format!("{name}.bpk")), bytes)?;
    write_atomic(
        &dir.join(format!("{name}.json")),
        manifest.to_json().as_bytes(),
    )
}

/// The run folder: --run-dir, or runs/<model>-s<seed>.
fn run_dir_of(args: &Args, kind: ModelKind) -> PathBuf {
    args.run_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-s{}", kind.name(), args.seed)))
}

/// Draws <run_dir>/curve.svg from <run_dir>/log.jsonl.
fn write_curve(run_dir: &std::path::Path, kind: ModelKind, seed: u64) -> Result<(), String> {
    let log_path = run_dir.join("log.jsonl");
    let text = std::fs::read_to_string(&log_path)
        .map_err(|e| format!("cannot read {}: {e}", log_path.display()))?;
    let svg = learning_curve_svg(&text, &format!("{} (seed {seed})", kind.name()));
    write_atomic(&run_dir.join("curve.svg"), svg.as_bytes())
}

fn run(args: Args) -> Result<(), String> {
    let kind = args.model;
    if args.replot {
        let run_dir = run_dir_of(&args, kind);
        write_curve(&run_dir, kind, args.seed)?;
        println!("wrote {}", run_dir.join("curve.svg").display());
        return Ok(());
    }
    let device = spatial_nav::backend::backend_device(&args.backend)?;
    if args.workers == 0 || args.envs == 0 {
        return Err("--workers and --envs must be at least 1".into());
    }
    if args.adapt && args.update != UpdateRule::Rounds {
        return Err(
            "--adapt trains with the paper's rounds (one step per episode's meta-gradient): pass --update rounds".into(),
        );
    }
    if args.adapt && args.model == ModelKind::ScenePrior {
        return Err(
            "--adapt: Scene Prior is non-adaptive, as in the paper and SAVN; drop --adapt".into(),
        );
    }
    if args.adapt && args.model.uses_detections() {
        return Err(format!(
            "--adapt: {} trains non-adaptive, as Du et al. train ORG; drop --adapt",
            args.model.name()
        ));
    }
    if args.detector.is_some() && !args.model.uses_detections() {
        return Err(format!(
            "--detector: {} reads no detections (only org and ours-org do)",
            args.model.name()
        ));
    }
    if !(0.0..=1.0).contains(&args.curriculum) {
        return Err(format!(
            "--curriculum is a fraction of the episode budget in 0..=1, not {}",
            args.curriculum
        ));
    }
    let words = match &args.glove {
        Some(p) => WordVectors::from_glove_text(
            &std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?,
            &p.display().to_string(),
        )?,
        None => WordVectors::builtin(),
    };
    let t0 = Instant::now();
    let ids = train_ids(&args);
    eprintln!(
        "building {} training scenes and 20 validation scenes...",
        ids.len()
    );
    let mut all_ids = ids.clone();
    all_ids.extend(SceneId::all_in(Split::Val));
    let worlds = build_worlds(&all_ids);
    eprintln!("scenes ready in {:.1}s", t0.elapsed().as_secs_f64());

    let encoder = match (args.stage, read_artifact(&args.out, "encoder")?) {
        (Stage::Encoder, _) | (_, None) => {
            let (enc, acc, mae) = pretrain_encoder(&args, &worlds, &ids, &device)?;
            let bytes = module_bytes(enc.clone());
            let mut m = Manifest::new(ArtifactKind::Encoder, &bytes, enc.num_params());
            m.encoder_val = Some((acc, mae));
            m.encoder_visibility_head = enc.visible.is_some();
            m.training_episodes = (args.encoder_frames * args.encoder_epochs) as u64;
            write_artifact(&args.out, "encoder", &m, &bytes)?;
            println!(
                "encoder: validation target-visibility AUC {acc:.2}%, depth MAE {mae:.3} m; saved to {}",
                args.out.join("encoder.bpk").display()
            );
            enc
        }
        (_, Some((m, bytes))) => {
            let enc = load_encoder(&m, &bytes, &device)?;
            if let Some((acc, mae)) = m.encoder_val {
                eprintln!("encoder loaded from {} (validation target-visibility AUC {acc:.2}%, depth MAE {mae:.3} m)", args.out.display());
            }
            enc
        }
    };
    if args.stage == Stage::Encoder {
        return Ok(());
    }
    let encoder_sha = read_artifact(&args.out, "encoder")?
        .map(|(m, _)| m.sha256)
        .ok_or("encoder artifact missing after pretraining")?;
    train_policy(
        &args,
        kind,
        encoder,
        &encoder_sha,
        &words,
        &worlds,
        &ids,
        &device,
    )
}

/// The validation subset: `n` episodes of the fixed validation set, every k-th, so that all four
/// room types and all scenes are in it.
fn validation_subset(n: usize) -> Vec<Episode> {
    let set = fixed_set(Split::Val).expect("committed validation set");
    let k = (set.episodes.len() / n.max(1)).max(1);
    set.episodes.into_iter().step_by(k).take(n).collect()
}

/// What a policy run holds fixed while it trains.
struct PolicyRun<'a> {
    run_dir: PathBuf,
    config: ModelConfig,
    params: usize,
    encoder_sha: &'a str,
    words: &'a WordVectors,
    worlds: &'a HashMap<SceneId, Arc<World>>,
    val_eps: Vec<Episode>,
    device: &'a Device,
}

impl PolicyRun<'_> {
    /// Validates the shared policy on the subset, keeps it as `best` when it beats the best so
    /// far, and checkpoints the run: the log line first, so that a kill before the checkpoint
    /// lands resumes from the previous one and trims this line, and a kill after keeps it.
    fn validate_and_checkpoint(
        &self,
        shared: &Mutex<A3cShared>,
        cache: &mut FeatureCache,
        progress: &mut Progress,
        streams: Option<(u64, u64)>,
        mut line: serde_json::Value,
        log: &mut TrainingLog,
    ) -> Result<(), String> {
        // The parameters and the optimiser state of one moment (A3C's workers wait).
        let (frozen, optim_bytes) = {
            let g = shared.lock().expect("the shared policy");
            let p = g.policy.as_ref().expect("the shared policy is in place");
            (p.valid(), g.optim.to_bytes())
        };
        let outcomes: Vec<Outcome> = run_policy_episodes(
            &frozen,
            true,
            cache,
            self.words,
            self.worlds,
            &self.val_eps,
            0,
            VALIDATION_SEED,
            VALIDATION_BATCH,
            self.device,
            |_| {},
        )
        .into_iter()
        .map(|(o, _)| o)
        .collect();
        let report = Report::new(&self.config.name(), "val-subset", &outcomes);
        let s = report.overall.success;
        progress.last_val_success = Some(s);
        line["val_success"] = s.into();
        line["val_spl"] = report.overall.spl.into();
        let bytes = module_bytes(frozen);
        let mut m = Manifest::new(ArtifactKind::Policy, &bytes, self.params);
        m.model = Some(self.config.clone());
        m.word_vectors = Some(self.words.id().to_string());
        m.training_episodes = progress.init_episodes + progress.episodes;
        m.encoder_sha256 = Some(self.encoder_sha.to_string());
        if progress.best_val_success.is_none_or(|b| s > b) {
            progress.best_val_success = Some(s);
            m.best_val_success = Some(s);
            write_artifact(&self.run_dir, "best", &m, &bytes)?;
        }
        m.best_val_success = progress.best_val_success;
        if let Some((rng, sampler)) = streams {
            progress.rng_state = Some(rng);
            progress.sampler_rng_state = Some(sampler);
        }
        log.write(&line)?;
        checkpoint::save(
            &self.run_dir,
            &Checkpoint {
                progress: progress.clone(),
                manifest: m,
                weights: bytes,
                optimizer: optim_bytes,
            },
        )
    }
}

#[allow(clippy::too_many_arguments)]
fn train_policy(
    args: &Args,
    kind: ModelKind,
    encoder: Encoder,
    encoder_sha: &str,
    words: &WordVectors,
    worlds: &HashMap<SceneId, Arc<World>>,
    ids: &[SceneId],
    device: &Device,
) -> Result<(), String> {
    let run_dir = run_dir_of(args, kind);
    std::fs::create_dir_all(&run_dir)
        .map_err(|e| format!("cannot create {}: {e}", run_dir.display()))?;
    let mut config = ModelConfig::new(kind, FEATURE_DIM, words.dim());
    config.adaptation = args.adapt.then(|| Adaptation::for_kind(kind));
    if let Some(detector) = args.detector {
        config.detector = Some(detector);
    }
    let ad = device.clone().autodiff();
    let Start {
        policy,
        optim,
        mut progress,
        resumed,
    } = start_run(args, kind, &config, &run_dir, encoder_sha, words, &ad)?;
    // A fresh Scene Prior policy takes its frozen inputs (the class head, the node words) from
    // this run's encoder and words; a resumed one holds them already.
    let policy = if resumed {
        policy
    } else {
        policy.with_scene_prior_inputs(&encoder, words)
    };
    let params = policy.num_params();
    eprintln!("model {}: {} parameters", kind.name(), params);
    let run = PolicyRun {
        run_dir,
        config: policy.config.clone(),
        params,
        encoder_sha,
        words,
        worlds,
        val_eps: validation_subset(args.val_episodes),
        device,
    };
    let train_worlds: Vec<Arc<World>> = ids.iter().map(|id| worlds[id].clone()).collect();
    let mut cache = FeatureCache::new(encoder.clone(), device.clone());
    let total_updates = args.episodes.div_ceil(args.envs as u64);
    let mut log = TrainingLog::open(&run.run_dir, resumed, &progress, total_updates)?;
    let started = Instant::now();
    let elapsed_before = progress.elapsed_s;
    // Validation every `val_every` updates of 12 episodes, counted in episodes so that A3C's
    // smaller per-worker updates validate as often.
    let val_interval = args.val_every * (args.envs * args.workers) as u64;
    let mut next_val = (progress.episodes / val_interval + 1) * val_interval;
    // A2C updates this from the main thread; A3C's workers share it.
    let shared = Mutex::new(A3cShared {
        policy: Some(policy),
        optim,
        episodes: progress.episodes,
    });
    let stop = AtomicBool::new(false);
    let recipe = A3cRecipe {
        rule: args.update,
        lr: learning_rate(args),
        curriculum_until: (args.curriculum * args.episodes as f64) as u64,
        meta: args.meta,
    };
    std::thread::scope(|scope| -> Result<(), String> {
        let mut source = if args.workers > 1 {
            let (sender, updates) = std::sync::mpsc::channel::<A3cUpdate>();
            for w in 0..args.workers as u64 {
                let worker = A3cWorker {
                    cache: FeatureCache::new(encoder.clone(), device.clone()),
                    sampler: TrainingSampler::new(
                        train_worlds.clone(),
                        args.seed ^ (progress.updates << 20) ^ ((w + 1) << 48),
                    ),
                    rng: Rng::derived(args.seed, &[0xa3c, progress.updates, w]),
                    envs: args.envs,
                };
                let (sender, shared, stop, ad, recipe) =
                    (sender.clone(), &shared, &stop, &ad, &recipe);
                scope.spawn(move || a3c_worker(worker, shared, stop, sender, words, recipe, ad));
            }
            UpdateSource::Asynchronous { updates }
        } else {
            // The episode and action streams continue where a resumed run stopped: from their
            // saved states, or (checkpoints saved before those were) from seeds derived from
            // the update.
            let mut sampler =
                TrainingSampler::new(train_worlds.clone(), args.seed ^ (progress.updates << 20));
            let mut rng = Rng::derived(args.seed, &[0xa2c, progress.updates]);
            if let (Some(r), Some(s)) = (progress.rng_state, progress.sampler_rng_state) {
                rng = Rng::new(r);
                sampler.set_rng_state(s);
            }
            UpdateSource::Synchronous {
                sampler,
                rng,
                envs: args.envs,
            }
        };
        let outcome = (|| -> Result<(), String> {
            while progress.updates < total_updates {
                let update = source.next(&shared, &mut cache, words, &recipe, &ad)?;
                let stats = &update.stats;
                if !stats.loss.is_finite() {
                    log.abandon();
                    return Err(format!(
                        "loss became {} at update {}; the last good checkpoint is {}",
                        stats.loss,
                        progress.updates,
                        run.run_dir.join(checkpoint::CHECKPOINT_DIR).display()
                    ));
                }
                progress.updates += 1;
                progress.episodes += stats.episodes as u64;
                progress.env_steps += stats.steps as u64;
                progress.elapsed_s = elapsed_before + started.elapsed().as_secs_f64();
                let line = log.record(
                    stats,
                    update.grad_norm,
                    update.max_optimal,
                    &progress,
                    cache.bytes(),
                );
                // A run out of time validates and checkpoints where it stops, as at its end.
                let out_of_time = args.max_minutes > 0.0
                    && started.elapsed().as_secs_f64() > args.max_minutes * 60.0;
                if progress.episodes >= next_val || progress.updates == total_updates || out_of_time
                {
                    while next_val <= progress.episodes {
                        next_val += val_interval;
                    }
                    run.validate_and_checkpoint(
                        &shared,
                        &mut cache,
                        &mut progress,
                        source.stream_states(),
                        line,
                        &mut log,
                    )?;
                } else {
                    log.write(&line)?;
                }
                if out_of_time {
                    eprintln!(
                        "time limit of {} minutes reached at update {}",
                        args.max_minutes, progress.updates
                    );
                    break;
                }
            }
            Ok(())
        })();
        stop.store(true, Ordering::Relaxed);
        outcome
    })?;
    log.finish();
    write_curve(&run.run_dir, kind, args.seed)?;
    // Export the best-validation checkpoint for the page.
    let (m, bytes) =
        read_artifact(&run.run_dir, "best")?.ok_or("no validated checkpoint to export")?;
    let name = run.config.name();
    write_artifact(&args.out, &name, &m, &bytes)?;
    add_to_weights_index(&args.out, &name)?;
    println!(
        "trained {name} for {} episodes ({} env steps) in {:.1} min; best validation Success {:.1}%; exported {}",
        progress.episodes,
        progress.env_steps,
        progress.elapsed_s / 60.0,
        progress.best_val_success.unwrap_or(0.0),
        args.out.join(format!("{name}.bpk")).display()
    );
    Ok(())
}
