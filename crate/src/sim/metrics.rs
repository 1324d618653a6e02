//! The paper's metrics (SPEC §3): Success, SPL, and both over episodes with L ≥ 5, overall and
//! per room type, in percent with episode counts; Markdown and JSON output.

use crate::catalog::RoomType;
use crate::rng::Rng;
use crate::rules::{spl, Action};
use crate::scene::SceneId;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The long-episode threshold of the paper's second pair of columns.
pub const LONG_EPISODE_L: u32 = 5;

/// What one evaluated episode came to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Outcome {
    pub scene: SceneId,
    pub optimal: u32,
    pub taken: u32,
    pub success: bool,
}

/// Percentages over a group of episodes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub episodes: usize,
    pub success: f64,
    pub spl: f64,
    pub success_l5: f64,
    pub spl_l5: f64,
    pub episodes_l5: usize,
}

impl Summary {
    pub fn of(outcomes: &[&Outcome]) -> Summary {
        let scores: Vec<EpisodeScore> = outcomes
            .iter()
            .map(|o| EpisodeScore {
                optimal: o.optimal,
                taken: o.taken,
                success: o.success,
            })
            .collect();
        let [spl, success, spl_l5, success_l5] = EpisodeScore::columns(&scores);
        Summary {
            episodes: outcomes.len(),
            success,
            spl,
            success_l5,
            spl_l5,
            episodes_l5: scores
                .iter()
                .filter(|e| e.optimal >= LONG_EPISODE_L)
                .count(),
        }
    }
}

/// The evaluator's table: overall and per room type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub agent: String,
    pub split: String,
    pub episodes: usize,
    pub overall: Summary,
    pub by_room: BTreeMap<String, Summary>,
    /// Every episode in order, as `L:taken:success` (success 1 or 0) joined by spaces: what a
    /// bootstrap over the episodes resamples. Reports written before it existed have none.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub episode_outcomes: String,
    /// In the detector setting: the share (%) of the views along the agents' paths in which the
    /// detector reports the episode's target (`detect::target_detected_along`); absent
    /// elsewhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_detected: Option<f64>,
}

/// One episode as a report keeps it: enough for Success, SPL and the L ≥ 5 columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EpisodeScore {
    pub optimal: u32,
    pub taken: u32,
    pub success: bool,
}

impl EpisodeScore {
    /// The paper's four columns (SPL, Success, SPL L≥5, Success L≥5) over these episodes.
    pub fn columns(episodes: &[EpisodeScore]) -> [f64; 4] {
        let (mut n, mut nl) = (0.0, 0.0);
        let mut sums = [0.0; 4];
        for e in episodes {
            let p = spl(e.success, e.optimal, e.taken);
            let s = e.success as u8 as f64;
            n += 1.0;
            sums[0] += p;
            sums[1] += s;
            if e.optimal >= LONG_EPISODE_L {
                nl += 1.0;
                sums[2] += p;
                sums[3] += s;
            }
        }
        let pct = |sum: f64, count: f64| {
            if count > 0.0 {
                100.0 * sum / count
            } else {
                0.0
            }
        };
        [
            pct(sums[0], n),
            pct(sums[1], n),
            pct(sums[2], nl),
            pct(sums[3], nl),
        ]
    }
}

impl Report {
    pub fn new(agent: &str, split: &str, outcomes: &[Outcome]) -> Report {
        let all: Vec<&Outcome> = outcomes.iter().collect();
        let mut by_room = BTreeMap::new();
        for room in RoomType::ALL {
            let of: Vec<&Outcome> = outcomes.iter().filter(|o| o.scene.room == room).collect();
            by_room.insert(room.name().to_string(), Summary::of(&of));
        }
        Report {
            agent: agent.into(),
            split: split.into(),
            episodes: outcomes.len(),
            overall: Summary::of(&all),
            by_room,
            episode_outcomes: outcomes
                .iter()
                .map(|o| format!("{}:{}:{}", o.optimal, o.taken, o.success as u8))
                .collect::<Vec<_>>()
                .join(" "),
            target_detected: None,
        }
    }

