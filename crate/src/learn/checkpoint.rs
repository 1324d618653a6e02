//! A training run's checkpoint: the policy, the optimiser state and the progress of one moment,
//! committed together so that a run killed at any instant resumes from a whole checkpoint.
//!
//! Layout in the run folder: `checkpoint/` holds `policy.bpk` + `policy.json` (a weights
//! manifest with the bytes' SHA-256), `optimizer.state` and `progress.json` (which records the
//! optimiser state's SHA-256 and the random streams' states). A save writes a complete
//! `checkpoint.next/`, then swaps folders by renames: `checkpoint/` → `checkpoint.old/`,
//! `checkpoint.next/` → `checkpoint/`, then removes `checkpoint.old/`. A kill between the two
//! renames leaves `checkpoint.old/`, which [`load`] then takes. Runs saved before this layout
//! (`checkpoint.bpk`, `checkpoint.json`, `optimizer.state`, `progress.json` at the top of the
//! folder) still load.

use crate::artifacts::{sha256_hex, Manifest};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How far a run has come, saved with each checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub updates: u64,
    pub episodes: u64,
    pub env_steps: u64,
    pub best_val_success: Option<f64>,
    pub last_val_success: Option<f64>,
    pub elapsed_s: f64,
    /// The A2C loop's random stream (actions, dropout) and the training sampler's, at the
    /// checkpoint, so a resumed run draws what an uninterrupted one would. `None` in runs saved
    /// before they were recorded: those streams restart from seeds derived from `updates`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rng_state: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampler_rng_state: Option<u64>,
    /// Episodes the `--init` policy had been trained for before this run (0 for a fresh start).
    #[serde(default)]
    pub init_episodes: u64,
    /// SHA-256 of the checkpoint's `optimizer.state` (`None` in the old layout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer_sha256: Option<String>,
}

/// One saved moment of a run.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub progress: Progress,
    pub manifest: Manifest,
    pub weights: Vec<u8>,
    pub optimizer: Vec<u8>,
}

/// The checkpoint folder's name inside a run folder.
pub const CHECKPOINT_DIR: &str = "checkpoint";
const NEXT_DIR: &str = "checkpoint.next";
const OLD_DIR: &str = "checkpoint.old";
const WEIGHTS: &str = "policy.bpk";
const MANIFEST: &str = "policy.json";
const OPTIMIZER: &str = "optimizer.state";
const PROGRESS: &str = "progress.json";

/// Fault injection for the kill tests: with `SPATIAL_NAV_ABORT_AT=<point>` set, the process
/// aborts at that point of a save, as a SIGKILL there would leave the folder.
fn fault_point(point: &str) {
    if std::env::var("SPATIAL_NAV_ABORT_AT").is_ok_and(|v| v == point) {
        eprintln!("aborting at {point} (SPATIAL_NAV_ABORT_AT)");
        std::process::abort();
    }
}

