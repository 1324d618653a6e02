//! The paper's Tables 1 and 2 from measured test reports: each system's mean and spread over
//! seeds in the paper's columns, beside the paper's own numbers (SPEC §3), plus a per-room table.
//! Plain data in, Markdown out; `eval --tables` feeds it the reports `scripts/reproduce.sh`
//! writes.

use crate::metrics::{
    bootstrap_intervals_95, leaves_zero_out, paired_difference_intervals_95, seed_interval_95,
    EpisodeScore, Interval, Report, Summary,
};
use std::collections::BTreeMap;

/// One system's row of the paper: SPL, Success, SPL L≥5, Success L≥5 (AI2-THOR, SPEC §3).
pub struct PaperRow {
    pub system: &'static str,
    pub label: &'static str,
    pub table: u8,
    pub numbers: Option<[f64; 4]>,
}

/// The systems in the order the paper's tables list them; `system` is the run's name: the
/// policy's (`ModelConfig::name`: "ours", "savn", "no-target-adaptive", ...), or `ours-a3c` for
/// ours adapting under A3C.
pub const PAPER_ROWS: &[PaperRow] = &[
    PaperRow {
        system: "random",
        label: "Random",
        table: 1,
        numbers: None,
    },
    PaperRow {
        system: "scene-prior",
        label: "Scene Prior",
        table: 1,
        numbers: Some([15.47, 35.13, 11.37, 22.25]),
    },
    PaperRow {
        system: "savn",
        label: "SAVN",
        table: 1,
        numbers: Some(SAVN),
    },
    PaperRow {
        system: "ours-a3c",
        label: "Ours (A3C)",
        table: 1,
        numbers: Some([16.99, 43.20, 15.51, 31.71]),
    },
    PaperRow {
        system: "ours-adaptive",
        label: "Ours (A2C)",
        table: 1,
        numbers: Some(OURS_A2C),
    },
    // Extra rows, not in the paper's Table 1: the non-adaptive agents the adaptive ones start
    // from. The baseline's numbers are SAVN's paper's non-adaptive A3C.
    PaperRow {
        system: "baseline",
        label: "Baseline, non-adaptive (extra)",
        table: 1,
        numbers: Some([14.68, 33.04, 11.69, 21.44]),
    },
    PaperRow {
        system: "ours",
        label: "Ours, non-adaptive (extra)",
        table: 1,
        numbers: None,
    },
    PaperRow {
        system: "oracle",
        label: "Oracle (shortest path)",
        table: 1,
        numbers: None,
    },
    PaperRow {
        system: "savn",
        label: "SAVN",
        table: 2,
        numbers: Some(SAVN),
    },
    PaperRow {
        system: "mha-adaptive",
        label: "Ours (MHA)",
        table: 2,
        numbers: Some([9.80, 30.70, 8.29, 20.36]),
    },
    PaperRow {
        system: "no-target-adaptive",
        label: "Ours w/o p_g",
        table: 2,
        numbers: Some([9.41, 29.60, 7.93, 19.01]),
    },
    PaperRow {
        system: "no-action-adaptive",
        label: "Ours w/o p_a",
        table: 2,
        numbers: Some([14.41, 41.00, 13.07, 29.64]),
    },
    PaperRow {
        system: "no-memory-adaptive",
        label: "Ours w/o p_m",
        table: 2,
        numbers: Some([15.39, 45.60, 14.07, 33.08]),
    },
    PaperRow {
        system: "beta1-adaptive",
        label: "Ours β=1",
        table: 2,
        numbers: Some([13.88, 38.80, 11.30, 26.35]),
    },
    PaperRow {
        system: "ours-adaptive",
        label: "Ours (A2C)",
        table: 2,
        numbers: Some(OURS_A2C),
    },
    // Extra rows: the non-adaptive runs the adaptive ablations start from, and concat (ours
    // with the three attended inputs concatenated, not in the paper).
    PaperRow {
        system: "ours",
        label: "Ours, non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "mha",
        label: "Ours (MHA), non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "no-target",
        label: "Ours w/o p_g, non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "no-action",
        label: "Ours w/o p_a, non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "no-memory",
        label: "Ours w/o p_m, non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "beta1",
        label: "Ours β=1, non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    PaperRow {
        system: "concat",
        label: "Concat (3×3136 into the LSTM), non-adaptive (extra)",
        table: 2,
        numbers: None,
    },
    // The detector setting (Du et al. 2020): the paper gives only ours' gains over ORG
    // (`DETECTOR_GAINS`), no absolute rows.
    PaperRow {
        system: "org",
        label: "ORG (Du et al.)",
        table: 3,
        numbers: None,
    },
    PaperRow {
        system: "ours-org",
        label: "Ours on ORG",
        table: 3,
        numbers: None,
    },
];

