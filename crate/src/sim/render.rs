//! Software rasteriser: egocentric RGB, per-pixel instance id and depth of a scene's boxes.
//!
//! Bit-identical natively and in wasm (SPEC §7): only IEEE `+ - * /` and `sqrt` on `f32`, exact
//! sine/cosine tables for the 45° headings and the 30° pitch, and a fixed drawing order.

use crate::catalog::ObjectClass;
use crate::scene::{faces, Scene, CAMERA_HEIGHT};

/// sin/cos of the 8 headings (0 = +z, clockwise seen from above: 2 = +x).
const HEADING_SIN_COS: [(f32, f32); 8] = {
    let r = std::f32::consts::FRAC_1_SQRT_2;
    [
        (0.0, 1.0),
        (r, r),
        (1.0, 0.0),
        (r, -r),
        (0.0, -1.0),
        (-r, -r),
        (-1.0, 0.0),
        (-r, r),
    ]
};

/// sin/cos of the camera pitch per horizon index: 0° and 30° down (SAVN's offline data).
const PITCH_SIN_COS: [(f32, f32); 2] = [(0.0, 1.0), (0.5, 0.866_025_4)];

const NEAR: f32 = 0.05;

/// Shading per face orientation: a fixed light from above and the +x/+z side, so shapes read.
fn face_shade(face: u8) -> f32 {
    match face {
        faces::POS_Y => 1.0,
        faces::NEG_Y => 0.62,
        faces::POS_X => 0.84,
        faces::NEG_X => 0.7,
        faces::POS_Z => 0.92,
        _ => 0.77,
    }
}

/// Corner indices (bit 0 = x max, bit 1 = y max, bit 2 = z max) of each face, in cyclic order.
const FACE_CORNERS: [(u8, [usize; 4]); 6] = [
    (faces::NEG_X, [0, 2, 6, 4]),
    (faces::POS_X, [1, 3, 7, 5]),
    (faces::NEG_Y, [0, 1, 5, 4]),
    (faces::POS_Y, [2, 3, 7, 6]),
    (faces::NEG_Z, [0, 1, 3, 2]),
    (faces::POS_Z, [4, 5, 7, 6]),
];

/// A pinhole camera: 90° horizontal field of view, square frames (SPEC §2).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: [f32; 3],
    right: [f32; 3],
    up: [f32; 3],
    forward: [f32; 3],
}

impl Camera {
    /// Camera at floor position (x, z), heading index 0..8 and horizon index 0..2.
    pub fn new(x: f32, z: f32, heading: u8, horizon: u8) -> Camera {
        let (s, c) = HEADING_SIN_COS[heading as usize % 8];
        let (sp, cp) = PITCH_SIN_COS[horizon as usize % 2];
        Camera {
            eye: [x, CAMERA_HEIGHT, z],
            right: [c, 0.0, -s],
            up: [s * sp, cp, c * sp],
            forward: [s * cp, -sp, c * cp],
        }
    }

    fn view_coords(&self, p: [f32; 3]) -> [f32; 3] {
        let d = [p[0] - self.eye[0], p[1] - self.eye[1], p[2] - self.eye[2]];
        let dot = |v: [f32; 3]| d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
        [dot(self.right), dot(self.up), dot(self.forward)]
    }
}

/// What a render produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channels {
    /// RGB, instance and depth.
    All,
    /// Instance ids only, floor and ceiling skipped (they can occlude nothing above the floor).
    Instances,
}

/// Output buffers, reused between renders.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub size: usize,
    /// Row-major RGB, 3 bytes per pixel, row 0 at the top.
    pub rgb: Vec<u8>,
    /// Instance id per pixel (0 = nothing).
    pub instance: Vec<u16>,
    /// Distance along the view axis in metres (0 where nothing was drawn).
    pub depth: Vec<f32>,
}

impl Frame {
    pub fn new(size: usize) -> Frame {
        Frame {
            size,
            rgb: vec![0; size * size * 3],
            instance: vec![0; size * size],
            depth: vec![0.0; size * size],
        }
    }