fn write_synced(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let mut f =
        std::fs::File::create(path).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn sync_dir(dir: &Path) {
    // Makes the renames durable; where a folder cannot be opened (some filesystems), the
    // rename's atomicity still holds.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Saves `c` as the run's checkpoint, replacing the previous one only once `c` is complete.
pub fn save(run_dir: &Path, c: &Checkpoint) -> Result<(), String> {
    let next = run_dir.join(NEXT_DIR);
    let current = run_dir.join(CHECKPOINT_DIR);
    let old = run_dir.join(OLD_DIR);
    let err =
        |what: &str, p: &Path, e: std::io::Error| format!("cannot {what} {}: {e}", p.display());
    if next.exists() {
        std::fs::remove_dir_all(&next).map_err(|e| err("remove", &next, e))?;
    }
    std::fs::create_dir_all(&next).map_err(|e| err("create", &next, e))?;
    let mut progress = c.progress.clone();
    progress.optimizer_sha256 = Some(sha256_hex(&c.optimizer));
    let progress_json = serde_json::to_string_pretty(&progress).expect("progress serialises");
    write_synced(&next.join(WEIGHTS), &c.weights)?;
    write_synced(&next.join(MANIFEST), c.manifest.to_json().as_bytes())?;
    write_synced(&next.join(OPTIMIZER), &c.optimizer)?;
    fault_point("checkpoint-files");
    write_synced(&next.join(PROGRESS), progress_json.as_bytes())?;
    sync_dir(&next);
    if current.exists() {
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| err("remove", &old, e))?;
        }
        std::fs::rename(&current, &old).map_err(|e| err("rename", &current, e))?;
        fault_point("checkpoint-swap");
    }
    std::fs::rename(&next, &current).map_err(|e| err("rename", &next, e))?;
    sync_dir(run_dir);
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| err("remove", &old, e))?;
    }
    // The old layout's files would shadow nothing (the folder is read first), but they are
    // stale from now on: remove them so nobody reads them by hand.
    for f in ["checkpoint.bpk", "checkpoint.json", OPTIMIZER, PROGRESS] {
        let p = run_dir.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| err("remove", &p, e))?;
        }
    }
    Ok(())
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

fn read_dir_checkpoint(dir: &Path) -> Result<Checkpoint, String> {
    read_files(
        &dir.join(MANIFEST),
        &dir.join(WEIGHTS),
        &dir.join(OPTIMIZER),
        &dir.join(PROGRESS),
        true,
    )
}

fn read_files(
    manifest: &Path,
    weights: &Path,
    optimizer: &Path,
    progress: &Path,
    hashed: bool,
) -> Result<Checkpoint, String> {
    let files = CheckpointFiles {
        progress: (progress, read(progress)?),
        manifest: (manifest, read(manifest)?),
        weights: (weights, read(weights)?),
        optimizer: (optimizer, read(optimizer)?),
    };
    parse_files(files, hashed)
}

