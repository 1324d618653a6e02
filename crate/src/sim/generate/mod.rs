//! The procedural scene generator (SPEC §2): 30 rooms per room type, deterministic from
//! (room type, index, generator version), with real-room furniture and the co-occurrence
//! placements the paper's attention units exploit (toaster and coffee machine on the counter by
//! the fridge, the TV on its stand facing the sofa, the alarm clock by the bed, the soap by the
//! sink or bathtub, the toilet paper by the toilet, the light switch beside the door).
//!
//! `generate` may reject an attempt (something did not fit); `World::generate` retries with the
//! next attempt number until the scene also passes the render-based reachability check.
//!
//! This file holds the `Builder` and its placement helpers (walls, floor, corners, surfaces,
//! the local frame of a piece of furniture); `structure` the room's shell and wall fixtures,
//! `objects` the small and standing objects, `furniture` the furniture, and one file per room
//! type its layout. Every random draw happens in the order it always did: the committed scene
//! fingerprints (`world::tests::every_scene_is_deterministic_and_complete`) and the episode
//! regeneration test check it.

// Geometry builders take boxes as several coordinates; bundling them would not read better.
#![allow(clippy::too_many_arguments)]

use crate::catalog::{ObjectClass, RoomType};
use crate::rng::Rng;
use crate::scene::{faces, Instance, Part, Rect, Scene, SceneId, GRID, WALL_HEIGHT};

mod bathroom;
mod bedroom;
mod furniture;
mod kitchen;
mod living_room;
mod objects;
mod structure;

/// Bumped whenever generated scenes change; episode files and weights record it.
pub const GENERATOR_VERSION: u32 = 1;

/// Which wall; also the direction furniture placed against it faces (into the room).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    South, // z = 0, faces +z
    North, // z = depth, faces -z
    West,  // x = 0, faces +x
    East,  // x = width, faces -x
}

const SIDES: [Side; 4] = [Side::South, Side::North, Side::West, Side::East];

impl Side {
    fn opposite(self) -> Side {
        match self {
            Side::South => Side::North,
            Side::North => Side::South,
            Side::West => Side::East,
            Side::East => Side::West,
        }
    }

    fn adjacent(self) -> [Side; 2] {
        match self {
            Side::South | Side::North => [Side::West, Side::East],
            Side::West | Side::East => [Side::South, Side::North],
        }
    }
}

/// A flat top other objects can stand on.
struct Surface {
    area: Rect,
    y: f32,
    used: Vec<Rect>,
    class: ObjectClass,
}

struct Builder {
    rng: Rng,
    scene: Scene,
    /// Footprints no other floor furniture may overlap (furniture plus door clearance).
    taken: Vec<Rect>,
    surfaces: Vec<Surface>,
    /// Spans along each wall already used by wall fixtures (door, windows, paintings).
    wall_spans: Vec<(Side, f32, f32)>,
    door: (Side, f32, f32),
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

fn jitter(rng: &mut Rng, base: [u8; 3], amount: f32) -> [u8; 3] {
    let k = rng.range(1.0 - amount, 1.0 + amount);
    let mut out = [0u8; 3];
    for (o, &c) in out.iter_mut().zip(base.iter()) {
        let v = c as f32 * k * rng.range(0.94, 1.06);
        *o = v.clamp(0.0, 255.0) as u8;
    }
    out
}

fn darker(c: [u8; 3], k: f32) -> [u8; 3] {
    [
        (c[0] as f32 * k) as u8,
        (c[1] as f32 * k) as u8,
        (c[2] as f32 * k) as u8,
    ]
}

/// Snaps a length to the grid so room sizes are multiples of 0.25 m.
fn snap(v: f32) -> f32 {
    (v / GRID).round() * GRID
}

/// A piece's local frame: its instance, its footprint and the side it faces. Boxes in it are
/// fractions `a` across the width and `b` from the back (the wall side) to the front, and
/// heights `y` in metres.
#[derive(Clone, Copy)]
struct Local {
    inst: u16,
    r: Rect,
    facing: Side,
}

impl Local {
    fn new(inst: u16, r: Rect, facing: Side) -> Local {
        Local { inst, r, facing }
    }
}

/// One box of a piece in its local frame: `(a0, a1), (b0, b1), (y0, y1)` and its colour.
type LocalBox = ((f32, f32), (f32, f32), (f32, f32), [u8; 3]);

/// The floor rectangle under a box.
fn footprint(min: [f32; 3], max: [f32; 3]) -> Rect {
    Rect::new(min[0], min[2], max[0], max[2])
}

impl Builder {
    fn new(id: SceneId, attempt: u32) -> Builder {
        let mut rng = Rng::derived(
            GENERATOR_VERSION as u64,
            &[id.room.index() as u64, id.index as u64, attempt as u64],
        );
        let (w, d) = match id.room {
            RoomType::Kitchen => (rng.range(3.75, 5.75), rng.range(3.75, 6.0)),
            RoomType::LivingRoom => (rng.range(4.75, 7.5), rng.range(4.75, 7.75)),
            RoomType::Bedroom => (rng.range(3.75, 5.5), rng.range(3.75, 5.75)),
            RoomType::Bathroom => (rng.range(2.5, 3.5), rng.range(2.75, 4.0)),
        };
        let (width, depth) = (snap(w), snap(d));
        let cols = (width / GRID).round() as usize;
        let rows = (depth / GRID).round() as usize;
        Builder {
            rng,
            scene: Scene {
                id,
                width,
                depth,
                cols,
                rows,
                instances: Vec::new(),
                parts: Vec::new(),
                navigable: Vec::new(),
            },
            taken: Vec::new(),
            surfaces: Vec::new(),
            wall_spans: Vec::new(),
            door: (Side::South, 0.0, 0.0),
        }
    }

