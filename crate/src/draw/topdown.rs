//! Top-down map for people: walls, furniture and objects coloured by class, the agent's pose and
//! view cone, a path, the start, highlighted target instances and a legend.

use crate::catalog::ObjectClass;
use crate::image::Image;
use crate::render::{render, Channels, Frame};
use crate::rules::{Pose, VISIBILITY_MAX_DISTANCE};
use crate::scene::{Scene, GRID};
use crate::world::World;

/// What to draw over the room.
#[derive(Clone, Debug, Default)]
pub struct MapOverlay {
    pub agent: Option<Pose>,
    pub start: Option<Pose>,
    pub path: Vec<Pose>,
    /// A second path (e.g. another agent on the same episode), drawn in another colour; its
    /// agent is drawn at the path's end.
    pub other_path: Vec<Pose>,
    pub target: Option<ObjectClass>,
    pub legend: bool,
    /// Shade the cells the agent can stand on.
    pub show_grid: bool,
}

pub const PATH_COLOUR: [u8; 3] = [220, 30, 30];
pub const OTHER_PATH_COLOUR: [u8; 3] = [30, 90, 230];

/// Map scale and margins.
struct Frame2D {
    s: f32,
    m: f32,
    depth: f32,
}

impl Frame2D {
    fn px(&self, x: f32, z: f32) -> (f32, f32) {
        (self.m + x * self.s, self.m + (self.depth - z) * self.s)
    }
}