/// The paper's gains of ours on ORG over ORG in the detector setting, in its columns' order
/// (SPL, Success, SPL L≥5, Success L≥5), in %; it does not say whether they are points or
/// relative, so Table 3 gives both of ours beside them.
pub const DETECTOR_GAINS: [f64; 4] = [9.1, 9.2, 13.2, 13.7];

/// The paper's SAVN and Ours (A2C) rows, in both of its tables.
const SAVN: [f64; 4] = [16.15, 40.86, 13.91, 28.70];
const OURS_A2C: [f64; 4] = [17.88, 46.20, 15.94, 32.63];

/// One trained (or scripted) run: its test report and what it cost.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub system: String,
    pub seed: u64,
    pub report: Report,
    pub parameters: Option<usize>,
    /// Episodes the run trained in all (its budget, or where the time cap stopped it).
    pub trained_episodes: Option<u64>,
    /// Episodes at the best-validation checkpoint, the one tested.
    pub training_episodes: Option<u64>,
    pub wall_minutes: Option<f64>,
    pub best_val_success: Option<f64>,
}

fn columns(s: &Summary) -> [f64; 4] {
    [s.spl, s.success, s.spl_l5, s.success_l5]
}

/// "mean" for one value, "mean (min–max)" for several.
pub fn mean_and_spread(values: &[f64]) -> String {
    match values {
        [] => "–".into(),
        [v] => format!("{v:.2}"),
        _ => {
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{mean:.2} ({lo:.2}–{hi:.2})")
        }
    }
}

/// One system's four measured columns: the mean over its runs, their spread, and a 95% interval
/// (Student's t over seeds for several runs, a bootstrap over the test episodes for one).
pub struct Measured {
    pub mean: [f64; 4],
    pub interval: [Option<Interval>; 4],
    cells: [String; 4],
}

impl Measured {
    pub fn of(runs: &[&RunResult]) -> Measured {
        let values: Vec<[f64; 4]> = runs.iter().map(|r| columns(&r.report.overall)).collect();
        let bootstrap = match runs {
            [one] => one
                .report
                .episode_scores()
                .ok()
                .and_then(|e| bootstrap_intervals_95(&e)),
            _ => None,
        };
        let column = |k: usize| -> Vec<f64> { values.iter().map(|c| c[k]).collect() };
        let mean: [f64; 4] =
            std::array::from_fn(|k| column(k).iter().sum::<f64>() / runs.len().max(1) as f64);
        let interval: [Option<Interval>; 4] =
            std::array::from_fn(|k| seed_interval_95(&column(k)).or(bootstrap.map(|b| b[k])));
        let cells = std::array::from_fn(|k| match interval[k] {
            Some([lo, hi]) => format!("{} [{lo:.2}–{hi:.2}]", mean_and_spread(&column(k))),
            None => mean_and_spread(&column(k)),
        });
        Measured {
            mean,
            interval,
            cells,
        }
    }
}