    /// Pixel count of every instance id in the frame, indexed by id.
    pub fn instance_pixel_counts(&self, n_instances: usize) -> Vec<u32> {
        let mut counts = vec![0u32; n_instances + 1];
        for &id in &self.instance {
            if let Some(c) = counts.get_mut(id as usize) {
                *c += 1;
            }
        }
        counts
    }
}

#[derive(Clone, Copy)]
struct Vert {
    x: f32,
    y: f32,
    iz: f32,
}

/// Renders `scene` from `cam` into `out` (resized to `size` if needed).
pub fn render(scene: &Scene, cam: &Camera, size: usize, channels: Channels, out: &mut Frame) {
    if out.size != size || out.instance.len() != size * size {
        *out = Frame::new(size);
    }
    let want_rgb = channels == Channels::All;
    out.instance.fill(0);
    // `depth` holds 1/z while drawing (0 = infinitely far), converted at the end.
    out.depth.fill(0.0);
    if want_rgb {
        out.rgb.fill(0);
    }
    let half = size as f32 * 0.5;
    let focal = half; // tan(45°) = 1
    let skip = |inst: u16| {
        channels == Channels::Instances
            && scene
                .instance(inst)
                .is_some_and(|i| matches!(i.class, ObjectClass::Floor | ObjectClass::Ceiling))
    };
    let mut cam_corners = [[0f32; 3]; 8];
    for part in &scene.parts {
        if skip(part.instance) {
            continue;
        }
        let (mn, mx) = (part.min, part.max);
        for (i, c) in cam_corners.iter_mut().enumerate() {
            let p = [
                if i & 1 != 0 { mx[0] } else { mn[0] },
                if i & 2 != 0 { mx[1] } else { mn[1] },
                if i & 4 != 0 { mx[2] } else { mn[2] },
            ];
            *c = cam.view_coords(p);
        }
        if outside_frustum(&cam_corners) {
            continue;
        }
        let e = cam.eye;
        for &(face, idx) in &FACE_CORNERS {
            if part.faces & face == 0 {
                continue;
            }
            let facing = match face {
                faces::NEG_X => e[0] < mn[0],
                faces::POS_X => e[0] > mx[0],
                faces::NEG_Y => e[1] < mn[1],
                faces::POS_Y => e[1] > mx[1],
                faces::NEG_Z => e[2] < mn[2],
                _ => e[2] > mx[2],
            };
            if !facing {
                continue;
            }
            let shade = face_shade(face);
            let colour = [
                (part.colour[0] as f32 * shade) as u8,
                (part.colour[1] as f32 * shade) as u8,
                (part.colour[2] as f32 * shade) as u8,
            ];
            let quad = [
                cam_corners[idx[0]],
                cam_corners[idx[1]],
                cam_corners[idx[2]],
                cam_corners[idx[3]],
            ];
            let mut poly = [[0f32; 3]; 8];
            let n = clip_near(&quad, &mut poly);
            if n < 3 {
                continue;
            }
            let mut verts = [Vert {
                x: 0.0,
                y: 0.0,
                iz: 0.0,
            }; 8];
            for k in 0..n {
                let p = poly[k];
                let iz = 1.0 / p[2];
                verts[k] = Vert {
                    x: half + focal * p[0] * iz,
                    y: half - focal * p[1] * iz,
                    iz,
                };
            }
            for k in 1..n - 1 {
                raster_triangle(
                    verts[0],
                    verts[k],
                    verts[k + 1],
                    size,
                    part.instance,
                    colour,
                    want_rgb,
                    out,
                );
            }
        }
    }
    if want_rgb {
        finish_rgb_and_depth(out);
    }
}

/// True when all 8 corners lie outside one frustum plane.
fn outside_frustum(c: &[[f32; 3]; 8]) -> bool {
    let all = |f: &dyn Fn(&[f32; 3]) -> bool| c.iter().all(f);
    all(&|p| p[2] < NEAR)
        || all(&|p| p[0] > p[2])
        || all(&|p| p[0] < -p[2])
        || all(&|p| p[1] > p[2])
        || all(&|p| p[1] < -p[2])
}

