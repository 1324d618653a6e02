//! What the page can ask for, as plain Rust (so it is tested natively): load weights, list rooms,
//! scenes, targets and the fixed episodes, play live episodes by any agent or a person, draw
//! views and maps, and run the evaluator. Every input is checked and every failure is an `Err`
//! with a message; `web.rs` only translates these calls for JavaScript.

use crate::agents::{episode_seed, run_episode, OracleAgent, RandomAgent};
use crate::artifacts::{load_encoder, load_policy, Manifest};
use crate::catalog::{ObjectClass, RoomType};
use crate::episodes::{named_set, Episode, EpisodeSet};
use crate::image::Image;
use crate::live::{Driver, LiveRun, StepView};
use crate::metrics::{Outcome, Report};
use crate::model::{ModelConfig, Policy, Recurrent};
use crate::quantise::Quantisation;
use crate::render::Frame;
use crate::rng::Rng;
use crate::rollout::{run_policy_episodes, FeatureCache};
use crate::rules::{Action, Pose};
use crate::scene::{SceneId, Split};
use crate::tape::WeightCopies;
use crate::topdown::{egocentric, top_down, MapOverlay};
use crate::words::WordVectors;
use crate::world::World;
use burn::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

/// The evaluator's lockstep batch, as `eval --batch` defaults (the same batches give the same
/// numbers).
pub const EVAL_BATCH: usize = 25;
/// Largest view or map the page may ask for, in pixels per side.
pub const MAX_IMAGE_SIDE: usize = 1024;

/// A loaded policy and what its manifest says about it.
struct LoadedPolicy {
    policy: Policy,
    info: PolicyInfo,
    /// The copies of its weights that its runs' inner steps read (replaced with it).
    copies: WeightCopies,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicyInfo {
    pub name: String,
    /// The model's name, the same for its f32 and int8 weights (side by side compares two).
    pub model: String,
    pub parameters: usize,
    pub training_episodes: u64,
    pub best_val_success: Option<f64>,
    /// Whether it has spatial attention to paint (the page's default agent is one that does).
    pub attention: bool,
    /// Stored as int8: a quarter of the f32 download (the page prefers it among equals).
    pub int8: bool,
}

/// One fixed episode as the page lists it.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeInfo {
    pub index: usize,
    pub scene: String,
    pub room: &'static str,
    pub target: &'static str,
    pub start: Pose,
    #[serde(rename = "L")]
    pub optimal: u32,
}

pub struct App {
    device: Device,
    words: WordVectors,
    encoder_sha256: Option<String>,
    cache: Option<FeatureCache>,
    policies: BTreeMap<String, LoadedPolicy>,
    worlds: HashMap<SceneId, Arc<World>>,
    runs: HashMap<u32, LiveRun>,
    next_run: u32,
    frame: Frame,
}

impl Default for App {
    fn default() -> Self {
        Self::new()
    }
}

impl App {
    pub fn new() -> App {
        App {
            device: Device::flex(),
            words: WordVectors::builtin(),
            encoder_sha256: None,
            cache: None,
            policies: BTreeMap::new(),
            worlds: HashMap::new(),
            runs: HashMap::new(),
            next_run: 1,
            frame: Frame::default(),
        }
    }

    /// Loads the frozen encoder (its manifest JSON and burnpack bytes). Policies loaded before
    /// are dropped if they were trained on another encoder.
    pub fn load_encoder(&mut self, manifest: &str, bytes: &[u8]) -> Result<String, String> {
        let m = Manifest::from_json(manifest).map_err(|e| format!("encoder manifest: {e}"))?;
        let encoder =
            load_encoder(&m, bytes, &self.device).map_err(|e| format!("encoder weights: {e}"))?;
        self.cache = Some(FeatureCache::new(encoder, self.device.clone()));
        if self.encoder_sha256.as_deref() != Some(m.sha256.as_str()) {
            // Policies read this encoder's features: those loaded before belong to another.
            self.policies.clear();
        }
        self.encoder_sha256 = Some(m.sha256.clone());
        Ok(m.sha256)
    }