/// "n" when every run has the same count, "min–max" otherwise.
fn count_range(counts: impl Iterator<Item = u64>) -> String {
    let counts: Vec<u64> = counts.collect();
    match (counts.iter().min(), counts.iter().max()) {
        (Some(lo), Some(hi)) if lo == hi => lo.to_string(),
        (Some(lo), Some(hi)) => format!("{lo}–{hi}"),
        _ => "–".into(),
    }
}

fn optional<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_else(|| "–".into())
}

/// Tables 1 and 2 and the per-room Success table, in Markdown.
pub fn tables_markdown(runs: &[RunResult]) -> String {
    let mut by_system: BTreeMap<&str, Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        by_system.entry(r.system.as_str()).or_default().push(r);
    }
    let measured: BTreeMap<&str, Measured> = by_system
        .iter()
        .map(|(system, got)| (*system, Measured::of(got)))
        .collect();
    let mut out = String::new();
    for (table, title) in [
        (1u8, "Table 1: navigation on the 1000 test episodes"),
        (2, "Table 2: ablations"),
        (
            3,
            "Table 3: the detector setting (Du et al. 2020; degraded detections)",
        ),
    ] {
        out += &format!("### {title}\n\n");
        out += "| system | seeds | parameters | episodes trained | tested checkpoint (episodes) | run wall min | best val Success | SPL | Success | SPL L≥5 | Success L≥5 | paper SPL | paper Success | paper SPL L≥5 | paper Success L≥5 |\n";
        out += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for row in PAPER_ROWS.iter().filter(|r| r.table == table) {
            let got = by_system.get(row.system).cloned().unwrap_or_default();
            let scripted = matches!(row.system, "random" | "oracle");
            let seeds = if got.is_empty() {
                "not run".to_string()
            } else if scripted {
                "–".to_string()
            } else {
                got.iter()
                    .map(|r| r.seed.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let ours = match measured.get(row.system) {
                Some(m) => m.cells.clone(),
                None => Measured::of(&[]).cells,
            };
            let first = got.first();
            let paper: Vec<String> = match row.numbers {
                Some(n) => n.iter().map(|v| format!("{v:.2}")).collect(),
                None => vec!["–".into(); 4],
            };
            let spread = |values: Vec<f64>| mean_and_spread(&values);
            let tested: Vec<String> = got
                .iter()
                .filter_map(|r| r.training_episodes.map(|e| e.to_string()))
                .collect();
            out += &format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                row.label,
                seeds,
                optional(first.and_then(|r| r.parameters)),
                count_range(got.iter().filter_map(|r| r.trained_episodes)),
                if tested.is_empty() {
                    "–".into()
                } else {
                    tested.join(", ")
                },
                spread(got.iter().filter_map(|r| r.wall_minutes).collect()),
                spread(got.iter().filter_map(|r| r.best_val_success).collect()),
                ours.join(" | "),
                paper.join(" | "),
            );
        }
        if table == 3 {
            out += &detector_gains_markdown(&measured);
        }
        out += "\n";
    }
    out += &orderings_markdown(&measured, &by_system);
    out += "### Success by room type (mean over seeds)\n\n";
    let rooms: Vec<String> = runs
        .first()
        .map(|r| r.report.by_room.keys().cloned().collect())
        .unwrap_or_default();
    out += &format!(
        "| system | {} |\n|---|{}\n",
        rooms.join(" | "),
        "---:|".repeat(rooms.len())
    );
    let mut listed: Vec<&str> = Vec::new();
    for row in PAPER_ROWS {
        if listed.contains(&row.system) {
            continue;
        }
        listed.push(row.system);
        let Some(got) = by_system.get(row.system) else {
            continue;
        };
        let cells: Vec<String> = rooms
            .iter()
            .map(|room| {
                let v: Vec<f64> = got
                    .iter()
                    .filter_map(|r| r.report.by_room.get(room).map(|s| s.success))
                    .collect();
                mean_and_spread(&v)
            })
            .collect();
        out += &format!("| {} | {} |\n", row.label, cells.join(" | "));
    }
    out
}