/// Draws the map at `px_per_m` pixels per metre.
pub fn top_down(world: &World, overlay: &MapOverlay, px_per_m: f32) -> Image {
    let scene = &world.scene;
    let f = Frame2D {
        s: px_per_m,
        m: 12.0,
        depth: scene.depth,
    };
    let map_w = (scene.width * f.s + 2.0 * f.m).ceil() as usize;
    let map_h = (scene.depth * f.s + 2.0 * f.m).ceil() as usize;
    let legend_w = if overlay.legend { 150 } else { 0 };
    let mut im = Image::new(
        map_w + legend_w,
        map_h.max(if overlay.legend {
            24 + 11 * legend_classes(scene).len()
        } else {
            0
        }),
        [250, 250, 250],
    );
    // Walls, then floor.
    let (x0, y0) = f.px(0.0, scene.depth);
    let (x1, y1) = f.px(scene.width, 0.0);
    im.fill_rect(
        x0 as i64 - 6,
        y0 as i64 - 6,
        x1 as i64 + 6,
        y1 as i64 + 6,
        ObjectClass::Wall.map_colour(),
    );
    im.fill_rect(
        x0 as i64,
        y0 as i64,
        x1 as i64,
        y1 as i64,
        ObjectClass::Floor.map_colour(),
    );
    if overlay.show_grid {
        for (col, row) in world.start_cells() {
            let (cx, cz) = scene.cell_centre(col as usize, row as usize);
            let (px, py) = f.px(cx, cz);
            let h = (GRID * f.s * 0.5 - 1.0).max(1.0);
            for y in (py - h) as i64..(py + h) as i64 {
                for x in (px - h) as i64..(px + h) as i64 {
                    im.blend(x, y, [255, 255, 255], 0.45);
                }
            }
        }
    }
    // Furniture and fixtures first, targets on top.
    let order = |c: ObjectClass| -> u8 {
        match c {
            ObjectClass::Floor | ObjectClass::Wall | ObjectClass::Ceiling => 0,
            // Rugs, mats and the wall cabinets above the counter lie under everything else.
            ObjectClass::Rug | ObjectClass::BathMat | ObjectClass::Cabinet => 1,
            c if c.is_target() => 3,
            _ => 2,
        }
    };
    let mut insts: Vec<_> = scene
        .instances
        .iter()
        .filter(|i| order(i.class) > 0)
        .collect();
    insts.sort_by_key(|i| (order(i.class), i.id));
    for inst in insts {
        let r = inst.footprint;
        let (ax, ay) = f.px(r.x0, r.z1);
        let (bx, by) = f.px(r.x1, r.z0);
        let mut rect = (
            ax.floor() as i64,
            ay.floor() as i64,
            bx.ceil() as i64,
            by.ceil() as i64,
        );
        let target = inst.class.is_target() && scene.id.room.targets().contains(&inst.class);
        if target {
            // Small objects get at least 5 px so they can be seen.
            let grow = |a: i64, b: i64| {
                if b - a < 5 {
                    ((a + b) / 2 - 2, (a + b) / 2 + 3)
                } else {
                    (a, b)
                }
            };
            let (xa, xb) = grow(rect.0, rect.2);
            let (ya, yb) = grow(rect.1, rect.3);
            rect = (xa, ya, xb, yb);
        }
        let c = inst.class.map_colour();
        im.fill_rect(rect.0, rect.1, rect.2, rect.3, c);
        let edge = if target {
            [0, 0, 0]
        } else {
            [c[0] / 2, c[1] / 2, c[2] / 2]
        };
        im.stroke_rect(rect.0, rect.1, rect.2, rect.3, edge);
        if overlay.target == Some(inst.class) {
            im.stroke_rect(
                rect.0 - 3,
                rect.1 - 3,
                rect.2 + 3,
                rect.3 + 3,
                [255, 200, 0],
            );
            im.stroke_rect(rect.0 - 4, rect.1 - 4, rect.2 + 4, rect.3 + 4, [0, 0, 0]);
        }
    }
    // Paths.
    for (path, colour) in [
        (&overlay.other_path, OTHER_PATH_COLOUR),
        (&overlay.path, PATH_COLOUR),
    ] {
        for w in path.windows(2) {
            let (ax, ay) = pose_px(&f, w[0]);
            let (bx, by) = pose_px(&f, w[1]);
            im.line(ax, ay, bx, by, 3, colour);
        }
    }
    if let Some(start) = overlay.start {
        let (sx, sy) = pose_px(&f, start);
        im.fill_rect(
            sx as i64 - 5,
            sy as i64 - 5,
            sx as i64 + 5,
            sy as i64 + 5,
            [20, 160, 60],
        );
        im.stroke_rect(
            sx as i64 - 5,
            sy as i64 - 5,
            sx as i64 + 5,
            sy as i64 + 5,
            [0, 0, 0],
        );
    }
    if let Some(&other) = overlay.other_path.last() {
        draw_agent(&mut im, &f, other, OTHER_PATH_COLOUR);
    }
    if let Some(agent) = overlay.agent {
        draw_agent(&mut im, &f, agent, [200, 0, 0]);
    }
    if overlay.legend {
        let lx = map_w as i64 + 4;
        im.text(lx, 6, scene.id.room.title(), 1, [0, 0, 0]);
        for (k, class) in legend_classes(scene).into_iter().enumerate() {
            let y = 22 + 11 * k as i64;
            im.fill_rect(lx, y, lx + 8, y + 8, class.map_colour());
            im.stroke_rect(lx, y, lx + 8, y + 8, [0, 0, 0]);
            let label = class.words();
            let colour = if scene.id.room.targets().contains(&class) {
                [170, 0, 0]
            } else {
                [30, 30, 30]
            };
            im.text(lx + 12, y + 1, label, 1, colour);
        }
    }
    im
}

fn legend_classes(scene: &Scene) -> Vec<ObjectClass> {
    let mut v: Vec<ObjectClass> = scene
        .instances
        .iter()
        .map(|i| i.class)
        .filter(|c| {
            !matches!(
                c,
                ObjectClass::Floor | ObjectClass::Wall | ObjectClass::Ceiling
            )
        })
        .collect();
    v.sort();
    v.dedup();
    v
}

fn pose_px(f: &Frame2D, p: Pose) -> (f32, f32) {
    let (x, z) = p.position();
    f.px(x, z)
}