    /// The episodes of `episode_outcomes`; empty for a report written before it existed, an
    /// error naming the entry for a malformed one.
    pub fn episode_scores(&self) -> Result<Vec<EpisodeScore>, String> {
        self.episode_outcomes
            .split_whitespace()
            .enumerate()
            .map(|(i, entry)| {
                let bad = || {
                    format!(
                        "report '{}': episode {i} is '{entry}', not L:taken:success",
                        self.agent
                    )
                };
                let mut parts = entry.split(':');
                let mut number = || {
                    parts
                        .next()
                        .and_then(|v| v.parse::<u32>().ok())
                        .ok_or_else(bad)
                };
                let (optimal, taken, success) = (number()?, number()?, number()?);
                if parts.next().is_some() || success > 1 {
                    return Err(bad());
                }
                Ok(EpisodeScore {
                    optimal,
                    taken,
                    success: success == 1,
                })
            })
            .collect()
    }

    /// The paper's columns, overall first then per room type.
    pub fn to_markdown(&self) -> String {
        let mut out = format!(
            "### {} on {} ({} episodes)\n\n",
            self.agent, self.split, self.episodes
        );
        out.push_str("| scope | episodes | SPL | Success | SPL L≥5 | Success L≥5 | episodes L≥5 |\n|---|---:|---:|---:|---:|---:|---:|\n");
        let row = |name: &str, s: &Summary| {
            format!(
                "| {name} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} |\n",
                s.episodes, s.spl, s.success, s.spl_l5, s.success_l5, s.episodes_l5
            )
        };
        out.push_str(&row("**overall**", &self.overall));
        for room in RoomType::ALL {
            if let Some(s) = self.by_room.get(room.name()) {
                out.push_str(&row(room.title(), s));
            }
        }
        if let Some(share) = self.target_detected {
            out.push_str(&format!(
                "\nThe detector reports the target in {share:.2}% of the views along the paths.\n"
            ));
        }
        out
    }
}

/// How the failed episodes of an evaluation ended: with a Done issued while the target was not
/// in view within 1 m (a wrong Done), or cut by the step cap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FailureModes {
    pub failed: usize,
    pub wrong_done: usize,
    pub capped: usize,
}

impl FailureModes {
    /// From each episode's outcome and actions (the last action of an episode that ended by
    /// Done is Done; every other ended at the cap).
    pub fn of(results: &[(Outcome, Vec<Action>)]) -> FailureModes {
        let mut f = FailureModes::default();
        for (outcome, actions) in results.iter().filter(|(o, _)| !o.success) {
            debug_assert_eq!(actions.len() as u32, outcome.taken);
            f.failed += 1;
            if actions.last() == Some(&Action::Done) {
                f.wrong_done += 1;
            } else {
                f.capped += 1;
            }
        }
        f
    }

    /// One line for the evaluator's output.
    pub fn to_line(&self) -> String {
        let share = |n: usize| 100.0 * n as f64 / self.failed.max(1) as f64;
        format!(
            "failed episodes: {}, of which {} ({:.1}%) ended with a wrong Done and {} ({:.1}%) at the step cap\n",
            self.failed,
            self.wrong_done,
            share(self.wrong_done),
            self.capped,
            share(self.capped)
        )
    }
}

/// A 95% interval `[lo, hi]` in percent.
pub type Interval = [f64; 2];

/// How many resamples a bootstrap interval draws, and the fixed stream it draws them from (so a
/// table is the same at every run).
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
const BOOTSTRAP_SEED: u64 = 0x5eed_b007;

/// The 95% percentile-bootstrap intervals of the paper's four columns (SPL, Success, SPL L≥5,
/// Success L≥5) of one run: its episodes resampled with replacement `BOOTSTRAP_RESAMPLES` times;
/// `None` without episodes.
pub fn bootstrap_intervals_95(episodes: &[EpisodeScore]) -> Option<[Interval; 4]> {
    if episodes.is_empty() {
        return None;
    }
    let mut sample = episodes.to_vec();
    Some(percentile_bootstrap_95(episodes.len(), |picks| {
        for (slot, &i) in sample.iter_mut().zip(picks) {
            *slot = episodes[i];
        }
        EpisodeScore::columns(&sample)
    }))
}