/// Ours on ORG's gains over ORG, in points and relative to ORG, beside the paper's
/// ([`DETECTOR_GAINS`]); nothing until both have run.
fn detector_gains_markdown(measured: &BTreeMap<&str, Measured>) -> String {
    let (Some(org), Some(ours)) = (measured.get("org"), measured.get("ours-org")) else {
        return String::new();
    };
    let cell = |k: usize| {
        let (a, b) = (org.mean[k], ours.mean[k]);
        let relative = if a > 0.0 {
            format!("{:+.1}%", 100.0 * (b - a) / a)
        } else {
            "–".into()
        };
        format!(
            "{:+.2} ({relative}; paper +{:.1}%)",
            b - a,
            DETECTOR_GAINS[k]
        )
    };
    format!(
        "| Ours on ORG − ORG: points (relative; the paper's gain) | | | | | | | {} | | | | |\n",
        (0..4).map(cell).collect::<Vec<_>>().join(" | ")
    )
}

/// Whether our measurements put two systems in the paper's order, and whether that is more
/// than noise (their 95% intervals apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ordering {
    /// The paper's order, with the intervals apart.
    Holds,
    /// The paper's order, inside the noise (the intervals overlap, or one is unknown).
    HoldsInsideTheNoise,
    /// The other order, inside the noise.
    ReversedInsideTheNoise,
    /// The other order, with the intervals apart.
    Reversed,
}

impl Ordering {
    /// `better` is ahead of `worse` in the paper; these are our means and intervals.
    pub fn of(better: (f64, Option<Interval>), worse: (f64, Option<Interval>)) -> Ordering {
        let apart = match (better.1, worse.1) {
            (Some([blo, bhi]), Some([wlo, whi])) => blo > whi || wlo > bhi,
            _ => false,
        };
        match (better.0 > worse.0, apart) {
            (true, true) => Ordering::Holds,
            (true, false) => Ordering::HoldsInsideTheNoise,
            (false, false) => Ordering::ReversedInsideTheNoise,
            (false, true) => Ordering::Reversed,
        }
    }

    fn words(self) -> &'static str {
        match self {
            Ordering::Holds => "holds, intervals apart",
            Ordering::HoldsInsideTheNoise => "holds, inside the noise",
            Ordering::ReversedInsideTheNoise => "reversed, inside the noise",
            Ordering::Reversed => "reversed, intervals apart",
        }
    }
}

/// Every pair of measured systems that the paper ranks (both with its numbers), on Success and
/// SPL: the paper's order and whether ours agrees, over seeds (or one run's bootstrap); then,
/// for each seed both have run, the paper's better minus its worse paired on that seed's test
/// episodes (`paired_difference_intervals_95`), which takes out how hard each episode is but
/// not how the seed fell.
fn orderings_markdown(
    measured: &BTreeMap<&str, Measured>,
    by_system: &BTreeMap<&str, Vec<&RunResult>>,
) -> String {
    let mut ranked: Vec<&PaperRow> = Vec::new();
    for row in PAPER_ROWS {
        if row.numbers.is_some()
            && measured.contains_key(row.system)
            && !ranked.iter().any(|r| r.system == row.system)
        {
            ranked.push(row);
        }
    }
    let mut out = "### The paper's orderings at this budget\n\n".to_string();
    if ranked.len() < 2 {
        return out + "Fewer than two measured systems have the paper's numbers.\n\n";
    }
    out += "| metric | paper's order | paper | ours | our order | paired on a seed both ran: difference [95% interval] |\n|---|---|---|---|---|---|\n";
    for (k, metric) in [(1usize, "Success"), (0, "SPL")] {
        for (i, a) in ranked.iter().enumerate() {
            for b in &ranked[i + 1..] {
                let (pa, pb) = (a.numbers.unwrap()[k], b.numbers.unwrap()[k]);
                let (better, worse, pbetter, pworse) = if pa >= pb {
                    (a, b, pa, pb)
                } else {
                    (b, a, pb, pa)
                };
                let (mb, mw) = (&measured[better.system], &measured[worse.system]);
                let order =
                    Ordering::of((mb.mean[k], mb.interval[k]), (mw.mean[k], mw.interval[k]));
                out += &format!(
                    "| {metric} | {} > {} | {pbetter:.2} > {pworse:.2} | {} against {} | {} | {} |\n",
                    better.label,
                    worse.label,
                    mb.cells[k],
                    mw.cells[k],
                    order.words(),
                    paired_by_seed(&by_system[better.system], &by_system[worse.system], k)
                );
            }
        }
    }
    out + "\n"
}

