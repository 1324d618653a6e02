//! Episodes: the fixed validation and test sets (SPEC §3), the zero-shot set, their file format
//! and loader, and the training sampler.

use crate::catalog::{ObjectClass, RoomType};
use crate::generate::GENERATOR_VERSION;
use crate::rng::Rng;
use crate::rules::Pose;
use crate::scene::{SceneId, Split};
use crate::world::World;
use serde::{Deserialize, Serialize};

/// Episodes per scene in the fixed sets: 50 × 5 scenes = 250 per room type.
pub const EPISODES_PER_SCENE: usize = 50;
/// Seeds of the committed sets; changing one changes the benchmark.
pub const VAL_SEED: u64 = 2021_0021;
pub const TEST_SEED: u64 = 2021_0026;
pub const ZERO_SHOT_SEED: u64 = 2021_0027;
/// Episodes of the zero-shot set, over the 20 test scenes (13 and 12 in turn: 63 or 62 a room).
pub const ZERO_SHOT_EPISODES: usize = 250;
/// The zero-shot set's name in files and on the command line (`--split zeroshot`).
pub const ZERO_SHOT_NAME: &str = "zeroshot";
pub const FORMAT: &str = "spatial-nav-episodes";
pub const FORMAT_VERSION: u32 = 1;

/// One navigation task: scene, start pose (horizon 0), target class and its optimal length L.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Episode {
    pub scene: SceneId,
    pub start: Pose,
    pub target: ObjectClass,
    /// SAVN's optimal length: fewest actions, the final Done included.
    pub optimal: u32,
}

/// On-disk record: compact and readable (`{"scene":"kitchen:26","col":..}`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EpisodeRecord {
    scene: String,
    col: i32,
    row: i32,
    /// Degrees, multiples of 45.
    rotation: u32,
    target: String,
    #[serde(rename = "L")]
    optimal: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EpisodeFileRecord {
    format: String,
    format_version: u32,
    generator_version: u32,
    split: String,
    seed: u64,
    episodes: Vec<EpisodeRecord>,
}

/// A named, versioned list of episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSet {
    /// The split its scenes come from.
    pub split: Split,
    /// Whether its targets are zero-shot classes ([`ObjectClass::is_zero_shot_target`]), never
    /// the room's training targets; such a set is named `zeroshot` and lies in the test scenes.
    pub zero_shot: bool,
    pub seed: u64,
    pub episodes: Vec<Episode>,
}

