//! A scene plus its pose graph: transitions of every state under the 5 movement actions,
//! which target instances each state sees (by the visibility rule), and BFS distances.

use crate::catalog::ObjectClass;
use crate::generate::generate;
use crate::render::Frame;
use crate::rules::{apply_action, optimal_length, visible_instances, Action, Pose};
use crate::scene::{Scene, SceneId};

/// States per cell: 8 headings × 2 horizons.
const PER_CELL: usize = (Pose::HEADINGS * Pose::HORIZONS) as usize;
/// Actions that move between states (Done ends the episode instead).
pub const MOVES: [Action; 5] = [
    Action::MoveAhead,
    Action::RotateLeft,
    Action::RotateRight,
    Action::LookDown,
    Action::LookUp,
];

/// Index of a state in the graph.
pub type StateId = u32;

pub struct World {
    pub scene: Scene,
    /// Navigable cells, as (col, row), in row-major order.
    cells: Vec<(i32, i32)>,
    /// Grid cell -> index into `cells`, or -1.
    cell_of: Vec<i32>,
    /// Whether each cell is in the largest connected component (where episodes start).
    in_main: Vec<bool>,
    /// Successor of each state under each of `MOVES`.
    next: Vec<[StateId; 5]>,
    /// Visible target instances per state (CSR).
    vis_start: Vec<u32>,
    vis_ids: Vec<u16>,
    /// Classes beyond the room's targets whose visibility is also tabled (zero-shot targets),
    /// and their visible instances per state (CSR). Kept apart from the targets' table, so
    /// everything that reads [`World::visible`] (encoder labels, probes) is unchanged.
    extra_classes: Vec<ObjectClass>,
    extra_start: Vec<u32>,
    extra_ids: Vec<u16>,
}

/// State `s`'s row of a visibility table (CSR: `start[s]..start[s + 1]` into `ids`).
fn csr_row<'a>(start: &[u32], ids: &'a [u16], s: StateId) -> &'a [u16] {
    &ids[start[s as usize] as usize..start[s as usize + 1] as usize]
}

impl World {
    /// The scene `id` of the current generator version: the first attempt whose layout fits and
    /// whose every target class is visible from some reachable state.
    pub fn generate(id: SceneId) -> World {
        for attempt in 0.. {
            let Some(scene) = generate(id, attempt) else {
                continue;
            };
            let world = World::build(scene);
            let main_cells = world.in_main.iter().filter(|&&m| m).count();
            let enough_floor = main_cells * 3 >= world.cells.len() * 2 && main_cells >= 12;
            if enough_floor
                && id
                    .room
                    .targets()
                    .iter()
                    .all(|&t| world.reachable_visible(t))
            {
                return world;
            }
        }
        unreachable!()
    }

    /// The scene `id` as [`World::generate`] makes it, with the visibility of every zero-shot
    /// target class tabled too ([`ObjectClass::is_zero_shot_target`]).
    pub fn generate_zero_shot(id: SceneId) -> World {
        World::generate(id).with_visibility_of(&ObjectClass::zero_shot_targets())
    }

    /// Builds the pose graph and visibility table of a scene (renders every state that has a
    /// target instance within reach).
    pub fn build(scene: Scene) -> World {
        let mut cells = Vec::new();
        let mut cell_of = vec![-1i32; scene.cols * scene.rows];
        for row in 0..scene.rows {
            for col in 0..scene.cols {
                if scene.navigable[row * scene.cols + col] {
                    cell_of[row * scene.cols + col] = cells.len() as i32;
                    cells.push((col as i32, row as i32));
                }
            }
        }
        let mut world = World {
            scene,
            cells,
            cell_of,
            in_main: Vec::new(),
            next: Vec::new(),
            vis_start: Vec::new(),
            vis_ids: Vec::new(),
            extra_classes: Vec::new(),
            extra_start: Vec::new(),
            extra_ids: Vec::new(),
        };
        let n = world.state_count();
        let mut next = Vec::with_capacity(n);
        for s in 0..n as StateId {
            let pose = world.pose(s);
            let mut row = [0; 5];
            for (k, &a) in MOVES.iter().enumerate() {
                let (p, _) = apply_action(&world.scene, pose, a);
                row[k] = world.state(p).expect("moves stay on navigable cells");
            }
            next.push(row);
        }
        world.next = next;
        world.in_main = world.main_component();
        (world.vis_start, world.vis_ids) = world.visibility_table(world.scene.id.room.targets());
        world
    }