/// Column `k` of `better − worse` paired on the test episodes of each seed both have run, as
/// "seed 1: +2.00 [+0.50, +3.50]" joined by "; ", with "(0 outside)" where the interval leaves 0
/// out; "–" without a common seed whose reports keep their episodes.
fn paired_by_seed(better: &[&RunResult], worse: &[&RunResult], k: usize) -> String {
    let mut cells = Vec::new();
    for b in better {
        let Some(w) = worse.iter().find(|w| w.seed == b.seed) else {
            continue;
        };
        let (Ok(eb), Ok(ew)) = (b.report.episode_scores(), w.report.episode_scores()) else {
            continue;
        };
        let Ok(intervals) = paired_difference_intervals_95(&ew, &eb) else {
            continue;
        };
        let d = EpisodeScore::columns(&eb)[k] - EpisodeScore::columns(&ew)[k];
        let [lo, hi] = intervals[k];
        let apart = if leaves_zero_out(intervals[k]) {
            " (0 outside)"
        } else {
            ""
        };
        cells.push(format!(
            "seed {}: {d:+.2} [{lo:+.2}, {hi:+.2}]{apart}",
            b.seed
        ));
    }
    if cells.is_empty() {
        "–".into()
    } else {
        cells.join("; ")
    }
}

/// `eval validation-gap`'s Markdown table: a row per stretch of episodes between `edges`, each
/// run's mean validation Success there with the number of validations it averages (`means`, from
/// [`crate::plot::validation_means_over`]), then each later run minus the first.
pub fn validation_gap_markdown(
    labels: &[String],
    means: &[Vec<Option<(f64, usize)>>],
    edges: &[f64],
) -> String {
    let mut out = String::from("| episodes |");
    for l in labels {
        out += &format!(" {l} |");
    }
    for l in &labels[1..] {
        out += &format!(" {l} − {} |", labels[0]);
    }
    out += "\n|---|";
    out += &"---:|".repeat(2 * labels.len() - 1);
    out += "\n";
    for (k, e) in edges.windows(2).enumerate() {
        out += &format!("| {}–{} |", e[0], e[1]);
        for m in means {
            out += &match m[k] {
                Some((v, n)) => format!(" {v:.1} ({n}) |"),
                None => " – |".to_string(),
            };
        }
        for m in &means[1..] {
            out += &match (m[k], means[0][k]) {
                (Some((v, _)), Some((first, _))) => format!(" {:+.1} |", v - first),
                _ => " – |".to_string(),
            };
        }
        out += "\n";
    }
    out
}