impl EpisodeSet {
    /// `val`, `test`, or `zeroshot`: the name in files, reports and `--split`.
    pub fn name(&self) -> &'static str {
        if self.zero_shot {
            ZERO_SHOT_NAME
        } else {
            self.split.name()
        }
    }

    pub fn to_json(&self) -> String {
        let rec = EpisodeFileRecord {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            generator_version: GENERATOR_VERSION,
            split: self.name().into(),
            seed: self.seed,
            episodes: self
                .episodes
                .iter()
                .map(|e| EpisodeRecord {
                    scene: e.scene.to_string(),
                    col: e.start.col,
                    row: e.start.row,
                    rotation: e.start.rotation_degrees(),
                    target: e.target.name().into(),
                    optimal: e.optimal,
                })
                .collect(),
        };
        // One episode per line keeps diffs of the committed files readable.
        let mut out = String::new();
        out.push_str(&format!(
            "{{\"format\":\"{}\",\"format_version\":{},\"generator_version\":{},\"split\":\"{}\",\"seed\":{},\"episodes\":[\n",
            rec.format, rec.format_version, rec.generator_version, rec.split, rec.seed
        ));
        for (i, e) in rec.episodes.iter().enumerate() {
            out.push_str(&serde_json::to_string(e).expect("episode serialises"));
            out.push_str(if i + 1 < rec.episodes.len() {
                ",\n"
            } else {
                "\n"
            });
        }
        out.push_str("]}\n");
        out
    }

    /// Parses and validates an episode file; every error names the problem and, where there is
    /// one, the episode.
    pub fn from_json(text: &str) -> Result<EpisodeSet, String> {
        let rec: EpisodeFileRecord =
            serde_json::from_str(text).map_err(|e| format!("malformed episode file: {e}"))?;
        if rec.format != FORMAT {
            return Err(format!(
                "not an episode file: format is '{}', expected '{FORMAT}'",
                rec.format
            ));
        }
        if rec.format_version != FORMAT_VERSION {
            return Err(format!(
                "episode file format version {} is not supported (expected {FORMAT_VERSION})",
                rec.format_version
            ));
        }
        if rec.generator_version != GENERATOR_VERSION {
            return Err(format!(
                "episode file was made for scene generator version {}, but this build generates version {GENERATOR_VERSION}; regenerate it with `cargo run --release --bin eval -- --write-data crate/data`",
                rec.generator_version
            ));
        }
        let zero_shot = rec.split == ZERO_SHOT_NAME;
        let split = if zero_shot {
            Split::Test
        } else {
            Split::parse(&rec.split)?
        };
        let mut episodes = Vec::with_capacity(rec.episodes.len());
        for (i, e) in rec.episodes.iter().enumerate() {
            let bad = |what: String| format!("episode {i}: {what}");
            let scene = SceneId::parse(&e.scene).map_err(bad)?;
            let target = ObjectClass::from_name(&e.target)
                .ok_or_else(|| bad(format!("unknown target class '{}'", e.target)))?;
            if zero_shot && !target.is_zero_shot_target() {
                return Err(bad(format!(
                    "{} is not a zero-shot target (it is a training target, or part of the room)",
                    e.target
                )));
            }
            if !zero_shot && !scene.room.targets().contains(&target) {
                return Err(bad(format!(
                    "{} is not a target in {}",
                    e.target,
                    scene.room.name()
                )));
            }
            if zero_shot && scene.split() != Split::Test {
                return Err(bad(format!("{scene} is not a test scene")));
            }
            if e.rotation % 45 != 0 || e.rotation >= 360 {
                return Err(bad(format!(
                    "rotation {} is not a multiple of 45 below 360",
                    e.rotation
                )));
            }
            if e.optimal == 0 {
                return Err(bad("L must be at least 1 (the final Done)".into()));
            }
            episodes.push(Episode {
                scene,
                start: Pose {
                    col: e.col,
                    row: e.row,
                    heading: (e.rotation / 45) as u8,
                    horizon: 0,
                },
                target,
                optimal: e.optimal,
            });
        }
        Ok(EpisodeSet {
            split,
            zero_shot,
            seed: rec.seed,
            episodes,
        })
    }

    /// Checks every episode against its scene: the start is a start cell and L matches BFS.
    pub fn verify(
        &self,
        world_of: &mut dyn FnMut(SceneId) -> std::sync::Arc<World>,
    ) -> Result<(), String> {
        for (i, e) in self.episodes.iter().enumerate() {
            let w = world_of(e.scene);
            if !w.tables(e.target) {
                return Err(format!(
                    "episode {i}: the world of {} does not table {}'s visibility (a zero-shot set needs World::generate_zero_shot)",
                    e.scene,
                    e.target.name()
                ));
            }
            if !w.is_start_cell(e.start.col, e.start.row) {
                return Err(format!(
                    "episode {i}: start ({}, {}) is not a navigable start cell of {}",
                    e.start.col, e.start.row, e.scene
                ));
            }
            let l = w.optimal_length(e.start, e.target);
            if l != Some(e.optimal) {
                return Err(format!(
                    "episode {i}: L is {} in the file but {:?} by BFS in {}",
                    e.optimal, l, e.scene
                ));
            }
        }
        Ok(())
    }

    pub fn scenes(&self) -> Vec<SceneId> {
        let mut v: Vec<SceneId> = self.episodes.iter().map(|e| e.scene).collect();
        v.sort();
        v.dedup();
        v
    }
}

/// Draws one episode in `world`: start cell uniform over start cells, heading uniform,
/// horizon 0, target uniform over the room's classes. `distances` caches BFS per target.
pub fn sample_episode(
    world: &World,
    rng: &mut Rng,
    distances: &mut Vec<Option<Vec<u32>>>,
) -> Episode {
    sample_episode_among(world, world.scene.id.room.targets(), rng, distances)
}

