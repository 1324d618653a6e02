//! How a run begins: from its folder's last checkpoint (`--resume`), from a trained policy
//! (`--init`), or fresh; and the refusals that keep a run from overwriting another.

use crate::{read_artifact, Args};
use burn::prelude::*;
use spatial_nav::amsgrad::Amsgrad;
use spatial_nav::artifacts::load_policy;
use spatial_nav::checkpoint::{self, Progress};
use spatial_nav::model::{Adaptation, ModelConfig, ModelKind, Policy};
use spatial_nav::words::WordVectors;
use std::path::Path;

/// The policy, optimiser and progress a run starts training from.
pub struct Start {
    pub policy: Policy,
    pub optim: Amsgrad,
    pub progress: Progress,
    /// Continued from a checkpoint (its log and streams continue too).
    pub resumed: bool,
}

/// The run's start in `run_dir`: its checkpoint with `--resume` (refused when `--adapt` does
/// not match it), else `--init`'s policy, else a fresh `Policy::new(config, seed)`. Without
/// `--resume`, a folder that already holds a checkpoint is refused.
pub fn start_run(
    args: &Args,
    kind: ModelKind,
    config: &ModelConfig,
    run_dir: &Path,
    encoder_sha: &str,
    words: &WordVectors,
    ad: &Device,
) -> Result<Start, String> {
    let mut start = Start {
        policy: Policy::new(config.clone(), args.seed, ad),
        optim: Amsgrad::savn(),
        progress: Progress::default(),
        resumed: false,
    };
    if args.resume {
        match checkpoint::load(run_dir)? {
            Some(found) => {
                let c = found.checkpoint;
                let path = found.path.display();
                start.policy = load_policy(&c.manifest, &c.weights, Some(kind), words.id(), ad)
                    .map_err(|e| format!("{path}: {e}"))?;
                start.optim = start
                    .optim
                    .from_bytes(&c.optimizer, &start.policy)
                    .map_err(|e| format!("bad optimizer state in {path}: {e}"))?;
                start.progress = c.progress;
                start.resumed = true;
                if start.policy.config.adaptation.is_some() != args.adapt {
                    let (held, fix) = if args.adapt {
                        (" non-adaptive", "drop")
                    } else {
                        ("n adaptive", "pass")
                    };
                    return Err(format!(
                        "{path} holds a{held} run: {fix} --adapt to resume it"
                    ));
                }
                same_detector(&start.policy, config, &path.to_string())?;
                eprintln!(
                    "resuming at update {} ({} episodes) from {path}",
                    start.progress.updates, start.progress.episodes,
                );
            }
            None => eprintln!("no checkpoint in {}: starting fresh", run_dir.display()),
        }
    } else if checkpoint::exists(run_dir) {
        return Err(format!(
            "{} already holds a run's checkpoint: pass --resume to continue it, or choose another --run-dir (nothing is overwritten)",
            run_dir.display()
        ));
    }
    if let (false, Some(path)) = (start.resumed, &args.init) {
        let (policy, episodes) = warm_start(path, args, config, encoder_sha, words, ad)?;
        eprintln!(
            "starting from {} ({episodes} episodes of training)",
            path.display()
        );
        start.policy = policy;
        start.progress.init_episodes = episodes;
    }
    Ok(start)
}

/// `--init`: the policy a run starts from, and the episodes it was trained for. A
/// non-adaptive policy gains a fresh learned loss when the run adapts (`seed` draws it).
fn warm_start(
    path: &Path,
    args: &Args,
    config: &ModelConfig,
    encoder_sha: &str,
    words: &WordVectors,
    device: &Device,
) -> Result<(Policy, u64), String> {
    let name = path
        .file_stem()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("--init {}: not a weights file", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let (m, bytes) = read_artifact(dir, name)?.ok_or_else(|| {
        format!(
            "--init {}: needs {name}.bpk and {name}.json in {}",
            path.display(),
            dir.display()
        )
    })?;
    if m.encoder_sha256.as_deref() != Some(encoder_sha) {
        return Err(format!(
            "--init {}: trained on encoder {}, but this run's encoder is {encoder_sha}",
            path.display(),
            m.encoder_sha256.as_deref().unwrap_or("?")
        ));
    }
    let kind = config.kind;
    let policy = load_policy(&m, &bytes, Some(kind), words.id(), device)
        .map_err(|e| format!("--init {}: {e}", path.display()))?;
    let policy = match (policy.config.adaptation.is_some(), args.adapt) {
        (false, true) => policy.with_adaptation(Adaptation::for_kind(kind), args.seed),
        (true, false) => {
            return Err(format!(
                "--init {}: an adaptive policy; pass --adapt to train it on",
                path.display()
            ))
        }
        _ => policy,
    };
    same_detector(&policy, config, &format!("--init {}", path.display()))?;
    Ok((policy, m.training_episodes))
}

/// Refuses to go on from a policy that reads another detector than this run's.
fn same_detector(policy: &Policy, config: &ModelConfig, what: &str) -> Result<(), String> {
    let name = |d: Option<spatial_nav::model::Detector>| d.map_or("no", |d| d.name());
    if policy.config.detector != config.detector {
        return Err(format!(
            "{what} reads the {} detector, this run the {} one: pass --detector {}",
            name(policy.config.detector),
            name(config.detector),
            name(policy.config.detector)
        ));
    }
    Ok(())
}
