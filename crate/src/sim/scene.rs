//! Scene geometry: rooms made of axis-aligned boxes, each box owned by one object instance,
//! and the navigable grid derived from the blocking footprints.
//!
//! A scene is pure data; `generate` (in `generate.rs`) builds it deterministically.

use crate::catalog::{ObjectClass, RoomType};
use serde::{Deserialize, Serialize};

/// Grid step of AI2-THOR's navigation (SPEC §2).
pub const GRID: f32 = 0.25;
/// Agent's body radius: a cell is navigable when a disc this wide around its centre is free.
/// AI2-THOR's agent capsule is 0.2 m; we use the same.
pub const AGENT_RADIUS: f32 = 0.2;
/// Camera height above the floor (SPEC §2).
pub const CAMERA_HEIGHT: f32 = 1.5;
pub const WALL_HEIGHT: f32 = 2.6;

/// Train / validation / test membership of scene indices 1..=30 (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    pub const SCENES_PER_ROOM: u32 = 30;

    pub fn scene_indices(self) -> std::ops::RangeInclusive<u32> {
        match self {
            Split::Train => 1..=20,
            Split::Val => 21..=25,
            Split::Test => 26..=30,
        }
    }

    pub fn of_index(index: u32) -> Option<Split> {
        [Split::Train, Split::Val, Split::Test]
            .into_iter()
            .find(|s| s.scene_indices().contains(&index))
    }

    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    pub fn parse(s: &str) -> Result<Split, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "train" => Ok(Split::Train),
            "val" | "valid" | "validation" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(format!("unknown split '{s}' (expected train, val or test)")),
        }
    }
}

/// A scene's identity: room type and index 1..=30.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct SceneId {
    pub room: RoomType,
    pub index: u32,
}

impl SceneId {
    pub fn new(room: RoomType, index: u32) -> Result<SceneId, String> {
        if !(1..=Split::SCENES_PER_ROOM).contains(&index) {
            return Err(format!(
                "scene index {index} out of range (expected 1..={})",
                Split::SCENES_PER_ROOM
            ));
        }
        Ok(SceneId { room, index })
    }

    /// Parses `kitchen:3`, `living_room:27`, ...
    pub fn parse(s: &str) -> Result<SceneId, String> {
        let (room, idx) = s
            .split_once(':')
            .ok_or_else(|| format!("scene '{s}' should look like ROOM:INDEX, e.g. kitchen:26"))?;
        let index = idx
            .trim()
            .parse::<u32>()
            .map_err(|_| format!("scene index '{idx}' is not a number"))?;
        SceneId::new(RoomType::parse(room)?, index)
    }

    pub fn split(self) -> Split {
        Split::of_index(self.index).expect("index validated at construction")
    }

    pub fn all_in(split: Split) -> Vec<SceneId> {
        RoomType::ALL
            .iter()
            .flat_map(|&room| {
                split
                    .scene_indices()
                    .map(move |index| SceneId { room, index })
            })
            .collect()
    }
}

impl std::fmt::Display for SceneId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.room.name(), self.index)
    }
}

/// Axis-aligned rectangle on the floor plane (x, z), metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f32,
    pub z0: f32,
    pub x1: f32,
    pub z1: f32,
}

impl Rect {
    pub fn new(x0: f32, z0: f32, x1: f32, z1: f32) -> Rect {
        Rect {
            x0: x0.min(x1),
            z0: z0.min(z1),
            x1: x0.max(x1),
            z1: z0.max(z1),
        }
    }

    pub fn width(&self) -> f32 {
        self.x1 - self.x0
    }

    pub fn depth(&self) -> f32 {
        self.z1 - self.z0
    }

    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.z0 < o.z1 && o.z0 < self.z1
    }

    pub fn grown(&self, m: f32) -> Rect {
        Rect::new(self.x0 - m, self.z0 - m, self.x1 + m, self.z1 + m)
    }

    /// Horizontal distance between the nearest points of two rectangles (0 when they overlap or
    /// touch).
    pub fn gap_to(&self, o: &Rect) -> f32 {
        let dx = (self.x0 - o.x1).max(o.x0 - self.x1).max(0.0);
        let dz = (self.z0 - o.z1).max(o.z0 - self.z1).max(0.0);
        (dx * dx + dz * dz).sqrt()
    }

    /// Horizontal distance from a point to the nearest point of the rectangle (0 inside).
    pub fn distance_to(&self, x: f32, z: f32) -> f32 {
        let dx = (self.x0 - x).max(0.0).max(x - self.x1);
        let dz = (self.z0 - z).max(0.0).max(z - self.z1);
        (dx * dx + dz * dz).sqrt()
    }
}

/// Which faces of a box exist (bit per face).
pub mod faces {
    pub const NEG_X: u8 = 1;
    pub const POS_X: u8 = 2;
    pub const NEG_Y: u8 = 4;
    pub const POS_Y: u8 = 8;
    pub const NEG_Z: u8 = 16;
    pub const POS_Z: u8 = 32;
    pub const ALL: u8 = 63;
}