/// The 95% paired-bootstrap intervals of the difference `b − a` in the paper's four columns,
/// for two evaluations of the same episodes in the same order: each resample draws the episodes
/// once and scores both runs on them, so how hard an episode is, which both runs share, cancels
/// out of the difference. Two runs' own intervals can overlap while this one excludes 0. An
/// error when the runs are not of the same episodes (their counts, or an episode's L, differ),
/// or have none.
pub fn paired_difference_intervals_95(
    a: &[EpisodeScore],
    b: &[EpisodeScore],
) -> Result<[Interval; 4], String> {
    if a.len() != b.len() {
        return Err(format!(
            "the runs hold {} and {} episodes: a paired difference needs the same episodes",
            a.len(),
            b.len()
        ));
    }
    if a.is_empty() {
        return Err("the runs hold no episodes".into());
    }
    if let Some(i) = (0..a.len()).find(|&i| a[i].optimal != b[i].optimal) {
        return Err(format!(
            "episode {i} has L = {} in one run and {} in the other: not the same episodes",
            a[i].optimal, b[i].optimal
        ));
    }
    let (mut sample_a, mut sample_b) = (a.to_vec(), b.to_vec());
    Ok(percentile_bootstrap_95(a.len(), |picks| {
        for (k, &i) in picks.iter().enumerate() {
            sample_a[k] = a[i];
            sample_b[k] = b[i];
        }
        let (ca, cb) = (
            EpisodeScore::columns(&sample_a),
            EpisodeScore::columns(&sample_b),
        );
        std::array::from_fn(|k| cb[k] - ca[k])
    }))
}

/// Whether a difference's interval leaves 0 out: the difference is beyond the noise.
pub fn leaves_zero_out([lo, hi]: Interval) -> bool {
    lo > 0.0 || hi < 0.0
}

/// The 2.5% and 97.5% percentiles of four statistics over `BOOTSTRAP_RESAMPLES` resamples of
/// `n` items, each resample the items' indices drawn with replacement from the fixed stream.
fn percentile_bootstrap_95(
    n: usize,
    mut statistic: impl FnMut(&[usize]) -> [f64; 4],
) -> [Interval; 4] {
    let mut rng = Rng::new(BOOTSTRAP_SEED);
    let mut draws: [Vec<f64>; 4] = Default::default();
    let mut picks = vec![0; n];
    for _ in 0..BOOTSTRAP_RESAMPLES {
        for pick in picks.iter_mut() {
            *pick = rng.below(n);
        }
        for (k, v) in statistic(&picks).into_iter().enumerate() {
            draws[k].push(v);
        }
    }
    draws.map(|mut v| {
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        [at(0.025), at(0.975)]
    })
}

/// Student's t at 97.5% for 1–30 degrees of freedom (beyond, the normal's 1.96 is within 2%).
const T_975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// The 95% Student-t interval of the mean of several seeds' values (percent), clipped to
/// [0, 100]; `None` for fewer than two.
pub fn seed_interval_95(values: &[f64]) -> Option<Interval> {
    let n = values.len();
    if n < 2 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = T_975.get(n - 2).copied().unwrap_or(1.96);
    let half = t * (var / n as f64).sqrt();
    Some([(mean - half).max(0.0), (mean + half).min(100.0)])
}