    /// What a policy's manifest says, without its weights: what the page lists and chooses its
    /// default by before it downloads any policy's bytes.
    pub fn describe_policy(&self, manifest: &str) -> Result<PolicyInfo, String> {
        let m = Manifest::from_json(manifest).map_err(|e| format!("policy manifest: {e}"))?;
        let config = m
            .model
            .as_ref()
            .ok_or("policy manifest: no model (is this an encoder's manifest?)")?;
        Ok(PolicyInfo {
            name: m.policy_name().expect("a policy manifest has a model"),
            model: config.name(),
            parameters: m.parameters,
            training_episodes: m.training_episodes,
            best_val_success: m.best_val_success,
            attention: config.kind.has_spatial_attention(),
            int8: m.quantisation.is_some(),
        })
    }

    /// Loads a policy; the encoder must be loaded first and be the one it was trained on.
    pub fn load_policy(&mut self, manifest: &str, bytes: &[u8]) -> Result<PolicyInfo, String> {
        let m = Manifest::from_json(manifest).map_err(|e| format!("policy manifest: {e}"))?;
        let Some(encoder_sha) = &self.encoder_sha256 else {
            return Err("load the encoder before a policy".into());
        };
        if m.encoder_sha256.as_deref() != Some(encoder_sha.as_str()) {
            return Err(
                "this policy was trained on another encoder than the one loaded (SHA-256 differs)"
                    .into(),
            );
        }
        let policy = load_policy(&m, bytes, None, self.words.id(), &self.device)
            .map_err(|e| format!("policy weights: {e}"))?;
        let info = PolicyInfo {
            name: m.policy_name().expect("a loaded policy has a model"),
            model: policy.config.name(),
            parameters: policy.num_params(),
            training_episodes: m.training_episodes,
            best_val_success: m.best_val_success,
            attention: policy.config.kind.has_spatial_attention(),
            int8: m.quantisation.is_some(),
        };
        self.policies.insert(
            info.name.clone(),
            LoadedPolicy {
                policy,
                info: info.clone(),
                copies: WeightCopies::default(),
            },
        );
        Ok(info)
    }

    /// The agents that can play now: the loaded policies, then random, oracle and human.
    pub fn agents(&self) -> Vec<String> {
        let mut v: Vec<String> = self.policies.keys().cloned().collect();
        v.extend(["random", "oracle", "human"].map(String::from));
        v
    }

    pub fn policy_info(&self) -> Vec<PolicyInfo> {
        self.policies.values().map(|p| p.info.clone()).collect()
    }

    fn world(&mut self, id: SceneId) -> Arc<World> {
        self.worlds
            .entry(id)
            .or_insert_with(|| Arc::new(World::generate(id)))
            .clone()
    }

    /// The world of `id` with the zero-shot classes' visibility tabled (it replaces a plain
    /// one in the cache: it serves the room's targets identically).
    fn zero_shot_world(&mut self, id: SceneId) -> Arc<World> {
        let zero_shot = ObjectClass::zero_shot_targets();
        match self.worlds.get(&id) {
            Some(w) if zero_shot.iter().all(|&c| w.tables(c)) => w.clone(),
            _ => {
                let w = Arc::new(World::generate_zero_shot(id));
                self.worlds.insert(id, w.clone());
                w
            }
        }
    }

    /// The world an episode set's episodes need.
    fn world_for(&mut self, set: &EpisodeSet, id: SceneId) -> Arc<World> {
        if set.zero_shot {
            self.zero_shot_world(id)
        } else {
            self.world(id)
        }
    }

    fn fixed(split: &str) -> Result<EpisodeSet, String> {
        if Split::parse(split) == Ok(Split::Train) {
            return Err("the fixed episodes are for val, test and zeroshot".into());
        }
        named_set(split)
    }

    /// The fixed episodes of `split` (val, test or zeroshot).
    pub fn episodes(&self, split: &str) -> Result<Vec<EpisodeInfo>, String> {
        Ok(Self::fixed(split)?
            .episodes
            .iter()
            .enumerate()
            .map(|(index, e)| EpisodeInfo {
                index,
                scene: e.scene.to_string(),
                room: e.scene.room.name(),
                target: e.target.name(),
                start: e.start,
                optimal: e.optimal,
            })
            .collect())
    }