/// [`sample_episode`] with the target uniform over `targets`, each visible from some state of
/// the main component (or the draw would not end).
fn sample_episode_among(
    world: &World,
    targets: &[ObjectClass],
    rng: &mut Rng,
    distances: &mut Vec<Option<Vec<u32>>>,
) -> Episode {
    let cells = world.start_cells();
    if distances.len() != targets.len() {
        *distances = vec![None; targets.len()];
    }
    loop {
        let (col, row) = cells[rng.below(cells.len())];
        let heading = rng.below(8) as u8;
        let ti = rng.below(targets.len());
        let start = Pose {
            col,
            row,
            heading,
            horizon: 0,
        };
        let dist = distances[ti].get_or_insert_with(|| world.distances_to(targets[ti]));
        let d = dist[world.state(start).expect("start cells are navigable") as usize];
        if d != u32::MAX {
            return Episode {
                scene: world.scene.id,
                start,
                target: targets[ti],
                optimal: crate::rules::optimal_length(d),
            };
        }
    }
}

/// The fixed episodes of one scene of a split: 50, from a stream keyed by (seed, room, index).
pub fn scene_episodes(world: &World, seed: u64, count: usize) -> Vec<Episode> {
    let id = world.scene.id;
    let mut rng = Rng::derived(seed, &[id.room.index() as u64, id.index as u64]);
    let mut cache = Vec::new();
    (0..count)
        .map(|_| sample_episode(world, &mut rng, &mut cache))
        .collect()
}

/// Generates a split's fixed set (val or test) from the worlds of its scenes, in scene order.
pub fn generate_set(split: Split, worlds: &[std::sync::Arc<World>]) -> EpisodeSet {
    let seed = match split {
        Split::Val => VAL_SEED,
        Split::Test => TEST_SEED,
        Split::Train => 0,
    };
    let mut episodes = Vec::new();
    for id in SceneId::all_in(split) {
        let w = worlds
            .iter()
            .find(|w| w.scene.id == id)
            .expect("a world for every scene of the split");
        episodes.extend(scene_episodes(w, seed, EPISODES_PER_SCENE));
    }
    EpisodeSet {
        split,
        zero_shot: false,
        seed,
        episodes,
    }
}

/// The zero-shot classes a test scene can ask for: present and visible from its main component.
/// `world` must table them ([`World::generate_zero_shot`]).
pub fn zero_shot_targets_in(world: &World) -> Vec<ObjectClass> {
    ObjectClass::zero_shot_targets()
        .into_iter()
        .filter(|&c| world.tables(c) && world.reachable_visible(c))
        .collect()
}

/// Generates the zero-shot set: `ZERO_SHOT_EPISODES` episodes over the test scenes in order (13
/// and 12 a scene in turn), each target uniform over the scene's [`zero_shot_targets_in`].
/// The worlds must be built by [`World::generate_zero_shot`].
pub fn generate_zero_shot_set(worlds: &[std::sync::Arc<World>]) -> EpisodeSet {
    let ids = SceneId::all_in(Split::Test);
    let mut episodes = Vec::with_capacity(ZERO_SHOT_EPISODES);
    for (i, id) in ids.iter().enumerate() {
        let w = worlds
            .iter()
            .find(|w| w.scene.id == *id)
            .expect("a world for every test scene");
        let targets = zero_shot_targets_in(w);
        assert!(
            !targets.is_empty(),
            "{id} has no zero-shot target in view (is it built by World::generate_zero_shot?)"
        );
        let count = ZERO_SHOT_EPISODES / ids.len() + usize::from(i % 2 == 0);
        let mut rng = Rng::derived(ZERO_SHOT_SEED, &[id.room.index() as u64, id.index as u64]);
        let mut cache = Vec::new();
        for _ in 0..count {
            episodes.push(sample_episode_among(w, &targets, &mut rng, &mut cache));
        }
    }
    EpisodeSet {
        split: Split::Test,
        zero_shot: true,
        seed: ZERO_SHOT_SEED,
        episodes,
    }
}

/// The committed sets, compiled in so the browser has them too.
pub const VAL_JSON: &str = include_str!("../../data/episodes_val.json");
pub const TEST_JSON: &str = include_str!("../../data/episodes_test.json");
pub const ZERO_SHOT_JSON: &str = include_str!("../../data/episodes_zeroshot.json");