    /// The same world with the visibility of `classes` tabled too (those that are not already
    /// the room's targets), so that they can be episode targets: zero-shot episodes ask for
    /// classes the agent was never trained to find.
    pub fn with_visibility_of(mut self, classes: &[ObjectClass]) -> World {
        let targets = self.scene.id.room.targets();
        self.extra_classes = classes
            .iter()
            .copied()
            .filter(|c| !targets.contains(c))
            .collect();
        (self.extra_start, self.extra_ids) = self.visibility_table(&self.extra_classes);
        self
    }

    /// The visible instances of `classes` from every state, by the visibility rule (CSR).
    fn visibility_table(&self, classes: &[ObjectClass]) -> (Vec<u32>, Vec<u16>) {
        let n = self.state_count();
        let mut frame = Frame::default();
        let mut start = Vec::with_capacity(n + 1);
        let mut ids = Vec::new();
        for s in 0..n as StateId {
            start.push(ids.len() as u32);
            ids.extend(visible_instances(
                &self.scene,
                self.pose(s),
                classes,
                &mut frame,
            ));
        }
        start.push(ids.len() as u32);
        (start, ids)
    }

    /// Whether the visibility of `class` is tabled: a room target, or a class added by
    /// [`World::with_visibility_of`].
    pub fn tables(&self, class: ObjectClass) -> bool {
        self.scene.id.room.targets().contains(&class) || self.extra_classes.contains(&class)
    }

    pub fn state_count(&self) -> usize {
        self.cells.len() * PER_CELL
    }

    pub fn pose(&self, s: StateId) -> Pose {
        let (col, row) = self.cells[s as usize / PER_CELL];
        let k = s as usize % PER_CELL;
        Pose {
            col,
            row,
            heading: (k / 2) as u8,
            horizon: (k % 2) as u8,
        }
    }

    pub fn state(&self, p: Pose) -> Option<StateId> {
        if p.heading >= Pose::HEADINGS
            || p.horizon >= Pose::HORIZONS
            || !self.scene.is_navigable(p.col, p.row)
        {
            return None;
        }
        let cell = self.cell_of[p.row as usize * self.scene.cols + p.col as usize];
        Some((cell as usize * PER_CELL + p.heading as usize * 2 + p.horizon as usize) as StateId)
    }

    pub fn successor(&self, s: StateId, move_index: usize) -> StateId {
        self.next[s as usize][move_index]
    }

    /// The state a movement action leads to (the precomputed [`apply_action`]).
    ///
    /// [`apply_action`]: crate::rules::apply_action
    pub fn move_state(&self, s: StateId, action: Action) -> StateId {
        let k = MOVES
            .iter()
            .position(|&m| m == action)
            .expect("a movement action, not Done");
        self.successor(s, k)
    }

    /// Target instances visible from a state.
    pub fn visible(&self, s: StateId) -> &[u16] {
        csr_row(&self.vis_start, &self.vis_ids, s)
    }

    /// Whether an instance of `class` is visible from a state (false for a class whose
    /// visibility is not tabled: see [`World::tables`]).
    pub fn sees(&self, s: StateId, class: ObjectClass) -> bool {
        let is_class = |&id: &u16| self.scene.instance(id).is_some_and(|i| i.class == class);
        if self.extra_classes.contains(&class) {
            csr_row(&self.extra_start, &self.extra_ids, s)
                .iter()
                .any(is_class)
        } else {
            self.visible(s).iter().any(is_class)
        }
    }

    /// Cells where episodes may start (the largest connected component), row-major.
    pub fn start_cells(&self) -> Vec<(i32, i32)> {
        self.cells
            .iter()
            .zip(&self.in_main)
            .filter(|(_, &m)| m)
            .map(|(&c, _)| c)
            .collect()
    }

