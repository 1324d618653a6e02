//! One episode played step by step, for the page's live view: by a trained policy, the Random
//! or Oracle agent, or a person. Each step reports what the page draws (action distribution,
//! attention maps, β, pose, outcome). A policy samples its actions exactly as
//! [`run_policy_episodes`](crate::rollout::run_policy_episodes) does, from the stream
//! `episode_seed(seed, index)`, so a fixed episode replays the evaluator's trajectory.

use crate::adapt::adapted_parameters;
use crate::agents::{Agent, OracleAgent, RandomAgent};
use crate::detect::view_detections;
use crate::env::{Env, EnvConfig};
use crate::episodes::Episode;
use crate::model::{Policy, Recurrent};
use crate::observe::OBS_SIZE;
use crate::render::Frame;
use crate::rng::Rng;
use crate::rollout::{
    adapted_step, autodiff_of, begin_adapted_step, sample_action, take_inner_steps, to_vec,
    word_batch, Adapting, FeatureCache,
};
use crate::rules::{spl, Action, Pose};
use crate::tape::WeightCopies;
use crate::words::WordVectors;
use crate::world::World;
use burn::tensor::activation::softmax;
use serde::Serialize;
use std::sync::Arc;

/// Who chooses the actions of a live episode.
pub enum Driver {
    /// A trained policy (named by the caller, who owns it) with its recurrent state.
    Policy {
        name: String,
        recurrent: Box<Recurrent>,
    },
    Random(RandomAgent),
    Oracle(OracleAgent),
    /// Actions come from the caller (keyboard).
    Human,
}

impl Driver {
    pub fn name(&self) -> &str {
        match self {
            Driver::Policy { name, .. } => name,
            Driver::Random(_) => "random",
            Driver::Oracle(_) => "oracle",
            Driver::Human => "human",
        }
    }
}

/// The attention of one step (SPEC §4, eqs. 2–9): 49 cells each, row-major from the top-left
/// of the view, and β.
#[derive(Clone, Debug, Serialize)]
pub struct MapsView {
    pub p: Vec<f32>,
    pub p_g: Vec<f32>,
    pub p_a: Vec<f32>,
    pub p_m: Vec<f32>,
    pub beta: Vec<f32>,
}

/// What one step did and where the episode stands.
#[derive(Clone, Debug, Serialize)]
pub struct StepView {
    /// Actions taken so far (P when done).
    pub step: u32,
    pub action: &'static str,
    /// Whether the action did what it says (a blocked MoveAhead fails).
    pub action_ok: bool,
    /// The policy's action distribution in SAVN's order, when a policy chose.
    pub probs: Option<Vec<f32>>,
    /// The attention of the step, for policies that have one (not the baseline).
    pub maps: Option<MapsView>,
    /// The same step's attention with θ_0 on the same recurrent state, once an adaptive policy
    /// has taken an inner step (`maps` is θ_k's).
    pub maps_theta0: Option<MapsView>,
    pub pose: Pose,
    pub target_visible: bool,
    pub done: bool,
    pub success: bool,
    /// Optimal length L ("L" in the JSON, as in the episode list and `eval --trace`).
    #[serde(rename = "L")]
    pub optimal: u32,
    pub spl: f64,
    pub cap: u32,
    /// The optimal actions left from this pose, Done included (`rules::optimal_length` of the
    /// BFS distance): L before the first step, 1 where Done would succeed; absent once the run
    /// has ended or where no view of the target is reachable.
    pub remaining: Option<u32>,
    /// An adaptive policy's test-time adaptation after this step (absent otherwise).
    pub adaptation: Option<AdaptView>,
    /// A policy met this view for the first time: the step rendered and encoded it (a view
    /// seen before comes from the feature cache), so the page can time the two apart.
    pub encoded: bool,
    /// A detector-setting policy's detections in the view after the step (what its next step
    /// reads), for the page to draw; absent for other drivers.
    pub detections: Option<Vec<BoxView>>,
}

/// One detection as the page draws it.
#[derive(Clone, Debug, Serialize)]
pub struct BoxView {
    pub class: &'static str,
    /// x1, y1, x2, y2 as fractions of the view's side, row 0 at the top.
    pub bbox: [f32; 4],
    pub confidence: f32,
    /// The episode's target.
    pub target: bool,
}