/// Area under the ROC curve of scored examples `(score, is_positive)`: the chance that a random
/// positive scores above a random negative (ties count ½). `None` without both kinds.
pub fn roc_auc(scored: &mut [(f32, bool)]) -> Option<f64> {
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (pos, neg) = scored.iter().fold((0.0f64, 0.0f64), |(p, n), &(_, y)| {
        if y {
            (p + 1.0, n)
        } else {
            (p, n + 1.0)
        }
    });
    if pos == 0.0 || neg == 0.0 {
        return None;
    }
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < scored.len() {
        let mut j = i;
        while j < scored.len() && scored[j].0 == scored[i].0 {
            j += 1;
        }
        let mid_rank = (i + j + 1) as f64 / 2.0;
        rank_sum += mid_rank * scored[i..j].iter().filter(|x| x.1).count() as f64;
        i = j;
    }
    Some((rank_sum - pos * (pos + 1.0) / 2.0) / (pos * neg))
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn roc_auc_by_hand() {
        assert_eq!(roc_auc(&mut [(0.1, false), (0.9, true)]), Some(1.0));
        assert_eq!(roc_auc(&mut [(0.9, false), (0.1, true)]), Some(0.0));
        assert_eq!(roc_auc(&mut [(0.5, false), (0.5, true)]), Some(0.5));
        // Positives 0.8, 0.4; negatives 0.6, 0.2: pairs won 1 + 1 + 0 + 1 of 4.
        assert_eq!(
            roc_auc(&mut [(0.8, true), (0.4, true), (0.6, false), (0.2, false)]),
            Some(0.75)
        );
        assert_eq!(roc_auc(&mut [(0.3, true)]), None);
    }

    fn o(room: RoomType, optimal: u32, taken: u32, success: bool) -> Outcome {
        Outcome {
            scene: SceneId::new(room, 26).unwrap(),
            optimal,
            taken,
            success,
        }
    }

    #[test]
    fn summary_by_hand() {
        let v = [
            o(RoomType::Kitchen, 4, 8, true),
            o(RoomType::Kitchen, 6, 6, true),
            o(RoomType::Bedroom, 10, 3, false),
            o(RoomType::Bedroom, 2, 2, false),
        ];
        let r = Report::new("x", "test", &v);
        assert_eq!(r.overall.episodes, 4);
        assert!((r.overall.success - 50.0).abs() < 1e-9);
        assert!((r.overall.spl - 100.0 * (0.5 + 1.0) / 4.0).abs() < 1e-9);
        assert_eq!(r.overall.episodes_l5, 2);
        assert!((r.overall.success_l5 - 50.0).abs() < 1e-9);
        assert!((r.overall.spl_l5 - 50.0).abs() < 1e-9);
        assert_eq!(r.by_room["kitchen"].success, 100.0);
        assert_eq!(r.by_room["bedroom"].success, 0.0);
        assert_eq!(r.by_room["bathroom"].episodes, 0);
        let md = r.to_markdown();
        assert!(
            md.contains("| **overall** | 4 | 37.50 | 50.00 | 50.00 | 50.00 | 2 |"),
            "{md}"
        );
    }

    #[test]
    fn reports_keep_every_episode_and_read_them_back() {
        let v = [
            o(RoomType::Kitchen, 4, 8, true),
            o(RoomType::Bedroom, 10, 3, false),
        ];
        let r = Report::new("x", "test", &v);
        assert_eq!(r.episode_outcomes, "4:8:1 10:3:0");
        let scores = r.episode_scores().unwrap();
        assert_eq!(scores.len(), 2);
        let c = EpisodeScore::columns(&scores);
        assert_eq!([c[0], c[1]], [r.overall.spl, r.overall.success]);
        assert_eq!([c[2], c[3]], [r.overall.spl_l5, r.overall.success_l5]);
        // Through JSON and back, and a report from before the field loads with no episodes.
        let back: Report = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
        let mut old = serde_json::to_value(&r).unwrap();
        old.as_object_mut().unwrap().remove("episode_outcomes");
        let old: Report = serde_json::from_value(old).unwrap();
        assert_eq!(old.episode_scores().unwrap(), vec![]);
        for bad in ["4:8", "4:8:2", "4:x:1", "4:8:1:0"] {
            let r = Report {
                episode_outcomes: format!("3:3:1 {bad}"),
                ..r.clone()
            };
            let err = r.episode_scores().unwrap_err();
            assert!(err.contains(&format!("episode 1 is '{bad}'")), "{err}");
        }
    }

    /// 1000 episodes, L from 2 to 9, the 400 with i % 5 < 2 successes.
    fn forty_in_a_thousand() -> Vec<EpisodeScore> {
        (0..1000)
            .map(|i| EpisodeScore {
                optimal: 2 + (i % 8),
                taken: 10,
                success: i % 5 < 2,
            })
            .collect()
    }

    #[test]
    fn bootstrap_interval_of_a_binomial_has_its_textbook_width() {
        // 1000 episodes, 400 successes: the normal approximation's half-width is
        // 1.96·sqrt(0.4·0.6/1000) = 3.04 points; the bootstrap's must be close to it.
        let episodes = forty_in_a_thousand();
        let [_, success, _, _] = bootstrap_intervals_95(&episodes).unwrap();
        let half = (success[1] - success[0]) / 2.0;
        assert!((half - 3.04).abs() < 0.3, "half-width {half}");
        assert!(success[0] < 40.0 && 40.0 < success[1], "{success:?}");
        // The same episodes give the same interval: the stream is fixed.
        assert_eq!(bootstrap_intervals_95(&episodes).unwrap()[1], success);
        // No episodes, no interval.
        assert_eq!(bootstrap_intervals_95(&[]), None);
    }

    #[test]
    fn a_paired_difference_is_exact_for_equal_runs_and_narrower_than_the_runs_own_intervals() {
        let a = forty_in_a_thousand();
        // The same run twice: every resample's difference is 0.
        assert_eq!(
            paired_difference_intervals_95(&a, &a).unwrap(),
            [[0.0, 0.0]; 4]
        );
        // b succeeds where a did, and in 30 more episodes: +3 Success points. Each run's own
        // interval is about ±3.0 points, so the two overlap; the paired difference varies only
        // with how many of the 30 a resample draws, 1.96·sqrt(0.03·0.97/1000) = ±1.06 points.
        let mut b = a.clone();
        for e in b.iter_mut().filter(|e| !e.success).step_by(20).take(30) {
            e.success = true;
        }
        let own = |run: &[EpisodeScore]| bootstrap_intervals_95(run).unwrap()[1];
        assert!(own(&b)[0] < own(&a)[1], "{:?} {:?}", own(&a), own(&b));
        let [spl, success, _, _] = paired_difference_intervals_95(&a, &b).unwrap();
        let half = (success[1] - success[0]) / 2.0;
        assert!((half - 1.06).abs() < 0.15, "half-width {half}");
        assert!(
            0.0 < success[0] && success[0] < 3.0 && 3.0 < success[1],
            "{success:?}"
        );
        assert!(spl[0] > 0.0, "{spl:?}");
        // Swapped, the difference changes sign.
        let back = paired_difference_intervals_95(&b, &a).unwrap()[1];
        assert!((back[0] + success[1]).abs() < 1e-9 && (back[1] + success[0]).abs() < 1e-9);
        // Not the same episodes: refused with the reason.
        let err = paired_difference_intervals_95(&a, &b[..999]).unwrap_err();
        assert!(err.contains("1000 and 999 episodes"), "{err}");
        let mut other = b.clone();
        other[7].optimal += 1;
        let err = paired_difference_intervals_95(&a, &other).unwrap_err();
        assert!(
            err.contains("episode 7 has L = 9 in one run and 10"),
            "{err}"
        );
        assert!(paired_difference_intervals_95(&[], &[]).is_err());
    }

    #[test]
    fn seed_intervals_by_hand() {
        assert_eq!(seed_interval_95(&[40.0]), None);
        // Two seeds 30 and 40: mean 35, s = 7.071, t(1) = 12.706, half 12.706·7.071/√2 = 63.53.
        let [lo, hi] = seed_interval_95(&[30.0, 40.0]).unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - 98.53).abs() < 0.01, "{hi}");
        // Three seeds 30, 32, 34: mean 32, s = 2, t(2) = 4.303, half 4.303·2/√3 = 4.969.
        let [lo, hi] = seed_interval_95(&[30.0, 32.0, 34.0]).unwrap();
        assert!(
            (lo - 27.031).abs() < 0.01 && (hi - 36.969).abs() < 0.01,
            "{lo} {hi}"
        );
    }

    #[test]
    fn failure_modes_split_wrong_done_from_the_cap() {
        let outcome = |taken, success| Outcome {
            scene: SceneId::all_in(crate::scene::Split::Test)[0],
            optimal: 3,
            taken,
            success,
        };
        let done = |n: usize| {
            let mut a = vec![Action::RotateLeft; n - 1];
            a.push(Action::Done);
            a
        };
        let results = vec![
            (outcome(4, true), done(4)),
            (outcome(2, false), done(2)),
            (outcome(3, false), done(3)),
            (outcome(5, false), vec![Action::MoveAhead; 5]),
        ];
        let f = FailureModes::of(&results);
        assert_eq!(
            f,
            FailureModes {
                failed: 3,
                wrong_done: 2,
                capped: 1
            }
        );
        assert!(
            f.to_line().contains("2 (66.7%) ended with a wrong Done"),
            "{}",
            f.to_line()
        );
    }
}