/// A checkpoint's four files as read: each one's path (for messages) and bytes.
pub struct CheckpointFiles<'a> {
    pub progress: (&'a Path, Vec<u8>),
    pub manifest: (&'a Path, Vec<u8>),
    pub weights: (&'a Path, Vec<u8>),
    pub optimizer: (&'a Path, Vec<u8>),
}

/// Checks a checkpoint's files against each other: the progress and the manifest parse, the
/// weights have the manifest's SHA-256 and the optimiser state the progress's (`hashed`: the
/// progress must record it, as every checkpoint of the folder layout does). The bytes are
/// untrusted; each error names the file.
pub fn parse_files(files: CheckpointFiles, hashed: bool) -> Result<Checkpoint, String> {
    let (progress, progress_bytes) = files.progress;
    let (manifest, manifest_bytes) = files.manifest;
    let (weights, w) = files.weights;
    let (optimizer, o) = files.optimizer;
    let text = String::from_utf8(progress_bytes)
        .map_err(|_| format!("{} is not UTF-8", progress.display()))?;
    let progress_v: Progress =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", progress.display()))?;
    let mtext = String::from_utf8(manifest_bytes)
        .map_err(|_| format!("{} is not UTF-8", manifest.display()))?;
    let m = Manifest::from_json(&mtext).map_err(|e| format!("{}: {e}", manifest.display()))?;
    m.check_bytes(&w)
        .map_err(|e| format!("{}: {e}", weights.display()))?;
    match &progress_v.optimizer_sha256 {
        Some(want) if *want != sha256_hex(&o) => {
            return Err(format!(
                "{}: SHA-256 differs from the one {} records (corrupt or truncated)",
                optimizer.display(),
                progress.display()
            ))
        }
        None if hashed => {
            return Err(format!(
                "{} records no optimiser SHA-256",
                progress.display()
            ))
        }
        _ => {}
    }
    Ok(Checkpoint {
        progress: progress_v,
        manifest: m,
        weights: w,
        optimizer: o,
    })
}

/// Where a run folder's checkpoint was found.
#[derive(Clone, Debug)]
pub struct Found {
    pub checkpoint: Checkpoint,
    pub path: PathBuf,
}

/// The run's last complete checkpoint, `None` when the folder has none. A checkpoint that is
/// present but corrupt or truncated is an error naming the file, never skipped silently; only
/// the leftover of a save cut between its two renames (`checkpoint.old/` without
/// `checkpoint/`) is taken in its place, because that is the previous complete checkpoint.
pub fn load(run_dir: &Path) -> Result<Option<Found>, String> {
    let current = run_dir.join(CHECKPOINT_DIR);
    let old = run_dir.join(OLD_DIR);
    for dir in [&current, &old] {
        if dir.is_dir() {
            let checkpoint = read_dir_checkpoint(dir).map_err(|e| {
                format!(
                    "the checkpoint {} is unusable: {e}. Nothing was overwritten; move the run \
                     folder aside (or restore the file) and run again, or start afresh without \
                     --resume in another --run-dir",
                    dir.display()
                )
            })?;
            return Ok(Some(Found {
                checkpoint,
                path: dir.clone(),
            }));
        }
    }
    let legacy = run_dir.join("checkpoint.bpk");
    if legacy.exists() {
        let checkpoint = read_files(
            &run_dir.join("checkpoint.json"),
            &legacy,
            &run_dir.join(OPTIMIZER),
            &run_dir.join(PROGRESS),
            false,
        )
        .map_err(|e| format!("the checkpoint {} is unusable: {e}", legacy.display()))?;
        return Ok(Some(Found {
            checkpoint,
            path: legacy,
        }));
    }
    Ok(None)
}

/// Whether the run folder holds a checkpoint (of either layout, complete or not).
pub fn exists(run_dir: &Path) -> bool {
    [CHECKPOINT_DIR, OLD_DIR, "checkpoint.bpk"]
        .iter()
        .any(|f| run_dir.join(f).exists())
}

/// Drops the log lines of updates after the checkpoint's: a killed run logged updates it will
/// train again. Lines that do not parse (a line cut by the kill) go too.
pub fn trim_log_to_checkpoint(log_path: &Path, updates: u64) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(log_path) else {
        return Ok(()); // no log yet: nothing to trim
    };
    let kept: String = text
        .lines()
        .filter(|line| {
            serde_json::from_str::<serde_json::Value>(line)
                .ok()
                .and_then(|v| v.get("update")?.as_u64())
                .is_some_and(|u| u <= updates)
        })
        .flat_map(|line| [line, "\n"])
        .collect();
    if kept.len() == text.len() {
        return Ok(());
    }
    let tmp = log_path.with_extension("jsonl.tmp");
    std::fs::write(&tmp, kept)
        .and_then(|()| std::fs::rename(&tmp, log_path))
        .map_err(|e| format!("cannot trim {}: {e}", log_path.display()))
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::artifacts::ArtifactKind;

    fn sample(updates: u64, fill: u8) -> Checkpoint {
        let weights = vec![fill; 1000];
        Checkpoint {
            progress: Progress {
                updates,
                episodes: 12 * updates,
                rng_state: Some(updates * 7),
                sampler_rng_state: Some(updates * 11),
                ..Progress::default()
            },
            manifest: Manifest::new(ArtifactKind::Policy, &weights, 250),
            weights,
            optimizer: vec![fill ^ 0xff; 300],
        }
    }

    fn temp_run(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("spatial-nav-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn saves_load_back_and_replace_the_previous_whole() {
        let dir = temp_run("roundtrip");
        assert!(load(&dir).unwrap().is_none());
        save(&dir, &sample(2, 1)).unwrap();
        save(&dir, &sample(4, 2)).unwrap();
        let found = load(&dir).unwrap().unwrap();
        assert_eq!(found.checkpoint.progress.updates, 4);
        assert_eq!(found.checkpoint.progress.rng_state, Some(28));
        assert_eq!(found.checkpoint.weights, vec![2; 1000]);
        assert_eq!(found.checkpoint.optimizer, vec![0xfd; 300]);
        assert!(!dir.join(NEXT_DIR).exists() && !dir.join(OLD_DIR).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_save_cut_between_its_renames_leaves_the_previous_checkpoint() {
        let dir = temp_run("cut");
        save(&dir, &sample(2, 1)).unwrap();
        // What a kill right after the first rename leaves: the old folder moved aside and a
        // complete next one not yet in place.
        std::fs::rename(dir.join(CHECKPOINT_DIR), dir.join(OLD_DIR)).unwrap();
        std::fs::create_dir_all(dir.join(NEXT_DIR)).unwrap();
        let found = load(&dir).unwrap().unwrap();
        assert_eq!(found.checkpoint.progress.updates, 2);
        // The next save completes over both leftovers.
        save(&dir, &sample(4, 2)).unwrap();
        assert_eq!(load(&dir).unwrap().unwrap().checkpoint.progress.updates, 4);
        assert!(!dir.join(NEXT_DIR).exists() && !dir.join(OLD_DIR).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn corrupt_or_truncated_files_are_refused_by_name_and_kept() {
        for (file, cut) in [
            (WEIGHTS, 999),
            (OPTIMIZER, 299),
            (PROGRESS, 10),
            (MANIFEST, 20),
        ] {
            let dir = temp_run("corrupt");
            save(&dir, &sample(2, 1)).unwrap();
            let path = dir.join(CHECKPOINT_DIR).join(file);
            let bytes = std::fs::read(&path).unwrap();
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let err = load(&dir).unwrap_err();
            assert!(
                err.contains(file) && err.contains("unusable"),
                "{file}: {err}"
            );
            assert_eq!(
                std::fs::read(&path).unwrap(),
                &bytes[..cut],
                "{file} was rewritten"
            );
            // Flipping one byte (same length) is caught too, for the hashed files.
            if file == WEIGHTS || file == OPTIMIZER {
                let mut flipped = bytes.clone();
                flipped[cut / 2] ^= 1;
                std::fs::write(&path, &flipped).unwrap();
                let err = load(&dir).unwrap_err();
                assert!(err.contains("SHA-256"), "{file}: {err}");
            }
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn old_layout_runs_still_load() {
        let dir = temp_run("legacy");
        let c = sample(3, 5);
        std::fs::write(dir.join("checkpoint.bpk"), &c.weights).unwrap();
        std::fs::write(dir.join("checkpoint.json"), c.manifest.to_json()).unwrap();
        std::fs::write(dir.join(OPTIMIZER), &c.optimizer).unwrap();
        let old_progress = r#"{"updates": 3, "episodes": 36, "env_steps": 100,
            "best_val_success": 10.0, "last_val_success": 5.0, "elapsed_s": 1.5}"#;
        std::fs::write(dir.join(PROGRESS), old_progress).unwrap();
        let found = load(&dir).unwrap().unwrap();
        assert_eq!(found.checkpoint.progress.updates, 3);
        assert_eq!(found.checkpoint.progress.rng_state, None);
        // Saving moves the run to the new layout and removes the old files.
        save(&dir, &sample(6, 6)).unwrap();
        assert!(!dir.join("checkpoint.bpk").exists() && !dir.join(PROGRESS).exists());
        assert_eq!(load(&dir).unwrap().unwrap().checkpoint.progress.updates, 6);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_log_keeps_the_checkpoints_updates_only() {
        let dir = temp_run("log");
        let log = dir.join("log.jsonl");
        std::fs::write(
            &log,
            "{\"update\":1}\n{\"update\":2}\n{\"update\":3}\n{\"upd",
        )
        .unwrap();
        trim_log_to_checkpoint(&log, 2).unwrap();
        assert_eq!(
            std::fs::read_to_string(&log).unwrap(),
            "{\"update\":1}\n{\"update\":2}\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