/// An adaptive policy's state after a step (docs/ADAPTIVE.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct AdaptView {
    /// An inner step followed this step (its window of 6 steps was complete).
    pub inner_step: bool,
    /// Inner steps taken so far (at most 4).
    pub inner_steps: usize,
    /// L_φ of the last inner step's window.
    pub learned_loss: Option<f32>,
    /// ‖θ_k − θ_0‖ over the adapted parameters.
    pub adapted_norm: f32,
}

pub struct LiveRun {
    world: Arc<World>,
    episode: Episode,
    env: Env,
    driver: Driver,
    rng: Rng,
    done: bool,
    success: bool,
    /// An adaptive policy's adaptation of this episode.
    adapting: Option<Adapting>,
    /// ‖θ_k − θ_0‖, computed when an inner step changes θ_k: through the low-rank parts' Gram
    /// matrices it costs more than the policy's step, so not on every step.
    adapted_norm: f32,
    /// Every state's BFS distance to a view of the target, for `StepView::remaining`.
    distances: Vec<u32>,
}

impl LiveRun {
    /// Starts `episode` on `world`; `seed` is the episode's action stream
    /// (`episode_seed(base, index)` for a fixed episode).
    pub fn new(
        world: Arc<World>,
        episode: Episode,
        mut driver: Driver,
        seed: u64,
    ) -> Result<LiveRun, String> {
        let mut env = Env::new(
            world.clone(),
            EnvConfig {
                frame_size: 0,
                training: false,
            },
        );
        env.reset(&episode)?;
        match &mut driver {
            Driver::Random(a) => a.begin(&world, &episode, seed),
            Driver::Oracle(a) => a.begin(&world, &episode, seed),
            _ => {}
        }
        let distances = world.distances_to(episode.target);
        Ok(LiveRun {
            distances,
            world,
            episode,
            env,
            driver,
            rng: Rng::new(seed),
            done: false,
            success: false,
            adapting: None,
            adapted_norm: 0.0,
        })
    }

    pub fn world(&self) -> &Arc<World> {
        &self.world
    }
    pub fn episode(&self) -> &Episode {
        &self.episode
    }
    pub fn driver(&self) -> &Driver {
        &self.driver
    }
    pub fn pose(&self) -> Pose {
        self.env.pose()
    }
    pub fn path(&self) -> &[Pose] {
        &self.env.path
    }
    pub fn done(&self) -> bool {
        self.done
    }

    /// Whether the run may still take an inner step: it has not ended, and it has taken fewer
    /// than `steps` (the policy's adaptation setting; a run that has not stepped has taken none).
    pub fn may_adapt(&self, steps: usize) -> bool {
        !self.done
            && self
                .adapting
                .as_ref()
                .is_none_or(|a| a.delta.inner_steps < steps)
    }

    /// The episode's state before any step (or now), with no action.
    pub fn view(&self) -> StepView {
        self.view_of(None, true, None, None, None)
    }

    fn view_of(
        &self,
        action: Option<Action>,
        action_ok: bool,
        probs: Option<Vec<f32>>,
        maps: Option<(MapsView, Option<MapsView>)>,
        adaptation: Option<AdaptView>,
    ) -> StepView {
        let (maps, maps_theta0) = maps.unzip();
        let taken = self.env.steps();
        StepView {
            step: taken,
            action: action.map(|a| a.name()).unwrap_or(""),
            action_ok,
            probs,
            maps,
            maps_theta0: maps_theta0.flatten(),
            pose: self.env.pose(),
            target_visible: self.env.target_visible(),
            done: self.done,
            success: self.success,
            optimal: self.episode.optimal,
            spl: if self.done {
                spl(self.success, self.episode.optimal, taken)
            } else {
                0.0
            },
            cap: self.env.cap(),
            remaining: self
                .world
                .state(self.env.pose())
                .map(|s| self.distances[s as usize])
                .filter(|&d| !self.done && d != u32::MAX)
                .map(crate::rules::optimal_length),
            adaptation,
            encoded: false,
            detections: None,
        }
    }