    fn wall_len(&self, wall: Side) -> f32 {
        match wall {
            Side::South | Side::North => self.scene.width,
            Side::West | Side::East => self.scene.depth,
        }
    }

    /// Footprint of an item `w` wide (along the wall) and `d` deep, starting `t` along the wall.
    fn against(&self, wall: Side, t: f32, w: f32, d: f32) -> Rect {
        let (sw, sd) = (self.scene.width, self.scene.depth);
        match wall {
            Side::South => Rect::new(t, 0.0, t + w, d),
            Side::North => Rect::new(t, sd - d, t + w, sd),
            Side::West => Rect::new(0.0, t, d, t + w),
            Side::East => Rect::new(sw - d, t, sw, t + w),
        }
    }

    /// World box from local fractions: `a` across the width, `b` from back (wall side) to front.
    fn local(
        r: Rect,
        facing: Side,
        a0: f32,
        a1: f32,
        b0: f32,
        b1: f32,
        y0: f32,
        y1: f32,
    ) -> ([f32; 3], [f32; 3]) {
        let (xa, xb, za, zb) = match facing {
            Side::South => (
                lerp(r.x0, r.x1, a0),
                lerp(r.x0, r.x1, a1),
                lerp(r.z0, r.z1, b0),
                lerp(r.z0, r.z1, b1),
            ),
            Side::North => (
                lerp(r.x0, r.x1, a0),
                lerp(r.x0, r.x1, a1),
                lerp(r.z1, r.z0, b0),
                lerp(r.z1, r.z0, b1),
            ),
            Side::West => (
                lerp(r.x0, r.x1, b0),
                lerp(r.x0, r.x1, b1),
                lerp(r.z0, r.z1, a0),
                lerp(r.z0, r.z1, a1),
            ),
            Side::East => (
                lerp(r.x1, r.x0, b0),
                lerp(r.x1, r.x0, b1),
                lerp(r.z0, r.z1, a0),
                lerp(r.z0, r.z1, a1),
            ),
        };
        (
            [xa.min(xb), y0.min(y1), za.min(zb)],
            [xa.max(xb), y0.max(y1), za.max(zb)],
        )
    }

    /// A colour picked from a palette and varied per instance.
    fn tint(&mut self, palette: &[[u8; 3]], amount: f32) -> [u8; 3] {
        let base = *self.rng.pick(palette);
        jitter(&mut self.rng, base, amount)
    }

    fn add_instance(
        &mut self,
        class: ObjectClass,
        footprint: Rect,
        blocks: bool,
        colour: [u8; 3],
    ) -> u16 {
        let id = self.scene.instances.len() as u16 + 1;
        self.scene.instances.push(Instance {
            id,
            class,
            footprint,
            blocks,
            colour,
        });
        id
    }

    fn part(&mut self, inst: u16, min: [f32; 3], max: [f32; 3], colour: [u8; 3]) {
        self.part_faces(inst, min, max, colour, faces::ALL);
    }

    fn part_faces(&mut self, inst: u16, min: [f32; 3], max: [f32; 3], colour: [u8; 3], f: u8) {
        self.scene.parts.push(Part {
            min,
            max,
            colour,
            faces: f,
            instance: inst,
        });
    }

    /// Adds each box of `boxes`, in order, as a part of `at`'s instance.
    fn local_parts(&mut self, at: Local, boxes: &[LocalBox]) {
        for &(a, b, y, colour) in boxes {
            let (min, max) = Self::local(at.r, at.facing, a.0, a.1, b.0, b.1, y.0, y.1);
            self.part(at.inst, min, max, colour);
        }
    }

    fn inside(&self, r: &Rect) -> bool {
        r.x0 >= -1e-4
            && r.z0 >= -1e-4
            && r.x1 <= self.scene.width + 1e-4
            && r.z1 <= self.scene.depth + 1e-4
    }

    fn free(&self, r: &Rect) -> bool {
        self.inside(r) && self.taken.iter().all(|t| !t.overlaps(r))
    }

    fn wall_span_free(&self, wall: Side, t0: f32, t1: f32) -> bool {
        self.wall_spans
            .iter()
            .all(|&(w, a, b)| w != wall || t1 <= a || t0 >= b)
    }

