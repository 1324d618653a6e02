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
        let targets = world.scene.id.room.targets();
        let mut frame = Frame::default();
        let mut vis_start = Vec::with_capacity(n + 1);
        let mut vis_ids = Vec::new();
        for s in 0..n as StateId {
            vis_start.push(vis_ids.len() as u32);
            vis_ids.extend(visible_instances(
                &world.scene,
                world.pose(s),
                targets,
                &mut frame,
            ));
        }
        vis_start.push(vis_ids.len() as u32);
        world.vis_start = vis_start;
        world.vis_ids = vis_ids;
        world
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

    /// Target instances visible from a state.
    pub fn visible(&self, s: StateId) -> &[u16] {
        &self.vis_ids[self.vis_start[s as usize] as usize..self.vis_start[s as usize + 1] as usize]
    }

    /// Whether an instance of `class` is visible from a state.
    pub fn sees(&self, s: StateId, class: ObjectClass) -> bool {
        self.visible(s)
            .iter()
            .any(|&id| self.scene.instance(id).is_some_and(|i| i.class == class))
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