/// Agent triangle and its 90° view cone out to the 1 m visibility distance.
fn draw_agent(im: &mut Image, f: &Frame2D, p: Pose, colour: [u8; 3]) {
    let (x, z) = p.position();
    let a = (p.heading as f32) * std::f32::consts::FRAC_PI_4;
    let dir = |ang: f32, r: f32| f.px(x + ang.sin() * r, z + ang.cos() * r);
    let mut cone = vec![f.px(x, z)];
    for k in 0..=16 {
        let ang = a - std::f32::consts::FRAC_PI_4 + k as f32 * std::f32::consts::FRAC_PI_2 / 16.0;
        cone.push(dir(ang, VISIBILITY_MAX_DISTANCE));
    }
    im.fill_polygon(&cone, [255, 230, 80], 0.35);
    let tip = dir(a, 0.22);
    let l = dir(a + 2.5, 0.15);
    let r = dir(a - 2.5, 0.15);
    im.fill_polygon(&[tip, l, r], colour, 1.0);
    if p.horizon > 0 {
        let (cx, cy) = f.px(x, z);
        im.stroke_rect(
            cx as i64 - 2,
            cy as i64 - 2,
            cx as i64 + 2,
            cy as i64 + 2,
            [255, 255, 255],
        );
    }
}

/// The agent's RGB view of `pose` as an image of `size`².
pub fn egocentric(scene: &Scene, pose: Pose, size: usize, frame: &mut Frame) -> Image {
    render(scene, &pose.camera(), size, Channels::All, frame);
    Image::from_rgb(size, size, frame.rgb.clone())
}

/// A sheet for people: the map with a legend above a strip of egocentric frames taken at the
/// most central start cell, all 8 headings level, then 4 headings looking down.
pub fn scene_sheet(world: &World) -> Image {
    let scene = &world.scene;
    let cells = world.start_cells();
    let (cw, cd) = (scene.width / 2.0, scene.depth / 2.0);
    let &(col, row) = cells
        .iter()
        .min_by(|a, b| {
            let da = dist2(scene.cell_centre(a.0 as usize, a.1 as usize), (cw, cd));
            let db = dist2(scene.cell_centre(b.0 as usize, b.1 as usize), (cw, cd));
            da.partial_cmp(&db).unwrap()
        })
        .expect("a scene has start cells");
    let poses: Vec<Pose> = (0..8)
        .map(|h| Pose {
            col,
            row,
            heading: h,
            horizon: 0,
        })
        .chain((0..8).step_by(2).map(|h| Pose {
            col,
            row,
            heading: h,
            horizon: 1,
        }))
        .collect();
    let overlay = MapOverlay {
        agent: Some(poses[0]),
        legend: true,
        show_grid: true,
        ..Default::default()
    };
    let map = top_down(world, &overlay, 80.0);
    let size = 160;
    let per_row = 6;
    let rows = poses.len().div_ceil(per_row);
    let strip_w = per_row * (size + 6) + 6;
    let width = map.width.max(strip_w);
    let title_h = 22;
    let height = title_h + map.height + 8 + rows * (size + 20);
    let mut sheet = Image::new(width, height, [255, 255, 255]);
    let title = format!(
        "{}  ({:.2} x {:.2} m, generator v{})",
        scene.id,
        scene.width,
        scene.depth,
        crate::generate::GENERATOR_VERSION
    );
    sheet.text(6, 6, &title, 2, [0, 0, 0]);
    sheet.blit(&map, 0, title_h as i64);
    let mut frame = Frame::default();
    for (k, &p) in poses.iter().enumerate() {
        let x = 6 + (k % per_row) * (size + 6);
        let y = title_h + map.height + 8 + (k / per_row) * (size + 20);
        let view = egocentric(scene, p, size, &mut frame);
        sheet.blit(&view, x as i64, y as i64);
        let label = format!("rot {} hor {}", p.rotation_degrees(), p.horizon_degrees());
        sheet.text(x as i64, (y + size + 4) as i64, &label, 1, [0, 0, 0]);
    }
    sheet
}

fn dist2(a: (f32, f32), b: (f32, f32)) -> f32 {
    (a.0 - b.0) * (a.0 - b.0) + (a.1 - b.1) * (a.1 - b.1)
}