    pub fn is_start_cell(&self, col: i32, row: i32) -> bool {
        self.scene.is_navigable(col, row)
            && self.in_main[self.cell_of[row as usize * self.scene.cols + col as usize] as usize]
    }

    /// BFS distance (in movement actions) from every state to the nearest state that sees
    /// `class`; `u32::MAX` where none is reachable.
    pub fn distances_to(&self, class: ObjectClass) -> Vec<u32> {
        assert!(
            self.tables(class),
            "{} is neither a target of {} nor tabled by World::with_visibility_of",
            class.name(),
            self.scene.id
        );
        let n = self.state_count();
        // Reverse adjacency, CSR.
        let mut indeg = vec![0u32; n + 1];
        for row in &self.next {
            for &t in row {
                indeg[t as usize + 1] += 1;
            }
        }
        for i in 0..n {
            indeg[i + 1] += indeg[i];
        }
        let mut fill = indeg.clone();
        let mut prev = vec![0 as StateId; indeg[n] as usize];
        for (s, row) in self.next.iter().enumerate() {
            for &t in row {
                prev[fill[t as usize] as usize] = s as StateId;
                fill[t as usize] += 1;
            }
        }
        let mut dist = vec![u32::MAX; n];
        let mut queue = std::collections::VecDeque::new();
        for s in 0..n as StateId {
            if self.sees(s, class) {
                dist[s as usize] = 0;
                queue.push_back(s);
            }
        }
        while let Some(s) = queue.pop_front() {
            let d = dist[s as usize] + 1;
            for &p in &prev[indeg[s as usize] as usize..indeg[s as usize + 1] as usize] {
                if dist[p as usize] == u32::MAX {
                    dist[p as usize] = d;
                    queue.push_back(p);
                }
            }
        }
        dist
    }

    /// SAVN's optimal episode length L from `start` to `class` (Done included), if reachable.
    pub fn optimal_length(&self, start: Pose, class: ObjectClass) -> Option<u32> {
        let s = self.state(start)?;
        let d = self.distances_to(class)[s as usize];
        (d != u32::MAX).then(|| optimal_length(d))
    }

    /// Whether some state of the main component sees an instance of `class`.
    pub fn reachable_visible(&self, class: ObjectClass) -> bool {
        (0..self.state_count() as StateId)
            .any(|s| self.in_main[s as usize / PER_CELL] && self.sees(s, class))
    }

