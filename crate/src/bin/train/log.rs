//! A run's training log: the progress bar, the status lines (when stderr is not a terminal),
//! and `log.jsonl`, one line per update.

use spatial_nav::a2c::UpdateStats;
use spatial_nav::checkpoint::{self, Progress};
use spatial_nav::cli::{peak_rss_mb, progress_bar};
use std::collections::VecDeque;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Updates whose episodes the running training Success averages.
const RUNNING_UPDATES: usize = 50;
/// Seconds of updates the env-steps-per-second figure averages.
const THROUGHPUT_WINDOW_S: f64 = 5.0;
/// Updates between two status lines on a stderr that is not a terminal (a log file).
const STATUS_EVERY: u64 = 50;

pub struct TrainingLog {
    path: PathBuf,
    file: std::fs::File,
    bar: indicatif::ProgressBar,
    recent: VecDeque<(usize, usize)>,
    window_steps: usize,
    window_start: Instant,
    steps_per_s: f64,
}

impl TrainingLog {
    /// Opens `<run_dir>/log.jsonl`: a resumed run keeps its lines up to its checkpoint's update
    /// and continues them; a fresh one replaces whatever a dead run left there.
    pub fn open(
        run_dir: &Path,
        resumed: bool,
        progress: &Progress,
        total_updates: u64,
    ) -> Result<TrainingLog, String> {
        let path = run_dir.join("log.jsonl");
        if resumed {
            checkpoint::trim_log_to_checkpoint(&path, progress.updates)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(resumed)
            .write(true)
            .truncate(!resumed)
            .open(&path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let bar = progress_bar(
            total_updates,
            "{msg} [{bar:30}] {pos}/{len} updates {elapsed_precise} eta {eta}",
        );
        bar.set_position(progress.updates);
        Ok(TrainingLog {
            path,
            file,
            bar,
            recent: VecDeque::new(),
            window_steps: 0,
            window_start: Instant::now(),
            steps_per_s: 0.0,
        })
    }

    /// Counts an applied update (already added to `progress`): the throughput, the running
    /// training Success, the bar and the status line. Returns the update's JSONL line, to which
    /// a validation adds its figures before [`TrainingLog::write`].
    pub fn record(
        &mut self,
        stats: &UpdateStats,
        grad_norm: f32,
        max_optimal: Option<u32>,
        progress: &Progress,
        feature_cache_bytes: usize,
    ) -> serde_json::Value {
        self.window_steps += stats.steps;
        self.recent.push_back((stats.successes, stats.episodes));
        if self.recent.len() > RUNNING_UPDATES {
            self.recent.pop_front();
        }
        let window = self.window_start.elapsed().as_secs_f64();
        if window > THROUGHPUT_WINDOW_S {
            self.steps_per_s = self.window_steps as f64 / window;
            self.window_steps = 0;
            self.window_start = Instant::now();
        }
        let (won, played) = self
            .recent
            .iter()
            .fold((0, 0), |(w, p), r| (w + r.0, p + r.1));
        let running = 100.0 * won as f64 / played.max(1) as f64;
        let last_val = progress
            .last_val_success
            .map(|v| format!("{v:.1}%"))
            .unwrap_or("-".into());
        self.bar.set_position(progress.updates);
        if progress.updates.is_multiple_of(STATUS_EVERY) && !std::io::stderr().is_terminal() {
            eprintln!(
                "update {} | episodes {} | {:.0} env steps/s | train Success {running:.1}% | last val Success {last_val}",
                progress.updates, progress.episodes, self.steps_per_s,
            );
        }
        self.bar.set_message(format!(
            "ep {} | {:.0} steps/s | train S {running:.1}% | val S {last_val}",
            progress.episodes, self.steps_per_s,
        ));
        serde_json::json!({
            "update": progress.updates, "episodes": progress.episodes, "env_steps": progress.env_steps,
            "elapsed_s": progress.elapsed_s, "loss": stats.loss, "policy_loss": stats.policy_loss,
            "value_loss": stats.value_loss, "entropy": stats.entropy,
            "train_success": 100.0 * stats.successes as f64 / stats.episodes as f64,
            "steps_per_s": self.steps_per_s, "grad_norm": grad_norm, "max_optimal": max_optimal,
            "feature_cache_mb": feature_cache_bytes as f64 / 1e6, "peak_rss_mb": peak_rss_mb(),
        })
    }

    pub fn write(&mut self, line: &serde_json::Value) -> Result<(), String> {
        writeln!(self.file, "{line}")
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }

    /// Leaves the bar where a failed run stopped.
    pub fn abandon(&self) {
        self.bar.abandon();
    }

    pub fn finish(&self) {
        self.bar.finish();
    }
}