/// Two agents' reports on the same episodes, labelled: each one's four columns, the second's
/// difference from the first, and that difference's 95% paired-bootstrap interval
/// (`paired_difference_intervals_95`), marked "yes" where the interval leaves 0 out, so that the
/// difference is beyond the episodes' noise. An error naming the report when one keeps no
/// episodes, or when the two are of different splits or episodes.
pub fn paired_gap_markdown(
    first: (&str, &Report),
    second: (&str, &Report),
) -> Result<String, String> {
    let scores = |(label, r): (&str, &Report)| -> Result<Vec<EpisodeScore>, String> {
        let scores = r.episode_scores()?;
        if scores.is_empty() {
            return Err(format!(
                "{label}'s report keeps no episodes (written before reports kept them): evaluate it again"
            ));
        }
        Ok(scores)
    };
    if first.1.split != second.1.split {
        return Err(format!(
            "{} is scored on {} and {} on {}: a paired difference needs the same episodes",
            first.0, first.1.split, second.0, second.1.split
        ));
    }
    let (a, b) = (scores(first)?, scores(second)?);
    let intervals = paired_difference_intervals_95(&a, &b)
        .map_err(|e| format!("{} against {}: {e}", second.0, first.0))?;
    let (ca, cb) = (EpisodeScore::columns(&a), EpisodeScore::columns(&b));
    let mut out = format!(
        "| column | {0} | {1} | {1} − {0} | 95% interval (paired bootstrap over the {2} episodes of {3}) | beyond the noise |\n|---|---:|---:|---:|---|---|\n",
        first.0,
        second.0,
        a.len(),
        first.1.split
    );
    for (k, name) in ["SPL", "Success", "SPL L≥5", "Success L≥5"]
        .iter()
        .enumerate()
    {
        let [lo, hi] = intervals[k];
        out += &format!(
            "| {name} | {:.2} | {:.2} | {:+.2} | [{lo:+.2}, {hi:+.2}] | {} |\n",
            ca[k],
            cb[k],
            cb[k] - ca[k],
            if leaves_zero_out(intervals[k]) {
                "yes"
            } else {
                "no"
            }
        );
    }
    Ok(out)
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn the_gap_table_gives_each_stretch_its_means_and_the_difference_from_the_first_run() {
        let labels = ["ours".to_string(), "baseline".to_string()];
        let means = [
            vec![Some((42.625, 4)), Some((47.3, 12))],
            vec![Some((25.6, 4)), None],
        ];
        let table = validation_gap_markdown(&labels, &means, &[40000.0, 48000.0, 72000.0]);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines[0], "| episodes | ours | baseline | baseline − ours |");
        assert_eq!(lines[1], "|---|---:|---:|---:|");
        assert_eq!(lines[2], "| 40000–48000 | 42.6 (4) | 25.6 (4) | -17.0 |");
        assert_eq!(lines[3], "| 48000–72000 | 47.3 (12) | – | – |");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn the_paired_gap_gives_both_runs_the_difference_and_whether_its_interval_leaves_zero_out() {
        // b succeeds where a does and in 40 more of the 1000 episodes (i = 25m + 2).
        let (a, b) = (
            forty_percent_plus("a", "test", 0),
            forty_percent_plus("b", "test", 1),
        );
        let table = paired_gap_markdown(("savn", &a), ("ours", &b)).unwrap();
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(
            lines[0],
            "| column | savn | ours | ours − savn | 95% interval (paired bootstrap over the 1000 episodes of test) | beyond the noise |"
        );
        assert_eq!(lines.len(), 6, "{table}");
        assert!(
            lines[3].starts_with("| Success | 40.00 | 44.00 | +4.00 | [+"),
            "{}",
            lines[3]
        );
        assert!(lines[2..].iter().all(|l| l.ends_with("| yes |")), "{table}");
        // A run against itself: no difference, none beyond the noise.
        let same = paired_gap_markdown(("a", &a), ("a again", &a)).unwrap();
        assert!(
            same.lines().nth(3).unwrap()
                == "| Success | 40.00 | 40.00 | +0.00 | [+0.00, +0.00] | no |",
            "{same}"
        );
        // Refusals name what is wrong.
        let err =
            paired_gap_markdown(("a", &a), ("v", &forty_percent_plus("v", "val", 1))).unwrap_err();
        assert!(err.contains("a is scored on test and v on val"), "{err}");
        let err = paired_gap_markdown(("a", &a), ("old", &report(40.0))).unwrap_err();
        assert!(err.contains("old's report keeps no episodes"), "{err}");
    }

    /// A report of 1000 kitchen episodes (L from 2 to 9, 10 steps taken) succeeding where
    /// i % 5 < 2, and in `extra` (at most 3) of every 25 more, from i % 25 = 2: 40% Success plus
    /// 4 points per extra.
    fn forty_percent_plus(agent: &str, split: &str, extra: u32) -> Report {
        use crate::catalog::RoomType;
        use crate::metrics::Outcome;
        use crate::scene::SceneId;
        let outcomes: Vec<Outcome> = (0..1000u32)
            .map(|i| Outcome {
                scene: SceneId::new(RoomType::Kitchen, 26).unwrap(),
                optimal: 2 + i % 8,
                taken: 10,
                success: i % 5 < 2 || (2..2 + extra).contains(&(i % 25)),
            })
            .collect();
        Report::new(agent, split, &outcomes)
    }

    fn report(success: f64) -> Report {
        let s = Summary {
            episodes: 1000,
            success,
            spl: success / 2.0,
            success_l5: success / 3.0,
            spl_l5: success / 4.0,
            episodes_l5: 800,
        };
        Report {
            agent: "x".into(),
            split: "test".into(),
            episodes: 1000,
            overall: s.clone(),
            by_room: [("kitchen".to_string(), s)].into_iter().collect(),
            episode_outcomes: String::new(),
            target_detected: None,
        }
    }

    fn run(system: &str, seed: u64, success: f64) -> RunResult {
        RunResult {
            system: system.into(),
            seed,
            report: report(success),
            parameters: Some(7),
            trained_episodes: Some(120),
            training_episodes: Some(100),
            wall_minutes: Some(1.5),
            best_val_success: Some(success + 1.0),
        }
    }

    #[test]
    fn spread_over_seeds() {
        assert_eq!(mean_and_spread(&[]), "–");
        assert_eq!(mean_and_spread(&[3.0]), "3.00");
        assert_eq!(mean_and_spread(&[2.0, 4.0, 9.0]), "5.00 (2.00–9.00)");
    }

    #[test]
    fn tables_hold_every_paper_row_and_our_seeds() {
        let md = tables_markdown(&[
            run("ours", 1, 10.0),
            run("ours", 2, 20.0),
            run("baseline", 1, 8.0),
        ]);
        for row in PAPER_ROWS {
            assert!(md.contains(row.label), "{} missing", row.label);
        }
        // Ours: Success mean 15 over seeds 1 and 2 (t interval 15 ± 12.706·7.071/√2, clipped),
        // SPL 7.5 ± 31.77.
        assert!(md.contains("| Ours, non-adaptive (extra) | 1, 2 | 7 | 120 | 100, 100 | 1.50 (1.50–1.50) | 16.00 (11.00–21.00) | 7.50 (5.00–10.00) [0.00–39.27] | 15.00 (10.00–20.00) [0.00–78.53] |"), "{md}");
        assert!(md.contains("46.20"));
        assert!(md.contains("| Ours (MHA) | not run |"));
        // One run without its episodes has no interval.
        assert!(md.contains(
            "| Baseline, non-adaptive (extra) | 1 | 7 | 120 | 100 | 1.50 | 9.00 | 4.00 | 8.00 |"
        ), "{md}");
    }

    /// Table 2's rows with the paper's numbers are the adaptive ablations; the non-adaptive runs
    /// they start from are extra rows without the paper's numbers.
    #[test]
    fn table_2s_paper_rows_are_the_adaptive_ablations() {
        let md = tables_markdown(&[
            run("no-target-adaptive", 1, 30.0),
            run("no-target", 1, 20.0),
        ]);
        assert!(
            md.contains("| Ours w/o p_g | 1 | 7 | 120 | 100 | 1.50 | 31.00 | "),
            "{md}"
        );
        assert!(md.contains("| 9.41 | 29.60 | 7.93 | 19.01 |\n"), "{md}");
        assert!(
            md.contains(
                "| Ours w/o p_g, non-adaptive (extra) | 1 | 7 | 120 | 100 | 1.50 | 21.00 | "
            ),
            "{md}"
        );
        assert!(
            md.contains("| Ours w/o p_a, non-adaptive (extra) | not run |"),
            "{md}"
        );
    }

    /// Table 3 gives ours on ORG's gain over ORG in points and relative, beside the paper's,
    /// once both have run.
    #[test]
    fn table_3_gives_ours_gain_over_org() {
        let md = tables_markdown(&[run("org", 1, 40.0)]);
        assert!(md.contains("### Table 3") && md.contains("| Ours on ORG | not run |"));
        assert!(!md.contains("Ours on ORG − ORG"), "{md}");
        let md = tables_markdown(&[run("org", 1, 40.0), run("ours-org", 1, 50.0)]);
        // Success 40 → 50: +10 points, +25%; SPL 20 → 25: +5 points, +25%.
        assert!(
            md.contains("| +5.00 (+25.0%; paper +9.1%) | +10.00 (+25.0%; paper +9.2%) |"),
            "{md}"
        );
    }

    #[test]
    fn orderings_say_whether_they_hold_and_whether_it_is_noise() {
        let cases = [
            (
                (40.0, Some([37.0, 43.0])),
                (30.0, Some([27.0, 33.0])),
                Ordering::Holds,
            ),
            (
                (40.0, Some([37.0, 43.0])),
                (38.0, Some([35.0, 41.0])),
                Ordering::HoldsInsideTheNoise,
            ),
            (
                (40.0, None),
                (30.0, Some([27.0, 33.0])),
                Ordering::HoldsInsideTheNoise,
            ),
            (
                (38.0, Some([35.0, 41.0])),
                (40.0, Some([37.0, 43.0])),
                Ordering::ReversedInsideTheNoise,
            ),
            (
                (30.0, Some([27.0, 33.0])),
                (40.0, Some([37.0, 43.0])),
                Ordering::Reversed,
            ),
        ];
        for (better, worse, want) in cases {
            assert_eq!(Ordering::of(better, worse), want, "{better:?} {worse:?}");
        }
        // In the tables: the paper ranks Ours (A2C) 46.20 above SAVN 40.86; ours measured
        // below it with two seeds each, far inside the t intervals.
        let md = tables_markdown(&[
            run("ours-adaptive", 1, 30.0),
            run("ours-adaptive", 2, 32.0),
            run("savn", 1, 33.0),
            run("savn", 2, 35.0),
        ]);
        assert!(
            md.contains("| Success | Ours (A2C) > SAVN | 46.20 > 40.86 | 31.00 (30.00–32.00) [18.29–43.71] against 34.00 (33.00–35.00) [21.29–46.71] | reversed, inside the noise | – |"),
            "{md}"
        );
    }

    #[test]
    fn orderings_pair_each_seed_both_systems_ran_on_its_test_episodes() {
        let scored = |system: &str, seed: u64, extra: u32| {
            let mut r = run(system, seed, 0.0);
            r.report = forty_percent_plus(system, "test", extra);
            r
        };
        let md = tables_markdown(&[
            scored("ours-adaptive", 1, 1),
            scored("ours-adaptive", 2, 0),
            scored("savn", 1, 0),
            scored("savn", 3, 0),
        ]);
        let line = md
            .lines()
            .find(|l| l.starts_with("| Success | Ours (A2C) > SAVN |"))
            .expect("the ordering's row");
        // Seed 1 is paired (+4 points, beyond the noise); seeds 2 and 3 have no partner.
        assert!(line.contains("| seed 1: +4.00 ["), "{line}");
        assert!(
            line.ends_with("] (0 outside) |") && !line.contains("seed 2"),
            "{line}"
        );
    }
}