/// Sutherland–Hodgman clip of a quad against z >= NEAR; returns the vertex count.
fn clip_near(quad: &[[f32; 3]; 4], out: &mut [[f32; 3]; 8]) -> usize {
    let mut n = 0;
    for i in 0..4 {
        let a = quad[i];
        let b = quad[(i + 1) % 4];
        let a_in = a[2] >= NEAR;
        let b_in = b[2] >= NEAR;
        if a_in {
            out[n] = a;
            n += 1;
        }
        if a_in != b_in {
            let t = (NEAR - a[2]) / (b[2] - a[2]);
            out[n] = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, NEAR];
            n += 1;
        }
    }
    n
}

#[allow(clippy::too_many_arguments)]
fn raster_triangle(
    v0: Vert,
    v1: Vert,
    mut v2: Vert,
    size: usize,
    inst: u16,
    colour: [u8; 3],
    want_rgb: bool,
    out: &mut Frame,
) {
    let mut v1 = v1;
    let mut area = (v1.x - v0.x) * (v2.y - v0.y) - (v1.y - v0.y) * (v2.x - v0.x);
    if area.abs() < 1e-9 {
        return;
    }
    if area < 0.0 {
        std::mem::swap(&mut v1, &mut v2);
        area = -area;
    }
    let max = size as f32 - 1.0;
    let min_x = v0.x.min(v1.x).min(v2.x).floor().max(0.0);
    let max_x = v0.x.max(v1.x).max(v2.x).ceil().min(max);
    let min_y = v0.y.min(v1.y).min(v2.y).floor().max(0.0);
    let max_y = v0.y.max(v1.y).max(v2.y).ceil().min(max);
    if min_x > max_x || min_y > max_y {
        return;
    }
    let (x0, x1, y0, y1) = (
        min_x as usize,
        max_x as usize,
        min_y as usize,
        max_y as usize,
    );
    // Edge functions and their x-steps.
    let e =
        |a: Vert, b: Vert, px: f32, py: f32| (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
    let dx0 = -(v2.y - v1.y);
    let dx1 = -(v0.y - v2.y);
    let dx2 = -(v1.y - v0.y);
    let inv_area = 1.0 / area;
    let diz1 = (v1.iz - v0.iz) * inv_area;
    let diz2 = (v2.iz - v0.iz) * inv_area;
    let diz_dx = dx1 * diz1 + dx2 * diz2;
    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        let px = x0 as f32 + 0.5;
        let mut w0 = e(v1, v2, px, py);
        let mut w1 = e(v2, v0, px, py);
        let mut w2 = e(v0, v1, px, py);
        let mut iz = v0.iz + w1 * diz1 + w2 * diz2;
        let row = y * size;
        for x in x0..=x1 {
            if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                let i = row + x;
                if iz > out.depth[i] {
                    out.depth[i] = iz;
                    out.instance[i] = inst;
                    if want_rgb {
                        out.rgb[i * 3] = colour[0];
                        out.rgb[i * 3 + 1] = colour[1];
                        out.rgb[i * 3 + 2] = colour[2];
                    }
                }
            }
            w0 += dx0;
            w1 += dx1;
            w2 += dx2;
            iz += diz_dx;
        }
    }
}