    /// One step. A policy run needs its policy, the weight copies its inner steps' tapes read
    /// (kept with the policy by its owner, so that they are always this policy's) and the
    /// encoder's feature cache (`model`); a human run needs `given`. An agent run refuses a
    /// given action, and a finished run any step.
    pub fn step(
        &mut self,
        mut model: Option<(&Policy, &mut WeightCopies, &mut FeatureCache)>,
        words: &WordVectors,
        given: Option<Action>,
    ) -> Result<StepView, String> {
        if self.done {
            return Err("the episode has ended; start another".into());
        }
        let obs_unused = crate::env::Observation {
            rgb: Vec::new(),
            frame_size: 0,
            target: self.episode.target,
        };
        let mut encoded = false;
        let detector = model.as_ref().and_then(|(p, _, _)| p.config.detector);
        let (action, probs, maps) = match (&mut self.driver, given) {
            (Driver::Human, Some(a)) => (a, None, None),
            (Driver::Human, None) => return Err("a human run needs an action".into()),
            (d, Some(_)) => {
                return Err(format!(
                    "the {} agent chooses its own actions; start a human run to play",
                    d.name()
                ))
            }
            (Driver::Random(a), None) => (a.act(&self.world, &self.env, &obs_unused), None, None),
            (Driver::Oracle(a), None) => (a.act(&self.world, &self.env, &obs_unused), None, None),
            (Driver::Policy { recurrent, name }, None) => {
                let (policy, _, cache) = model
                    .as_mut()
                    .ok_or_else(|| format!("no weights loaded for '{name}'"))?;
                let policy: &Policy = policy;
                let device = recurrent.h.device();
                let state = self
                    .world
                    .state(self.env.pose())
                    .ok_or("the agent left the grid")?;
                let cached = cache.computed;
                let feats = cache.percept(
                    &[(&self.world, state)],
                    &[self.episode.target],
                    policy.config.detector,
                    &device,
                );
                encoded = cache.computed > cached;
                let word = word_batch(words, &[self.episode.target], &device);
                // The baseline has no attention: its uniform placeholder maps are not shown.
                let attends = policy.config.kind.has_spatial_attention();
                let (out, maps_theta0) = match policy.adaptation() {
                    Some((adaptation, _)) => {
                        let adapting = self.adapting.get_or_insert_with(Adapting::default);
                        // Once θ_k differs from θ_0, θ_0's attention on the same state too.
                        let theta0 = (attends && adapting.delta.inner_steps > 0).then(|| {
                            maps_view(&policy.attention_maps(
                                feats.clone(),
                                word.clone(),
                                recurrent,
                            ))
                        });
                        let taken = self.env.steps() as usize;
                        begin_adapted_step(
                            &mut [(&mut *adapting, taken)],
                            &[state],
                            recurrent,
                            &[words.vector(self.episode.target)],
                            adaptation,
                        );
                        let out =
                            adapted_step(policy, feats, word, recurrent, &[&*adapting], &device);
                        (out, theta0)
                    }
                    None => (policy.step(feats, word, recurrent, None), None),
                };
                let probs = to_vec(softmax(out.logits, 1));
                let a = Action::ALL[sample_action(&probs, &mut self.rng)];
                let maps = attends.then(|| maps_view(&out.maps));
                **recurrent = out.state;
                (a, Some(probs), maps.map(|m| (m, maps_theta0)))
            }
        };
        let step = self.env.step(action)?;
        if step.terminated || step.truncated {
            self.done = true;
            self.success = step.info.success;
        }
        // An adaptive policy's inner step, when its window is complete and the episode goes on.
        let mut adaptation = None;
        if let (Some(adapting), Some((policy, copies, cache))) = (self.adapting.as_mut(), model) {
            let (setting, loss) = policy.adaptation().expect("only adaptive runs adapt");
            let inner_step = !self.done && adapting.due(setting);
            if inner_step {
                let device = policy.critic.bias.val().device();
                take_inner_steps(
                    policy,
                    loss,
                    setting,
                    &adapted_parameters(policy),
                    cache,
                    vec![(&self.world, &mut *adapting)],
                    &autodiff_of(&device),
                    copies,
                );
                self.adapted_norm = adapting.delta.norm();
            }
            adaptation = Some(AdaptView {
                inner_step,
                inner_steps: adapting.delta.inner_steps,
                learned_loss: adapting.last_loss,
                adapted_norm: self.adapted_norm,
            });
        }
        let view = self.view_of(Some(action), step.info.action_ok, probs, maps, adaptation);
        let detections = detector.map(|d| {
            let mut frame = Frame::default();
            let side = OBS_SIZE as f32;
            view_detections(&self.world.scene, self.env.pose(), d, &mut frame)
                .into_iter()
                .map(|det| BoxView {
                    class: det.class.name(),
                    bbox: det.bbox.map(|v| v / side),
                    confidence: det.confidence,
                    target: det.class == self.episode.target,
                })
                .collect()
        });
        Ok(StepView {
            encoded,
            detections,
            ..view
        })
    }
}