/// One rendered box, owned by an instance.
#[derive(Clone, Debug)]
pub struct Part {
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub colour: [u8; 3],
    pub faces: u8,
    pub instance: u16,
}

/// One object instance: its class, floor footprint and whether it blocks movement.
#[derive(Clone, Debug)]
pub struct Instance {
    pub id: u16,
    pub class: ObjectClass,
    pub footprint: Rect,
    pub blocks: bool,
    pub colour: [u8; 3],
}

/// A generated room.
#[derive(Clone, Debug)]
pub struct Scene {
    pub id: SceneId,
    /// Interior size along x and z (metres, multiples of GRID).
    pub width: f32,
    pub depth: f32,
    pub cols: usize,
    pub rows: usize,
    /// `instances[id - 1]`; id 0 means "no instance".
    pub instances: Vec<Instance>,
    pub parts: Vec<Part>,
    /// Row-major (row = z index) navigability of cell centres.
    pub navigable: Vec<bool>,
}

impl Scene {
    pub fn instance(&self, id: u16) -> Option<&Instance> {
        (id as usize)
            .checked_sub(1)
            .and_then(|i| self.instances.get(i))
    }

    pub fn cell_centre(&self, col: usize, row: usize) -> (f32, f32) {
        ((col as f32 + 0.5) * GRID, (row as f32 + 0.5) * GRID)
    }

    pub fn is_navigable(&self, col: i32, row: i32) -> bool {
        col >= 0
            && row >= 0
            && (col as usize) < self.cols
            && (row as usize) < self.rows
            && self.navigable[row as usize * self.cols + col as usize]
    }

    /// Instances of a class, in id order.
    pub fn instances_of(&self, class: ObjectClass) -> impl Iterator<Item = &Instance> {
        self.instances.iter().filter(move |i| i.class == class)
    }

    /// Recomputes the navigable grid from walls and blocking footprints.
    pub fn compute_navigable(&mut self) {
        let mut nav = vec![false; self.cols * self.rows];
        for row in 0..self.rows {
            for col in 0..self.cols {
                let (x, z) = self.cell_centre(col, row);
                let inside = x >= AGENT_RADIUS
                    && z >= AGENT_RADIUS
                    && x <= self.width - AGENT_RADIUS
                    && z <= self.depth - AGENT_RADIUS;
                nav[row * self.cols + col] = inside
                    && self
                        .instances
                        .iter()
                        .filter(|i| i.blocks)
                        .all(|i| i.footprint.distance_to(x, z) >= AGENT_RADIUS);
            }
        }
        self.navigable = nav;
    }

    /// A stable fingerprint of everything that defines the scene.
    pub fn fingerprint(&self) -> u64 {
        let mut h = crate::rng::Fnv64::default();
        h.f32(self.width);
        h.f32(self.depth);
        for i in &self.instances {
            h.u32(i.id as u32);
            h.u32(i.class.id() as u32);
            for v in [
                i.footprint.x0,
                i.footprint.z0,
                i.footprint.x1,
                i.footprint.z1,
            ] {
                h.f32(v);
            }
            h.u32(i.blocks as u32);
        }
        for p in &self.parts {
            for v in p.min.iter().chain(p.max.iter()) {
                h.f32(*v);
            }
            h.bytes(&p.colour);
            h.bytes(&[p.faces]);
            h.u32(p.instance as u32);
        }
        for &n in &self.navigable {
            h.bytes(&[n as u8]);
        }
        h.finish()
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn splits_are_20_5_5() {
        assert_eq!(Split::Train.scene_indices().count(), 20);
        assert_eq!(Split::Val.scene_indices().count(), 5);
        assert_eq!(Split::Test.scene_indices().count(), 5);
        assert_eq!(SceneId::all_in(Split::Test).len(), 20);
        // Each split's scenes are its own: none is in another split.
        for split in [Split::Train, Split::Val, Split::Test] {
            assert!(SceneId::all_in(split).iter().all(|id| id.split() == split));
        }
        assert_eq!(Split::of_index(26), Some(Split::Test));
        assert_eq!(Split::of_index(31), None);
    }

    #[test]
    fn scene_id_parse() {
        let id = SceneId::parse("living_room:27").unwrap();
        assert_eq!(id.room, RoomType::LivingRoom);
        assert_eq!(id.index, 27);
        assert!(SceneId::parse("kitchen").is_err());
        assert!(SceneId::parse("kitchen:0").is_err());
        assert!(SceneId::parse("kitchen:x").is_err());
    }

    #[test]
    fn rect_distance() {
        let r = Rect::new(1.0, 1.0, 2.0, 2.0);
        assert_eq!(r.distance_to(1.5, 1.5), 0.0);
        assert_eq!(r.distance_to(0.0, 1.5), 1.0);
        assert!((r.distance_to(3.0, 3.0) - 2f32.sqrt()).abs() < 1e-6);
    }
}