/// The committed zero-shot set (250 episodes in the test scenes).
pub fn zero_shot_set() -> Result<EpisodeSet, String> {
    static SET: std::sync::OnceLock<Result<EpisodeSet, String>> = std::sync::OnceLock::new();
    SET.get_or_init(|| EpisodeSet::from_json(ZERO_SHOT_JSON))
        .clone()
}

/// The committed set named `name`: `val`, `test` or `zeroshot`.
pub fn named_set(name: &str) -> Result<EpisodeSet, String> {
    if name.trim().eq_ignore_ascii_case(ZERO_SHOT_NAME) {
        zero_shot_set()
    } else {
        fixed_set(Split::parse(name).map_err(|e| format!("{e}, or {ZERO_SHOT_NAME}"))?)
    }
}

/// The committed fixed set of `split` (val or test).
pub fn fixed_set(split: Split) -> Result<EpisodeSet, String> {
    // Parsed once per process: the page asks for them at every start and evaluation.
    static VAL: std::sync::OnceLock<Result<EpisodeSet, String>> = std::sync::OnceLock::new();
    static TEST: std::sync::OnceLock<Result<EpisodeSet, String>> = std::sync::OnceLock::new();
    match split {
        Split::Val => VAL.get_or_init(|| EpisodeSet::from_json(VAL_JSON)).clone(),
        Split::Test => TEST
            .get_or_init(|| EpisodeSet::from_json(TEST_JSON))
            .clone(),
        Split::Train => Err(
            "there is no fixed training set: training samples episodes (see TrainingSampler)"
                .into(),
        ),
    }
}

/// Samples training episodes over the training scenes of all four room types.
pub struct TrainingSampler {
    rng: Rng,
    worlds: Vec<std::sync::Arc<World>>,
    caches: Vec<Vec<Option<Vec<u32>>>>,
    /// When set, cycles through these episodes instead of sampling (tests, curricula).
    fixed: Vec<(std::sync::Arc<World>, Episode)>,
    next_fixed: usize,
    /// Only episodes with L at most this are drawn (a curriculum); `None`: SAVN's uniform draw.
    max_optimal: Option<u32>,
}

impl TrainingSampler {
    /// The draw stream's state (a checkpoint saves it; [`TrainingSampler::set_rng_state`] goes on
    /// from it).
    pub fn rng_state(&self) -> u64 {
        self.rng.state()
    }

    pub fn set_rng_state(&mut self, state: u64) {
        self.rng = Rng::new(state);
    }

    pub fn new(worlds: Vec<std::sync::Arc<World>>, seed: u64) -> TrainingSampler {
        assert!(
            !worlds.is_empty(),
            "the training sampler needs at least one scene"
        );
        let n = worlds.len();
        TrainingSampler {
            rng: Rng::derived(seed, &[0x7a1]),
            worlds,
            caches: vec![Vec::new(); n],
            fixed: Vec::new(),
            next_fixed: 0,
            max_optimal: None,
        }
    }

    /// A sampler that cycles through a fixed list of episodes.
    pub fn cycling(episodes: Vec<(std::sync::Arc<World>, Episode)>) -> TrainingSampler {
        assert!(
            !episodes.is_empty(),
            "the training sampler needs at least one episode"
        );
        let worlds = vec![episodes[0].0.clone()];
        TrainingSampler {
            rng: Rng::new(0),
            worlds,
            caches: vec![Vec::new()],
            fixed: episodes,
            next_fixed: 0,
            max_optimal: None,
        }
    }

    /// Restricts later draws to episodes with L ≤ `cap` (`None` lifts the restriction).
    pub fn set_max_optimal(&mut self, cap: Option<u32>) {
        self.max_optimal = cap;
    }

    /// A room type uniformly, then a scene of it uniformly, then an episode in it; under a cap on
    /// L, draws are repeated until one is short enough (the uniform draw conditioned on L ≤ cap).
    pub fn sample(&mut self) -> (std::sync::Arc<World>, Episode) {
        if !self.fixed.is_empty() {
            let k = self.next_fixed % self.fixed.len();
            self.next_fixed += 1;
            return self.fixed[k].clone();
        }
        // Every scene has states that see each target (World::generate ensures it), so short
        // episodes exist; the bound only guards against a cap below any reachable L.
        for _ in 0..100_000 {
            let drawn = self.sample_uniform();
            if self.max_optimal.is_none_or(|cap| drawn.1.optimal <= cap) {
                return drawn;
            }
        }
        self.sample_uniform()
    }