    fn main_component(&self) -> Vec<bool> {
        let mut comp = vec![usize::MAX; self.cells.len()];
        let mut sizes = Vec::new();
        for start in 0..self.cells.len() {
            if comp[start] != usize::MAX {
                continue;
            }
            let id = sizes.len();
            let mut stack = vec![start];
            comp[start] = id;
            let mut size = 0;
            while let Some(c) = stack.pop() {
                size += 1;
                for s in c * PER_CELL..(c + 1) * PER_CELL {
                    let t = self.next[s][0] as usize / PER_CELL;
                    if comp[t] == usize::MAX {
                        comp[t] = id;
                        stack.push(t);
                    }
                }
            }
            sizes.push(size);
        }
        let best = (0..sizes.len())
            .max_by_key(|&i| (sizes[i], usize::MAX - i))
            .unwrap_or(0);
        comp.iter().map(|&c| c == best).collect()
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::catalog::{ObjectClass, RoomType};
    use crate::rules::visible_instances;
    use crate::scene::{faces, Instance, Part, Rect, Split};
    use crate::testutil::worlds;
    use proptest::prelude::*;
    use std::collections::HashMap;
    use std::sync::Arc;

    /// A small room with blocked cells and one toaster standing on a pedestal.
    fn small_world(
        cols: usize,
        rows: usize,
        blocked: &[usize],
        tx: f32,
        tz: f32,
        ty: f32,
    ) -> World {
        let (w, d) = (cols as f32 * 0.25, rows as f32 * 0.25);
        let mut navigable = vec![true; cols * rows];
        for &b in blocked {
            navigable[b % (cols * rows)] = false;
        }
        let toaster = Rect::new(tx, tz, tx + 0.25, tz + 0.2);
        let scene = Scene {
            id: SceneId::new(RoomType::Kitchen, 1).unwrap(),
            width: w,
            depth: d,
            cols,
            rows,
            instances: vec![
                Instance {
                    id: 1,
                    class: ObjectClass::Toaster,
                    footprint: toaster,
                    blocks: false,
                    colour: [200, 0, 0],
                },
                Instance {
                    id: 2,
                    class: ObjectClass::Wall,
                    footprint: Rect::new(0.0, 0.0, 0.0, 0.0),
                    blocks: false,
                    colour: [9, 9, 9],
                },
            ],
            parts: vec![
                Part {
                    min: [tx, ty, tz],
                    max: [tx + 0.25, ty + 0.2, tz + 0.2],
                    colour: [200, 0, 0],
                    faces: faces::ALL,
                    instance: 1,
                },
                // A wall segment that occludes from some directions.
                Part {
                    min: [w * 0.5, 0.0, d * 0.4],
                    max: [w * 0.5 + 0.05, 2.0, d * 0.6],
                    colour: [9, 9, 9],
                    faces: faces::ALL,
                    instance: 2,
                },
            ],
            navigable,
        };
        World::build(scene)
    }

    /// Fewest actions to a pose that sees the toaster, by trying every action sequence up to
    /// `limit` long (visibility by the rule function itself, cached per pose).
    fn brute_force(world: &World, start: Pose, limit: u32) -> Option<u32> {
        let mut cache: HashMap<Pose, bool> = HashMap::new();
        let mut frame = Frame::default();
        let mut sees = |p: Pose| {
            *cache.entry(p).or_insert_with(|| {
                !visible_instances(&world.scene, p, &[ObjectClass::Toaster], &mut frame).is_empty()
            })
        };
        fn search(world: &World, p: Pose, depth: u32, sees: &mut dyn FnMut(Pose) -> bool) -> bool {
            if sees(p) {
                return true;
            }
            depth > 0
                && MOVES
                    .iter()
                    .any(|&a| search(world, apply_action(&world.scene, p, a).0, depth - 1, sees))
        }
        (0..=limit).find(|&d| search(world, start, d, &mut sees))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn bfs_equals_brute_force(
            cols in 4usize..8, rows in 4usize..8,
            blocked in proptest::collection::vec(0usize..64, 0..10),
            fx in 0.0f32..1.0, fz in 0.0f32..1.0, ty in 0.0f32..1.2,
            starts in proptest::collection::vec((0usize..64, 0u8..8), 3),
        ) {
            let world = small_world(cols, rows, &blocked, fx * (cols as f32 * 0.25 - 0.25), fz * (rows as f32 * 0.25 - 0.2), ty);
            let dist = world.distances_to(ObjectClass::Toaster);
            let limit = 5;
            for (cell, heading) in starts {
                let (col, row) = ((cell % cols) as i32, ((cell / cols) % rows) as i32);
                let start = Pose { col, row, heading, horizon: 0 };
                let Some(s) = world.state(start) else { continue };
                let bfs = dist[s as usize];
                let brute = brute_force(&world, start, limit);
                if bfs <= limit {
                    prop_assert_eq!(brute, Some(bfs));
                } else {
                    prop_assert_eq!(brute, None);
                }
            }
        }
    }

    #[test]
    fn every_scene_is_deterministic_and_complete() {
        use rayon::prelude::*;
        let ids: Vec<SceneId> = [Split::Train, Split::Val, Split::Test]
            .into_iter()
            .flat_map(SceneId::all_in)
            .collect();
        assert_eq!(ids.len(), 120);
        let committed: std::collections::BTreeMap<String, String> =
            serde_json::from_str(include_str!("../../data/scene_fingerprints.json")).unwrap();
        let results: Vec<(SceneId, u64, bool)> = ids
            .par_iter()
            .map(|&id| {
                let w = World::generate(id);
                let again = World::generate(id);
                assert_eq!(
                    w.scene.fingerprint(),
                    again.scene.fingerprint(),
                    "{id} is not deterministic"
                );
                let ok = id.room.targets().iter().all(|&t| w.reachable_visible(t));
                (id, w.scene.fingerprint(), ok)
            })
            .collect();
        for (id, fp, ok) in results {
            assert!(
                ok,
                "{id}: some target is not visible from any reachable pose"
            );
            assert_eq!(
                committed.get(&id.to_string()),
                Some(&format!("{fp:016x}")),
                "{id} changed: bump GENERATOR_VERSION and regenerate data (see README)"
            );
        }
    }

    #[test]
    fn rooms_hold_their_furniture_and_cooccurrences() {
        use ObjectClass::*;
        let all: Vec<&Arc<World>> = [Split::Val, Split::Test]
            .iter()
            .flat_map(|&s| worlds(s).iter())
            .collect();
        // Whether the instance `ia` stands within `m` metres of some instance of class `b`.
        let near_one = |w: &World, ia: &crate::scene::Instance, b: ObjectClass, m: f32| {
            w.scene.instances_of(b).any(|ib| {
                let r = ib.footprint;
                let f = ia.footprint;
                // Distance between the two rectangles.
                let dx = (r.x0 - f.x1).max(f.x0 - r.x1).max(0.0);
                let dz = (r.z0 - f.z1).max(f.z0 - r.z1).max(0.0);
                (dx * dx + dz * dz).sqrt() <= m
            })
        };
        let near = |w: &World, a: ObjectClass, b: ObjectClass, m: f32| {
            w.scene.instances_of(a).all(|ia| near_one(w, ia, b, m))
        };
        for w in all {
            let has = |c: ObjectClass| w.scene.instances_of(c).next().is_some();
            let room = w.scene.id.room;
            let furniture: &[ObjectClass] = match room {
                RoomType::Kitchen => &[Fridge, CounterTop, Stove, KitchenSink],
                RoomType::LivingRoom => &[Sofa, TvStand, Television],
                RoomType::Bedroom => &[Bed, Nightstand],
                RoomType::Bathroom => &[Toilet, Vanity, Sink],
            };
            for &c in furniture
                .iter()
                .chain(room.targets())
                .chain(&[Door, LightSwitch])
            {
                assert!(has(c), "{} lacks {}", w.scene.id, c.name());
            }
            assert!(
                near(w, LightSwitch, Door, 0.35),
                "{}: switch not beside the door",
                w.scene.id
            );
            match room {
                RoomType::Kitchen => {
                    assert!(
                        near(w, Toaster, Fridge, 2.0) && near(w, CoffeeMachine, Fridge, 2.0),
                        "{}: toaster/coffee far from fridge",
                        w.scene.id
                    );
                    assert!(
                        near(w, Toaster, CounterTop, 0.0),
                        "{}: toaster not on a counter",
                        w.scene.id
                    );
                }
                RoomType::LivingRoom => assert!(
                    near(w, Television, TvStand, 0.0) && near(w, Pillow, Sofa, 0.0),
                    "{}",
                    w.scene.id
                ),
                RoomType::Bedroom => assert!(
                    near(w, AlarmClock, Bed, 1.6) && near(w, Lamp, Nightstand, 0.0),
                    "{}: clock/lamp not by the bed",
                    w.scene.id
                ),
                RoomType::Bathroom => {
                    assert!(
                        near(w, ToiletPaper, Toilet, 0.5),
                        "{}: paper not by the toilet",
                        w.scene.id
                    );
                    assert!(
                        w.scene
                            .instances_of(SoapBottle)
                            .all(|s| near_one(w, s, Sink, 0.6) || near_one(w, s, Bathtub, 0.0)),
                        "{}: soap not by sink or tub",
                        w.scene.id
                    );
                }
            }
        }
    }

    #[test]
    fn moves_are_reversible_on_the_grid() {
        // MoveAhead then two U-turns back: the graph is symmetric, as corner-cutting is symmetric.
        for w in worlds(Split::Test).iter().take(4) {
            for s in 0..w.state_count() as StateId {
                let t = w.successor(s, 0);
                if t != s {
                    let mut u = t;
                    for _ in 0..4 {
                        u = w.successor(u, 2);
                    }
                    assert_eq!(w.pose(w.successor(u, 0)).col, w.pose(s).col);
                    assert_eq!(w.pose(w.successor(u, 0)).row, w.pose(s).row);
                }
            }
        }
    }
}