    /// Tries random positions along the given walls for a `w`×`d` item; marks it taken.
    fn find_against(&mut self, walls: &[Side], w: f32, d: f32, gap: f32) -> Option<(Side, Rect)> {
        for _ in 0..40 {
            let wall = *self.rng.pick(walls);
            let len = self.wall_len(wall);
            if len < w + 0.1 {
                continue;
            }
            let t = self.rng.range(0.05, len - w - 0.05);
            let r = self.against(wall, t, w, d);
            if self.free(&r.grown(gap)) || (self.free(&r) && self.free_except_walls(&r, gap)) {
                self.taken.push(r);
                return Some((wall, r));
            }
        }
        None
    }

    /// Free when grown by `gap` except on the wall side (items may touch walls).
    fn free_except_walls(&self, r: &Rect, gap: f32) -> bool {
        let g = Rect::new(
            (r.x0 - gap).max(0.0),
            (r.z0 - gap).max(0.0),
            (r.x1 + gap).min(self.scene.width),
            (r.z1 + gap).min(self.scene.depth),
        );
        self.taken.iter().all(|t| !t.overlaps(&g))
    }

    /// Finds a free spot on the free floor (not touching walls), marks it taken.
    fn find_floor(&mut self, w: f32, d: f32, margin: f32, gap: f32) -> Option<Rect> {
        for _ in 0..60 {
            let x = self.rng.range(margin, self.scene.width - margin - w);
            let z = self.rng.range(margin, self.scene.depth - margin - d);
            let r = Rect::new(x, z, x + w, z + d);
            if self.free(&r.grown(gap)) {
                self.taken.push(r);
                return Some(r);
            }
        }
        None
    }

    /// Finds a spot near a corner (within `reach` of two walls).
    fn find_corner(&mut self, w: f32, d: f32) -> Option<Rect> {
        for _ in 0..40 {
            let cx = if self.rng.chance(0.5) {
                0.02
            } else {
                self.scene.width - w - 0.02
            };
            let cz = if self.rng.chance(0.5) {
                0.02
            } else {
                self.scene.depth - d - 0.02
            };
            let x = (cx + self.rng.range(-0.3, 0.3)).clamp(0.02, self.scene.width - w - 0.02);
            let z = (cz + self.rng.range(-0.3, 0.3)).clamp(0.02, self.scene.depth - d - 0.02);
            let r = Rect::new(x, z, x + w, z + d);
            if self.free_except_walls(&r, 0.05) {
                self.taken.push(r);
                return Some(r);
            }
        }
        None
    }

    fn add_surface(&mut self, area: Rect, y: f32, class: ObjectClass) -> usize {
        self.surfaces.push(Surface {
            area,
            y,
            used: Vec::new(),
            class,
        });
        self.surfaces.len() - 1
    }

    /// A free spot `w`×`d` on a surface; `near` biases it toward a point.
    fn spot_on(
        &mut self,
        surface: usize,
        w: f32,
        d: f32,
        near: Option<(f32, f32, f32)>,
    ) -> Option<Rect> {
        for _ in 0..40 {
            let s = &self.surfaces[surface];
            let a = s.area;
            if a.width() < w + 0.02 || a.depth() < d + 0.02 {
                return None;
            }
            let mut x = self.rng.range(a.x0 + 0.01, a.x1 - w - 0.01);
            let mut z = self.rng.range(a.z0 + 0.01, a.z1 - d - 0.01);
            if let Some((nx, nz, radius)) = near {
                x = (nx + self.rng.range(-radius, radius) - w / 2.0)
                    .clamp(a.x0 + 0.01, a.x1 - w - 0.01);
                z = (nz + self.rng.range(-radius, radius) - d / 2.0)
                    .clamp(a.z0 + 0.01, a.z1 - d - 0.01);
            }
            let r = Rect::new(x, z, x + w, z + d);
            if s.used.iter().all(|u| !u.overlaps(&r.grown(0.03))) {
                self.surfaces[surface].used.push(r);
                return Some(r);
            }
        }
        None
    }

    fn surfaces_of(&self, classes: &[ObjectClass]) -> Vec<usize> {
        (0..self.surfaces.len())
            .filter(|&i| classes.contains(&self.surfaces[i].class))
            .collect()
    }
}

/// Builds attempt `attempt` of a scene; `None` when this attempt's layout did not fit.
/// The caller (`World::generate`) also checks reachability and retries.
pub fn generate(id: SceneId, attempt: u32) -> Option<Scene> {
    let mut b = Builder::new(id, attempt);
    b.structure();
    match id.room {
        RoomType::Kitchen => b.kitchen()?,
        RoomType::LivingRoom => b.living_room()?,
        RoomType::Bedroom => b.bedroom()?,
        RoomType::Bathroom => b.bathroom()?,
    }
    let mut scene = b.scene;
    for &t in id.room.targets() {
        scene.instances_of(t).next()?;
    }
    scene.compute_navigable();
    Some(scene)
}