    fn sample_uniform(&mut self) -> (std::sync::Arc<World>, Episode) {
        let rooms: Vec<RoomType> = {
            let mut r: Vec<RoomType> = self.worlds.iter().map(|w| w.scene.id.room).collect();
            r.sort();
            r.dedup();
            r
        };
        let room = rooms[self.rng.below(rooms.len())];
        let of_room: Vec<usize> = (0..self.worlds.len())
            .filter(|&i| self.worlds[i].scene.id.room == room)
            .collect();
        let i = of_room[self.rng.below(of_room.len())];
        let ep = sample_episode(&self.worlds[i], &mut self.rng, &mut self.caches[i]);
        (self.worlds[i].clone(), ep)
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn committed_sets_load_and_have_250_per_room() {
        for split in [Split::Val, Split::Test] {
            let set = fixed_set(split).unwrap();
            assert_eq!(set.split, split);
            assert_eq!(set.episodes.len(), 1000);
            for room in RoomType::ALL {
                let n = set.episodes.iter().filter(|e| e.scene.room == room).count();
                assert_eq!(n, 250, "{split:?} {room:?}");
            }
            assert!(set
                .episodes
                .iter()
                .all(|e| e.scene.split() == split && e.start.horizon == 0));
        }
    }

    #[test]
    fn committed_sets_equal_a_fresh_regeneration() {
        for split in [Split::Val, Split::Test] {
            let fresh = generate_set(split, crate::testutil::worlds(split));
            let committed = fixed_set(split).unwrap();
            assert_eq!(fresh, committed, "{split:?} set differs from regeneration");
            assert_eq!(
                fresh.to_json(),
                if split == Split::Val {
                    VAL_JSON
                } else {
                    TEST_JSON
                }
            );
        }
    }

    #[test]
    fn committed_sets_verify_against_bfs() {
        let set = fixed_set(Split::Test).unwrap();
        let worlds = crate::testutil::worlds(Split::Test);
        let mut lookup = |id: SceneId| worlds.iter().find(|w| w.scene.id == id).unwrap().clone();
        set.verify(&mut lookup).unwrap();
        let mut bad = set.clone();
        bad.episodes[3].optimal += 1;
        assert!(bad
            .verify(&mut lookup)
            .unwrap_err()
            .contains("episode 3: L is"));
    }

    /// (That training draws only training scenes is `train`'s choice of worlds, `SceneId::all_in`
    /// of the training split: `scene::tests::splits_are_20_5_5`.)
    #[test]
    fn training_sampler_draws_consistent_episodes_in_every_room_it_holds() {
        let worlds: Vec<std::sync::Arc<World>> = [(RoomType::Kitchen, 1), (RoomType::Bathroom, 2)]
            .iter()
            .map(|&(room, index)| std::sync::Arc::new(World::generate(SceneId { room, index })))
            .collect();
        let mut sampler = TrainingSampler::new(worlds, 3);
        let mut rooms = std::collections::BTreeSet::new();
        for _ in 0..200 {
            let (w, ep) = sampler.sample();
            assert_eq!(w.scene.id, ep.scene);
            assert_eq!(w.optimal_length(ep.start, ep.target), Some(ep.optimal));
            rooms.insert(ep.scene.room);
        }
        assert_eq!(rooms.len(), 2);
    }

    #[test]
    fn committed_zero_shot_set_is_a_fresh_regeneration_of_never_trained_targets() {
        let worlds = crate::testutil::zero_shot_worlds();
        let fresh = generate_zero_shot_set(worlds);
        let committed = zero_shot_set().unwrap();
        assert_eq!(fresh, committed);
        assert_eq!(fresh.to_json(), ZERO_SHOT_JSON);
        assert_eq!(committed.episodes.len(), ZERO_SHOT_EPISODES);
        assert_eq!(committed.name(), "zeroshot");
        for room in RoomType::ALL {
            let n = committed
                .episodes
                .iter()
                .filter(|e| e.scene.room == room)
                .count();
            assert!(n == 62 || n == 63, "{room:?}: {n}");
        }
        for e in &committed.episodes {
            assert!(e.scene.split() == Split::Test && e.start.horizon == 0);
            assert!(!e.target.is_target(), "{e:?} asks for a training target");
            assert!(e.target.is_zero_shot_target());
        }
        // L by BFS in the same worlds, and more than a handful of classes asked for.
        let mut lookup = |id: SceneId| worlds.iter().find(|w| w.scene.id == id).unwrap().clone();
        committed.verify(&mut lookup).unwrap();
        let classes: std::collections::BTreeSet<_> =
            committed.episodes.iter().map(|e| e.target).collect();
        assert!(classes.len() >= 10, "{classes:?}");
        assert_eq!(
            EpisodeSet::from_json(&committed.to_json()).unwrap(),
            committed
        );
    }

    #[test]
    fn zero_shot_tables_leave_the_targets_table_alone() {
        let id = SceneId {
            room: RoomType::Bedroom,
            index: 27,
        };
        let plain = World::generate(id);
        let zero = World::generate_zero_shot(id);
        let n = plain.state_count() as crate::world::StateId;
        assert!((0..n).all(|s| plain.visible(s) == zero.visible(s)));
        assert!(ObjectClass::Bed.is_zero_shot_target());
        assert!(!plain.tables(ObjectClass::Bed) && zero.tables(ObjectClass::Bed));
        assert!(zero.reachable_visible(ObjectClass::Bed));
        assert!(!plain.reachable_visible(ObjectClass::Bed));
    }

    #[test]
    fn zero_shot_files_refuse_training_targets_and_other_splits() {
        let good = zero_shot_set().unwrap().to_json();
        let first_target = zero_shot_set().unwrap().episodes[0].target.name();
        let kitchen = good.replacen(
            &format!("\"target\":\"{first_target}\""),
            "\"target\":\"Toaster\"",
            1,
        );
        let err = EpisodeSet::from_json(&kitchen).unwrap_err();
        assert!(
            err.contains("episode 0: Toaster is not a zero-shot target"),
            "{err}"
        );
        let val_scene = good.replacen("\"scene\":\"kitchen:26\"", "\"scene\":\"kitchen:21\"", 1);
        let err = EpisodeSet::from_json(&val_scene).unwrap_err();
        assert!(err.contains("kitchen:21 is not a test scene"), "{err}");
        // Checked against worlds that table only the room's targets, it is refused, not a panic.
        let plain = crate::testutil::worlds(Split::Test);
        let mut lookup = |id: SceneId| plain.iter().find(|w| w.scene.id == id).unwrap().clone();
        let err = zero_shot_set().unwrap().verify(&mut lookup).unwrap_err();
        assert!(err.contains("does not table"), "{err}");
        let err = named_set("zeroshots").unwrap_err();
        assert!(err.contains("or zeroshot"), "{err}");
    }

    #[test]
    fn round_trip() {
        let set = fixed_set(Split::Test).unwrap();
        assert_eq!(EpisodeSet::from_json(&set.to_json()).unwrap(), set);
    }

    #[test]
    fn loader_rejects_bad_files_with_named_problems() {
        let good = fixed_set(Split::Test).unwrap().to_json();
        let cases = [
            (
                good.replace("\"generator_version\":1", "\"generator_version\":999"),
                "generator version 999",
            ),
            (
                good.replace("\"format_version\":1", "\"format_version\":7"),
                "format version 7",
            ),
            (
                good.replacen("\"target\":\"", "\"target\":\"Zebra", 1),
                "unknown target class",
            ),
            (
                good.replacen("\"rotation\":", "\"rotation\":1", 1),
                "rotation",
            ),
            (good[..good.len() / 2].to_string(), "malformed"),
            ("{\"hello\":1}".to_string(), "malformed"),
            (
                good.replace(FORMAT, "something-else"),
                "not an episode file",
            ),
        ];
        for (text, needle) in cases {
            let err = EpisodeSet::from_json(&text).unwrap_err();
            assert!(err.contains(needle), "expected '{needle}' in: {err}");
        }
        // A target from another room type.
        let other = good.replacen("\"target\":\"Toaster\"", "\"target\":\"Pillow\"", 1);
        assert_ne!(other, good, "the set has a Toaster episode to change");
        assert!(EpisodeSet::from_json(&other)
            .unwrap_err()
            .contains("not a target in"));
    }
}
