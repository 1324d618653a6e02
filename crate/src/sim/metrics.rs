//! The paper's metrics (SPEC §3): Success, SPL, and both over episodes with L ≥ 5, overall and
//! per room type, in percent with episode counts; Markdown and JSON output.

use crate::catalog::RoomType;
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
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                100.0 * v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let s: Vec<f64> = outcomes.iter().map(|o| o.success as u8 as f64).collect();
        let p: Vec<f64> = outcomes
            .iter()
            .map(|o| spl(o.success, o.optimal, o.taken))
            .collect();
        let long: Vec<usize> = (0..outcomes.len())
            .filter(|&i| outcomes[i].optimal >= LONG_EPISODE_L)
            .collect();
        let sl: Vec<f64> = long.iter().map(|&i| s[i]).collect();
        let pl: Vec<f64> = long.iter().map(|&i| p[i]).collect();
        Summary {
            episodes: outcomes.len(),
            success: mean(&s),
            spl: mean(&p),
            success_l5: mean(&sl),
            spl_l5: mean(&pl),
            episodes_l5: long.len(),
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
        }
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