/// Converts 1/z to depth and darkens colours with distance (a cheap stand-in for falloff).
fn finish_rgb_and_depth(out: &mut Frame) {
    for (i, d) in out.depth.iter_mut().enumerate() {
        if *d > 0.0 {
            let z = 1.0 / *d;
            *d = z;
            // 256ths of brightness: 1.0 near, 0.7 at 8 m and beyond.
            let k = (256.0 - (z * 9.6).min(77.0)) as u32;
            for c in &mut out.rgb[i * 3..i * 3 + 3] {
                *c = ((*c as u32 * k) >> 8) as u8;
            }
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::catalog::RoomType;
    use crate::scene::{Instance, Part, Rect, SceneId};

    fn empty_scene() -> Scene {
        Scene {
            id: SceneId::new(RoomType::Kitchen, 1).unwrap(),
            width: 4.0,
            depth: 4.0,
            cols: 16,
            rows: 16,
            instances: vec![],
            parts: vec![],
            navigable: vec![true; 256],
        }
    }

    fn add_box(s: &mut Scene, min: [f32; 3], max: [f32; 3]) -> u16 {
        let id = s.instances.len() as u16 + 1;
        s.instances.push(Instance {
            id,
            class: ObjectClass::Box,
            footprint: Rect::new(min[0], min[2], max[0], max[2]),
            blocks: true,
            colour: [200, 100, 50],
        });
        s.parts.push(Part {
            min,
            max,
            colour: [200, 100, 50],
            faces: faces::ALL,
            instance: id,
        });
        id
    }

    #[test]
    fn box_in_front_is_centred_and_at_its_depth() {
        let mut s = empty_scene();
        let id = add_box(&mut s, [1.9, 1.4, 3.0], [2.1, 1.6, 3.2]);
        let cam = Camera::new(2.0, 1.0, 0, 0);
        let mut f = Frame::new(64);
        render(&s, &cam, 64, Channels::All, &mut f);
        let centre = 32 * 64 + 32;
        assert_eq!(f.instance[centre], id);
        assert!((f.depth[centre] - 2.0).abs() < 1e-4, "{}", f.depth[centre]);
        // The box's near face spans 0.2 m at 2 m: 0.05 half-width -> 1.6 px at focal 32.
        let row: Vec<u16> = f.instance[32 * 64..33 * 64].to_vec();
        let covered = row.iter().filter(|&&v| v == id).count();
        assert!((3..=4).contains(&covered), "{covered}");
        // Nothing behind the camera is drawn.
        let cam_back = Camera::new(2.0, 1.0, 4, 0);
        render(&s, &cam_back, 64, Channels::All, &mut f);
        assert!(f.instance.iter().all(|&v| v == 0));
    }

    #[test]
    fn nearer_box_occludes_farther() {
        let mut s = empty_scene();
        let far = add_box(&mut s, [1.5, 1.0, 3.5], [2.5, 2.0, 3.6]);
        let near = add_box(&mut s, [1.9, 1.4, 2.0], [2.1, 1.6, 2.1]);
        let cam = Camera::new(2.0, 1.0, 0, 0);
        let mut f = Frame::new(64);
        render(&s, &cam, 64, Channels::Instances, &mut f);
        assert_eq!(f.instance[32 * 64 + 32], near);
        assert_eq!(f.instance[5 * 64 + 32], 0);
        // The far box spans rows 25.6..38.4, the near one 28.8..35.2.
        assert_eq!(f.instance[27 * 64 + 32], far);
    }

    #[test]
    fn pitch_down_moves_things_up_in_the_frame() {
        let mut s = empty_scene();
        let id = add_box(&mut s, [1.9, 0.0, 3.0], [2.1, 0.2, 3.2]);
        let mut f = Frame::new(64);
        render(&s, &Camera::new(2.0, 1.0, 0, 0), 64, Channels::All, &mut f);
        let rows_level: Vec<usize> = (0..64).filter(|r| f.instance[r * 64 + 32] == id).collect();
        render(&s, &Camera::new(2.0, 1.0, 0, 1), 64, Channels::All, &mut f);
        let rows_down: Vec<usize> = (0..64).filter(|r| f.instance[r * 64 + 32] == id).collect();
        assert!(!rows_level.is_empty() && !rows_down.is_empty());
        assert!(rows_down[0] < rows_level[0]);
    }

    #[test]
    fn headings_are_clockwise() {
        // Heading 2 faces +x: a box east of the camera is centred.
        let mut s = empty_scene();
        let id = add_box(&mut s, [3.0, 1.4, 0.9], [3.2, 1.6, 1.1]);
        let mut f = Frame::new(32);
        render(&s, &Camera::new(1.0, 1.0, 2, 0), 32, Channels::All, &mut f);
        assert_eq!(f.instance[16 * 32 + 16], id);
        // Heading 1 (north-east): the box is to the right of centre.
        render(&s, &Camera::new(1.0, 1.0, 1, 0), 32, Channels::All, &mut f);
        let cols: Vec<usize> = (0..32).filter(|c| f.instance[16 * 32 + c] == id).collect();
        assert!(!cols.is_empty() && cols[0] > 16, "{cols:?}");
    }
}