/// A step's attention maps as the page reads them.
fn maps_view(m: &crate::model::AttentionMaps) -> MapsView {
    MapsView {
        p: to_vec(m.p.clone()),
        p_g: to_vec(m.p_g.clone()),
        p_a: to_vec(m.p_a.clone()),
        p_m: to_vec(m.p_m.clone()),
        beta: to_vec(m.beta.clone()),
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::agents::episode_seed;
    use crate::artifacts::{load_encoder, load_policy};
    use crate::episodes::fixed_set;
    use crate::model::CELLS;
    use crate::rollout::run_policy_episodes;
    use crate::scene::{SceneId, Split};
    use crate::testutil::shipped;
    use burn::prelude::*;
    use std::collections::HashMap;

    /// Every `step`-th fixed test episode, its worlds, and a feature cache of the shipped encoder.
    fn test_episodes(
        step: usize,
        device: &Device,
    ) -> (Vec<Episode>, HashMap<SceneId, Arc<World>>, FeatureCache) {
        let (em, eb) = shipped("encoder");
        let set = fixed_set(Split::Test).unwrap();
        let episodes: Vec<Episode> = set.episodes.iter().step_by(step).cloned().collect();
        let worlds = episodes
            .iter()
            .map(|e| (e.scene, Arc::new(World::generate(e.scene))))
            .collect();
        let cache = FeatureCache::new(load_encoder(&em, &eb, device).unwrap(), device.clone());
        (episodes, worlds, cache)
    }

    /// A live run of `ep` by the policy, with the action stream of evaluator episode `k`.
    fn policy_run(world: &Arc<World>, ep: &Episode, k: usize, device: &Device) -> LiveRun {
        let driver = Driver::Policy {
            name: "ours".into(),
            recurrent: Box::new(Recurrent::zeros(1, device)),
        };
        LiveRun::new(world.clone(), ep.clone(), driver, episode_seed(0, k)).unwrap()
    }

    /// Fixed episode `k` played live by `policy` (batch 1, step by step), checked to take the
    /// batched evaluator's actions (`batched`); each step's view.
    #[allow(clippy::too_many_arguments)]
    fn replay_live(
        policy: &Policy,
        ep: &Episode,
        k: usize,
        worlds: &HashMap<SceneId, Arc<World>>,
        cache: &mut FeatureCache,
        words: &WordVectors,
        device: &Device,
        batched: &[(crate::metrics::Outcome, Vec<Action>)],
    ) -> Vec<StepView> {
        let mut run = policy_run(&worlds[&ep.scene], ep, k, device);
        let mut views = Vec::new();
        let mut copies = WeightCopies::default();
        while !run.done() {
            let model = Some((policy, &mut copies, &mut *cache));
            views.push(run.step(model, words, None).unwrap());
        }
        let live: Vec<&str> = views.iter().map(|v| v.action).collect();
        let names: Vec<&str> = batched[k].1.iter().map(|a| a.name()).collect();
        assert_eq!(live, names, "episode {k} ({})", ep.scene);
        views
    }

    /// Evaluation is deterministic: the shipped adaptive policy, adapting, twice over the same
    /// episodes (each time with a fresh feature cache) takes the same actions, bit for bit in
    /// its outcomes.
    #[test]
    fn evaluation_is_deterministic() {
        let device = Device::flex();
        let words = WordVectors::builtin();
        let (pm, pb) = shipped("ours-adaptive");
        let policy = load_policy(&pm, &pb, None, words.id(), &device).unwrap();
        let (episodes, worlds, _) = test_episodes(40, &device);
        let (em, eb) = shipped("encoder");
        let evaluate = || {
            let encoder = load_encoder(&em, &eb, &device).unwrap();
            let mut cache = FeatureCache::new(encoder, device.clone());
            run_policy_episodes(
                &policy,
                true,
                &mut cache,
                &words,
                &worlds,
                &episodes,
                0,
                0,
                25,
                &device,
                |_| {},
            )
        };
        let (a, b) = (evaluate(), evaluate());
        assert_eq!(a.len(), episodes.len());
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x.1, y.1, "episode {k}'s actions differ");
            assert_eq!(
                (x.0.taken, x.0.success),
                (y.0.taken, y.0.success),
                "episode {k}'s outcome differs"
            );
        }
    }

    /// The live stepper (batch 1) replays the batched evaluator's actions on fixed test episodes.
    #[test]
    fn live_policy_replays_the_evaluator() {
        let device = Device::flex();
        let words = WordVectors::builtin();
        let (pm, pb) = shipped("ours");
        let policy = load_policy(&pm, &pb, None, words.id(), &device).unwrap();
        // Every 10th test episode: 100 episodes over all 20 test scenes.
        let (episodes, worlds, mut cache) = test_episodes(10, &device);
        // With a fresh cache, a step encodes its view exactly when the run has not been there.
        let mut run = policy_run(&worlds[&episodes[0].scene], &episodes[0], 0, &device);
        let mut seen = std::collections::HashSet::new();
        while !run.done() {
            let new_view = seen.insert(run.pose());
            let v = run
                .step(
                    Some((&policy, &mut WeightCopies::default(), &mut cache)),
                    &words,
                    None,
                )
                .unwrap();
            assert_eq!(v.encoded, new_view, "step {}", v.step);
        }
        assert!(seen.len() > 1);
        // Lockstep batches of 25 (the evaluator's way), then each episode alone, live.
        let batched = run_policy_episodes(
            &policy,
            true,
            &mut cache,
            &words,
            &worlds,
            &episodes,
            0,
            0,
            25,
            &device,
            |_| {},
        );
        let mut steps = 0;
        for (k, ep) in episodes.iter().enumerate() {
            let views = replay_live(
                &policy, ep, k, &worlds, &mut cache, &words, &device, &batched,
            );
            steps += views.len();
            for v in views {
                assert!(
                    !v.encoded,
                    "the evaluator has encoded every view of its episodes"
                );
                assert!(v.detections.is_none(), "ours reads no detections");
                let maps = v.maps.expect("a policy step has maps");
                for m in [&maps.p, &maps.p_g, &maps.p_a, &maps.p_m] {
                    let total: f32 = m.iter().sum();
                    assert!(
                        m.len() == CELLS && (total - 1.0).abs() < 1e-4,
                        "sums to {total}"
                    );
                }
            }
        }
        assert!(steps > 100, "only {steps} steps compared");
    }

    /// A detector-setting policy (an untrained ours on ORG) plays live exactly as the batched
    /// evaluator does, and each step shows the detections of the view its next step reads, the
    /// target's marked.
    #[test]
    fn a_detector_policy_replays_the_evaluator_and_shows_its_detections() {
        use crate::detect::Detector;
        use crate::encoder::FEATURE_DIM;
        use crate::model::{ModelConfig, ModelKind};
        let device = Device::flex();
        let words = WordVectors::builtin();
        let config = ModelConfig::new(ModelKind::OursOrg, FEATURE_DIM, words.dim());
        let policy = Policy::new(config, 5, &device);
        let (episodes, worlds, mut cache) = test_episodes(200, &device);
        let batched = run_policy_episodes(
            &policy,
            true,
            &mut cache,
            &words,
            &worlds,
            &episodes,
            0,
            0,
            5,
            &device,
            |_| {},
        );
        let (mut shown, mut targets) = (0, 0);
        let mut frame = Frame::default();
        for (k, ep) in episodes.iter().enumerate() {
            let views = replay_live(
                &policy, ep, k, &worlds, &mut cache, &words, &device, &batched,
            );
            for v in views {
                let boxes = v
                    .detections
                    .expect("a detector policy's step has detections");
                let scene = &worlds[&ep.scene].scene;
                let want = view_detections(scene, v.pose, Detector::Degraded, &mut frame);
                assert_eq!(boxes.len(), want.len());
                for (b, d) in boxes.iter().zip(&want) {
                    assert_eq!(b.class, d.class.name());
                    assert_eq!(b.target, d.class == ep.target);
                    assert!(b.bbox.iter().all(|x| (0.0..=1.0).contains(x)), "{b:?}");
                    targets += b.target as usize;
                }
                shown += boxes.len();
            }
        }
        assert!(
            shown > 0 && targets > 0,
            "{shown} boxes, {targets} of targets"
        );
    }

    /// An adaptive policy adapts each episode as it plays, live (batch 1) exactly as in the
    /// batched evaluator: the same actions, an inner step after steps 6, 12, 18 and 24 of an
    /// episode still running, and trajectories that differ from θ_0's.
    #[test]
    fn live_adaptive_policy_replays_the_adapting_evaluator() {
        use crate::model::Adaptation;
        let device = Device::flex();
        let words = WordVectors::builtin();
        let (pm, pb) = shipped("ours");
        // The shipped θ_0 with a fresh learned loss and a large α, so adapting shows.
        let adaptation = Adaptation {
            alpha: 0.5,
            ..Adaptation::for_kind(crate::model::ModelKind::Ours)
        };
        let policy = load_policy(&pm, &pb, None, words.id(), &device)
            .unwrap()
            .with_adaptation(adaptation, 3);
        let (episodes, worlds, mut cache) = test_episodes(50, &device);
        let run = |adapt: bool, cache: &mut FeatureCache| {
            run_policy_episodes(
                &policy,
                adapt,
                cache,
                &words,
                &worlds,
                &episodes,
                0,
                0,
                7,
                &device,
                |_| {},
            )
        };
        let batched = run(true, &mut cache);
        let fixed = run(false, &mut cache);
        let differ = batched
            .iter()
            .zip(&fixed)
            .filter(|(a, b)| a.1 != b.1)
            .count();
        assert!(differ > 0, "adaptation changed no trajectory");
        let mut inner_steps = 0;
        let mut theta0_differs = false;
        for (k, ep) in episodes.iter().enumerate() {
            let views = replay_live(
                &policy, ep, k, &worlds, &mut cache, &words, &device, &batched,
            );
            for v in views {
                let a = v
                    .adaptation
                    .expect("an adaptive policy reports its adaptation");
                let due = v.step.is_multiple_of(6) && v.step <= 24 && !v.done;
                assert_eq!(a.inner_step, due, "episode {k} step {}", v.step);
                inner_steps += a.inner_step as usize;
                // Inner steps after steps 6, 12, … before this one (or at it, if it went on).
                let t = v.step as usize;
                let expected = if v.done { (t - 1) / 6 } else { t / 6 }.min(4);
                assert_eq!(a.inner_steps, expected, "episode {k} step {t}");
                assert_eq!(a.adapted_norm > 0.0, a.inner_steps > 0);
                // θ_0's attention comes once an inner step came before this step.
                let before = a.inner_steps - a.inner_step as usize;
                assert_eq!(v.maps_theta0.is_some(), before > 0, "episode {k} step {t}");
                if let (Some(m0), Some(mk)) = (&v.maps_theta0, &v.maps) {
                    let sum: f32 = m0.p.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-4, "θ_0's attention sums to {sum}");
                    theta0_differs |= m0.p.iter().zip(&mk.p).any(|(x, y)| (x - y).abs() > 1e-6);
                }
            }
        }
        assert!(inner_steps > 0, "no episode lasted 6 steps");
        assert!(theta0_differs, "θ_k's attention never differed from θ_0's");
    }

    #[test]
    fn runs_refuse_wrong_inputs() {
        let set = fixed_set(Split::Test).unwrap();
        let ep = set.episodes[0].clone();
        let world = Arc::new(World::generate(ep.scene));
        let device = Device::flex();
        let words = WordVectors::builtin();
        let mut human = LiveRun::new(world.clone(), ep.clone(), Driver::Human, 0).unwrap();
        assert!(human
            .step(None, &words, None)
            .unwrap_err()
            .contains("needs an action"));
        let mut random = LiveRun::new(
            world.clone(),
            ep.clone(),
            Driver::Random(RandomAgent::new()),
            0,
        )
        .unwrap();
        assert!(random
            .step(None, &words, Some(Action::MoveAhead))
            .unwrap_err()
            .contains("chooses its own actions"));
        let mut policy = LiveRun::new(
            world.clone(),
            ep.clone(),
            Driver::Policy {
                name: "ours".into(),
                recurrent: Box::new(Recurrent::zeros(1, &device)),
            },
            0,
        )
        .unwrap();
        assert!(policy
            .step(None, &words, None)
            .unwrap_err()
            .contains("no weights"));
        let v = human.step(None, &words, Some(Action::Done)).unwrap();
        assert!(v.done && v.step == 1);
        assert!(human
            .step(None, &words, Some(Action::Done))
            .unwrap_err()
            .contains("ended"));
        // The Oracle's live run is optimal, and each of its actions takes one off the optimal
        // actions left: L before the first, 1 before its Done, none once it has ended.
        let mut oracle =
            LiveRun::new(world, ep.clone(), Driver::Oracle(OracleAgent::default()), 0).unwrap();
        let mut last = oracle.view();
        let mut left = vec![last.remaining];
        while !oracle.done() {
            last = oracle.step(None, &words, None).unwrap();
            left.push(last.remaining);
        }
        assert!(last.success && last.step == ep.optimal && (last.spl - 1.0).abs() < 1e-12);
        let want: Vec<Option<u32>> = (1..=ep.optimal).rev().map(Some).chain([None]).collect();
        assert_eq!(left, want);
    }
}