    /// The zero-shot target classes present in `scene` (never a training target), in catalogue
    /// order: what the page offers beside the room's targets.
    pub fn zero_shot_targets(&mut self, scene: &str) -> Result<Vec<&'static str>, String> {
        let id = SceneId::parse(scene)?;
        let world = self.world(id);
        Ok(ObjectClass::zero_shot_targets()
            .into_iter()
            .filter(|&c| world.scene.instances.iter().any(|i| i.class == c))
            .map(|c| c.name())
            .collect())
    }

    fn driver(&self, agent: &str) -> Result<Driver, String> {
        Ok(match agent {
            "random" => Driver::Random(RandomAgent::new()),
            "oracle" => Driver::Oracle(OracleAgent::default()),
            "human" => Driver::Human,
            name => {
                if !self.policies.contains_key(name) {
                    if !ModelConfig::is_policy_name(Quantisation::model_name(name)) {
                        return Err(format!(
                            "unknown agent '{name}' (expected one of: {})",
                            self.agents().join(", ")
                        ));
                    }
                    return Err(format!("no weights loaded for '{name}'"));
                }
                Driver::Policy {
                    name: name.to_string(),
                    recurrent: Box::new(Recurrent::zeros(1, &self.device)),
                }
            }
        })
    }

    fn open(
        &mut self,
        world: Arc<World>,
        episode: Episode,
        agent: &str,
        seed: u64,
    ) -> Result<u32, String> {
        let driver = self.driver(agent)?;
        let run = LiveRun::new(world, episode, driver, seed)?;
        let id = self.next_run;
        self.next_run += 1;
        self.runs.insert(id, run);
        Ok(id)
    }

    /// Starts fixed episode `index` of `split` for `agent`, with the evaluator's action stream
    /// (so a policy replays its `eval` trajectory).
    pub fn start_fixed(&mut self, agent: &str, split: &str, index: usize) -> Result<u32, String> {
        let set = Self::fixed(split)?;
        let episode = set.episodes.get(index).cloned().ok_or_else(|| {
            format!(
                "episode {index} does not exist ({} has {} episodes, numbered from 0)",
                set.name(),
                set.episodes.len()
            )
        })?;
        let world = self.world_for(&set, episode.scene);
        self.open(world, episode, agent, episode_seed(0, index))
    }

    /// Starts an episode in any scene: `target` one of the room's targets or a zero-shot class
    /// present in the scene ([`App::zero_shot_targets`]); `start` a navigable pose or `None`
    /// for a uniform random start; `seed` drives the start and the agent's action stream.
    pub fn start_custom(
        &mut self,
        agent: &str,
        scene: &str,
        target: &str,
        start: Option<Pose>,
        seed: u64,
    ) -> Result<u32, String> {
        let id = SceneId::parse(scene)?;
        let class =
            ObjectClass::from_name(target).ok_or_else(|| format!("unknown target '{target}'"))?;
        let world = if id.room.targets().contains(&class) {
            self.world(id)
        } else {
            let zero_shot = self.zero_shot_targets(scene)?;
            if !zero_shot.contains(&class.name()) {
                return Err(format!(
                    "{} is not a target in {} rooms ({}) nor a zero-shot class in {id} ({})",
                    class.name(),
                    id.room.name(),
                    id.room
                        .targets()
                        .iter()
                        .map(|c| c.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                    zero_shot.join(", ")
                ));
            }
            self.zero_shot_world(id)
        };
        let mut rng = Rng::derived(seed, &[0x11ae]);
        let start = match start {
            Some(p) => {
                if p.heading >= Pose::HEADINGS || p.horizon >= Pose::HORIZONS {
                    return Err(format!(
                        "heading must be 0..{} and horizon 0..{}",
                        Pose::HEADINGS - 1,
                        Pose::HORIZONS - 1
                    ));
                }
                if world.state(p).is_none() || !world.is_start_cell(p.col, p.row) {
                    return Err(format!(
                        "cell ({}, {}) is not a navigable start cell of {id}",
                        p.col, p.row
                    ));
                }
                p
            }
            None => {
                let cells = world.start_cells();
                let (col, row) = cells[rng.below(cells.len())];
                Pose {
                    col,
                    row,
                    heading: rng.below(Pose::HEADINGS as usize) as u8,
                    horizon: 0,
                }
            }
        };
        let optimal = world
            .optimal_length(start, class)
            .ok_or_else(|| format!("no {} can be reached from that start", class.name()))?;
        let episode = Episode {
            scene: id,
            start,
            target: class,
            optimal,
        };
        self.open(world, episode, agent, rng.next_u64())
    }

    fn run(&self, run: u32) -> Result<&LiveRun, String> {
        self.runs
            .get(&run)
            .ok_or_else(|| format!("no episode {run} is open"))
    }

    /// The run's state now, before its next step.
    pub fn view(&self, run: u32) -> Result<StepView, String> {
        Ok(self.run(run)?.view())
    }

    /// One step of `run`: by its agent, or by `action` (an action name) for a human run.
    pub fn step(&mut self, run: u32, action: Option<&str>) -> Result<StepView, String> {
        let given = action.map(Action::parse).transpose()?;
        let live = self
            .runs
            .get_mut(&run)
            .ok_or_else(|| format!("no episode {run} is open"))?;
        let model = match live.driver() {
            Driver::Policy { name, .. } => {
                let loaded = self
                    .policies
                    .get_mut(name)
                    .ok_or_else(|| format!("no weights loaded for '{name}'"))?;
                let cache = self.cache.as_mut().ok_or("load the encoder first")?;
                Some((&loaded.policy, &mut loaded.copies, cache))
            }
            _ => None,
        };
        let view = live.step(model, &self.words, given);
        if let Driver::Policy { name, .. } = live.driver() {
            let name = name.clone();
            self.release_unused_copies(&name);
        }
        view
    }

    pub fn close(&mut self, run: u32) -> bool {
        match self.runs.remove(&run) {
            Some(live) => {
                if let Driver::Policy { name, .. } = live.driver() {
                    self.release_unused_copies(name);
                }
                true
            }
            None => false,
        }
    }

    /// Drops `name`'s weight copies (~26 MB for ours) once no open run of it can take another
    /// inner step, so that the page holds them only while some episode adapts; a later run
    /// makes them again at its first inner step.
    fn release_unused_copies(&mut self, name: &str) {
        let Some(loaded) = self.policies.get_mut(name) else {
            return;
        };
        let Some((setting, _)) = loaded.policy.adaptation() else {
            return;
        };
        let adapting = self.runs.values().any(|r| {
            matches!(r.driver(), Driver::Policy { name: n, .. } if n == name)
                && r.may_adapt(setting.steps)
        });
        if !adapting {
            loaded.copies = WeightCopies::default();
        }
    }

    fn check_side(size: usize) -> Result<(), String> {
        if !(16..=MAX_IMAGE_SIDE).contains(&size) {
            return Err(format!(
                "image size must be 16..={MAX_IMAGE_SIDE} pixels, not {size}"
            ));
        }
        Ok(())
    }

    /// The agent's view now, `size`² RGB.
    pub fn frame(&mut self, run: u32, size: usize) -> Result<Image, String> {
        Self::check_side(size)?;
        let live = self.run(run)?;
        let (world, pose) = (live.world().clone(), live.pose());
        Ok(egocentric(&world.scene, pose, size, &mut self.frame))
    }

    /// The top-down map of `run` (start, path, agent and view cone, target instances), with a
    /// second run's path in another colour when `other` is given (same scene).
    pub fn map(&self, run: u32, other: Option<u32>, px_per_m: f32) -> Result<Image, String> {
        if !(8.0..=200.0).contains(&px_per_m) {
            return Err(format!(
                "map scale must be 8..=200 px per metre, not {px_per_m}"
            ));
        }
        let live = self.run(run)?;
        let other_path = match other {
            None => Vec::new(),
            Some(o) => {
                let o = self.run(o)?;
                if o.world().scene.id != live.world().scene.id {
                    return Err("the two episodes are in different scenes".into());
                }
                o.path().to_vec()
            }
        };
        let overlay = MapOverlay {
            agent: Some(live.pose()),
            start: Some(live.episode().start),
            path: live.path().to_vec(),
            other_path,
            target: Some(live.episode().target),
            legend: false,
            show_grid: false,
        };
        let im = top_down(live.world(), &overlay, px_per_m);
        if im.width > 4 * MAX_IMAGE_SIDE || im.height > 4 * MAX_IMAGE_SIDE {
            return Err("map too large; use a smaller scale".into());
        }
        Ok(im)
    }

    /// Runs `agent` on the first `limit` (or all) fixed episodes of `split`, exactly as the
    /// native `eval` does; `progress(done, total)` is called as episodes finish.
    pub fn evaluate(
        &mut self,
        agent: &str,
        split: &str,
        limit: Option<usize>,
        progress: impl FnMut(usize, usize),
    ) -> Result<Report, String> {
        let outcomes = self.evaluate_share(agent, split, limit, 0, 1, progress)?;
        Self::report_of(agent, split, limit, &outcomes)
    }

    /// The episodes of share `share` of `shares` of the first `limit` (or all) fixed episodes:
    /// contiguous parts in set order, each episode seeded by its index in the set.
    fn share_range(
        split: &str,
        limit: Option<usize>,
        share: usize,
        shares: usize,
    ) -> Result<(EpisodeSet, usize, std::ops::Range<usize>), String> {
        let set = Self::fixed(split)?;
        let n = limit.unwrap_or(set.episodes.len()).min(set.episodes.len());
        if n == 0 {
            return Err("no episodes to evaluate".into());
        }
        if shares == 0 || share >= shares {
            return Err(format!("share {share} of {shares} does not exist"));
        }
        Ok((set, n, share * n / shares..(share + 1) * n / shares))
    }

    /// Plays share `share` of `shares` of the evaluation ([`App::evaluate`]); the outcomes in
    /// set order. Each of the page's evaluator workers plays one share, and
    /// [`App::report_of`] joins them into the report the whole set gives: every episode is
    /// seeded by its index in the set and the policy's rows are independent, so the split
    /// changes nothing.
    pub fn evaluate_share(
        &mut self,
        agent: &str,
        split: &str,
        limit: Option<usize>,
        share: usize,
        shares: usize,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<Vec<Outcome>, String> {
        let (set, _, range) = Self::share_range(split, limit, share, shares)?;
        let (first, n) = (range.start, range.len());
        let episodes = &set.episodes[range];
        let mut worlds: HashMap<SceneId, Arc<World>> = HashMap::new();
        for e in episodes {
            if let std::collections::hash_map::Entry::Vacant(slot) = worlds.entry(e.scene) {
                slot.insert(self.world_for(&set, e.scene));
            }
        }
        Ok(match agent {
            "random" | "oracle" => {
                let mut out = Vec::with_capacity(n);
                for (i, e) in episodes.iter().enumerate() {
                    let seed = episode_seed(0, first + i);
                    let (o, _) = if agent == "random" {
                        run_episode(&worlds[&e.scene], &mut RandomAgent::new(), e, seed)?
                    } else {
                        run_episode(&worlds[&e.scene], &mut OracleAgent::default(), e, seed)?
                    };
                    out.push(o);
                    progress(i + 1, n);
                }
                out
            }
            "human" => return Err("the evaluator runs agents, not people".into()),
            name => {
                self.driver(name)?;
                let policy = &self.policies[name].policy;
                let cache = self.cache.as_mut().ok_or("load the encoder first")?;
                let mut done = 0;
                run_policy_episodes(
                    policy,
                    true,
                    cache,
                    &self.words,
                    &worlds,
                    episodes,
                    first,
                    0,
                    EVAL_BATCH,
                    &self.device,
                    |k| {
                        done += k;
                        progress(done, n)
                    },
                )
                .into_iter()
                .map(|(o, _)| o)
                .collect()
            }
        })
    }

    /// The report of an evaluation from its shares' outcomes, joined in order. The outcomes
    /// come back from the workers as JSON, so each must be of its episode (scene and optimal
    /// length) and the count must be the evaluation's.
    pub fn report_of(
        agent: &str,
        split: &str,
        limit: Option<usize>,
        outcomes: &[Outcome],
    ) -> Result<Report, String> {
        let (set, n, _) = Self::share_range(split, limit, 0, 1)?;
        if outcomes.len() != n {
            return Err(format!(
                "{} outcomes for an evaluation of {n} episodes",
                outcomes.len()
            ));
        }
        if let Some((i, _)) = outcomes
            .iter()
            .zip(&set.episodes)
            .enumerate()
            .find(|(_, (o, e))| o.scene != e.scene || o.optimal != e.optimal)
        {
            return Err(format!("outcome {i} is not of episode {i} of {split}"));
        }
        let label = if n == set.episodes.len() {
            set.name().to_string()
        } else {
            format!("{} (first {n})", set.name())
        };
        Ok(Report::new(agent, &label, outcomes))
    }

    /// Room types, their targets and scenes per split, and the action names.
    pub fn catalog(&self) -> serde_json::Value {
        let rooms: Vec<serde_json::Value> = RoomType::ALL
            .iter()
            .map(|&room| {
                let scenes = |split: Split| -> Vec<String> {
                    SceneId::all_in(split)
                        .into_iter()
                        .filter(|id| id.room == room)
                        .map(|id| id.to_string())
                        .collect()
                };
                serde_json::json!({
                    "name": room.name(),
                    "title": room.title(),
                    "targets": room.targets().iter().map(|c| c.name()).collect::<Vec<_>>(),
                    "scenes": {
                        "train": scenes(Split::Train),
                        "val": scenes(Split::Val),
                        "test": scenes(Split::Test),
                    },
                })
            })
            .collect();
        serde_json::json!({
            "rooms": rooms,
            "actions": Action::ALL.iter().map(|a| a.name()).collect::<Vec<_>>(),
        })
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::testutil::shipped_file as shipped;

    /// An App with the shipped encoder and the shipped `policies` loaded, as the page loads them.
    fn shipped_app(policies: &[&str]) -> App {
        let mut app = App::new();
        let text = |file: &str| String::from_utf8(shipped(file)).unwrap();
        app.load_encoder(&text("encoder.json"), &shipped("encoder.bpk"))
            .unwrap();
        for name in policies {
            app.load_policy(
                &text(&format!("{name}.json")),
                &shipped(&format!("{name}.bpk")),
            )
            .unwrap();
        }
        app
    }

    #[test]
    fn a_manifest_describes_its_policy_as_loading_it_does() {
        let mut app = shipped_app(&[]);
        let text = |file: &str| String::from_utf8(shipped(file)).unwrap();
        let index: serde_json::Value = serde_json::from_str(&text("index.json")).unwrap();
        let names = index["policies"].as_array().unwrap();
        assert!(!names.is_empty());
        for name in names {
            let name = name.as_str().unwrap();
            let manifest = text(&format!("{name}.json"));
            let described = app.describe_policy(&manifest).unwrap();
            let loaded = app
                .load_policy(&manifest, &shipped(&format!("{name}.bpk")))
                .unwrap();
            assert_eq!(described, loaded, "{name}");
        }
        let err = app.describe_policy(&text("encoder.json")).unwrap_err();
        assert!(err.contains("no model"), "{err}");
        assert!(app.describe_policy("{}").is_err());
    }

    #[test]
    fn zero_shot_targets_are_offered_started_and_found() {
        let mut app = App::new();
        let offered = app.zero_shot_targets("bedroom:27").unwrap();
        assert!(offered.contains(&"Bed"), "{offered:?}");
        for name in &offered {
            let class = ObjectClass::from_name(name).unwrap();
            assert!(class.is_zero_shot_target() && !class.is_target(), "{name}");
        }
        // The oracle finds a zero-shot target on an optimal path.
        let run = app
            .start_custom("oracle", "bedroom:27", "Bed", None, 3)
            .unwrap();
        let mut view = app.view(run).unwrap();
        while !view.done {
            view = app.step(run, None).unwrap();
        }
        assert!(
            view.success && view.spl == 1.0 && view.step == view.optimal,
            "{view:?}"
        );
        // A training target of another room, or a class absent from the scene, is refused.
        let err = app
            .start_custom("oracle", "bedroom:27", "Toaster", None, 3)
            .unwrap_err();
        assert!(err.contains("not a target in bedroom rooms"), "{err}");
        assert!(err.contains("nor a zero-shot class in bedroom:27"), "{err}");
        let absent = ObjectClass::zero_shot_targets()
            .into_iter()
            .find(|c| !offered.contains(&c.name()))
            .unwrap();
        assert!(app
            .start_custom("oracle", "bedroom:27", absent.name(), None, 3)
            .is_err());
        // The zero-shot set plays on the page as natively: the oracle succeeds on every one of
        // its first episodes.
        let report = app
            .evaluate("oracle", "zeroshot", Some(12), |_, _| {})
            .unwrap();
        assert_eq!(report.split, "zeroshot (first 12)");
        assert_eq!(report.overall.success, 100.0);
        assert_eq!(app.episodes("zeroshot").unwrap().len(), 250);
    }

    #[test]
    fn an_evaluation_played_in_shares_gives_the_whole_sets_report() {
        // The adaptive agent (inner steps per episode) and random (seeded per episode).
        let name = "ours-adaptive-int8";
        let mut app = shipped_app(&[name]);
        let limit = Some(30);
        for agent in [name, "random"] {
            let whole = app.evaluate(agent, "test", limit, |_, _| {}).unwrap();
            let mut outcomes = Vec::new();
            let mut sizes = Vec::new();
            for k in 0..3 {
                let share = app
                    .evaluate_share(agent, "test", limit, k, 3, |_, _| {})
                    .unwrap();
                sizes.push(share.len());
                outcomes.extend(share);
            }
            assert_eq!(sizes, [10, 10, 10]);
            let joined = App::report_of(agent, "test", limit, &outcomes).unwrap();
            assert_eq!(joined, whole, "{agent}");
            let json = |r: &Report| serde_json::to_string(r).unwrap();
            assert_eq!(json(&joined), json(&whole));
        }
        // Bad shares and outcomes that do not belong to the evaluation.
        let err = app
            .evaluate_share("random", "test", limit, 3, 3, |_, _| {})
            .unwrap_err();
        assert!(err.contains("share 3 of 3"), "{err}");
        let mut outcomes = app
            .evaluate_share("random", "test", limit, 0, 1, |_, _| {})
            .unwrap();
        let err = App::report_of("random", "test", limit, &outcomes[1..]).unwrap_err();
        assert!(err.contains("29 outcomes"), "{err}");
        outcomes[4].optimal += 1;
        let err = App::report_of("random", "test", limit, &outcomes).unwrap_err();
        assert!(err.contains("outcome 4 is not of episode 4"), "{err}");
    }

    #[test]
    fn an_adaptive_policys_weight_copies_live_while_a_run_can_still_adapt() {
        let name = "ours-adaptive-int8";
        let mut app = shipped_app(&[name]);
        let held = |app: &App| !app.policies[name].copies.is_empty();
        // Test episode 118 takes inner steps; a second run of the same policy stays open
        // without stepping, so it may still adapt.
        let (a, b) = (
            app.start_fixed(name, "test", 118).unwrap(),
            app.start_fixed(name, "test", 118).unwrap(),
        );
        let mut inner_steps = 0;
        let mut first = Vec::new();
        loop {
            let v = app.step(a, None).unwrap();
            first.push(v.action);
            let adapted = v.adaptation.as_ref().is_some_and(|x| x.inner_step);
            inner_steps += usize::from(adapted);
            if inner_steps > 0 {
                assert!(held(&app), "after an inner step, at step {}", v.step);
            }
            if v.done {
                break;
            }
        }
        assert!(inner_steps > 0);
        assert!(held(&app), "run {b} can still adapt");
        app.close(b);
        assert!(!held(&app), "no open run can adapt");
        // A later run makes them again, and plays as the first did.
        let c = app.start_fixed(name, "test", 118).unwrap();
        let mut again = Vec::new();
        loop {
            let v = app.step(c, None).unwrap();
            again.push(v.action);
            if v.done {
                break;
            }
        }
        assert_eq!(first, again);
        assert!(!held(&app), "both runs ended");
    }
}
