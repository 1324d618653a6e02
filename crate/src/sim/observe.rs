//! What the agent's encoder sees and what supervises it: the egocentric RGB frame as a CHW
//! tensor, and per-cell labels of the 7×7 grid (class coverage and depth) taken from the
//! renderer's instance and depth buffers.

use crate::catalog::ObjectClass;
use crate::render::{render, Channels, Frame};
use crate::rules::Pose;
use crate::scene::Scene;

/// The grid side n_v of the paper's top convolutional map.
pub const GRID_CELLS: usize = 7;
/// Observation side: 7 cells of 16 pixels, the encoder halving it four times.
pub const OBS_SIZE: usize = 112;
pub const CELL_PIXELS: usize = OBS_SIZE / GRID_CELLS;
/// Depth is scaled by this before regression (most rooms are within 8 m).
pub const DEPTH_SCALE: f32 = 0.2;

/// Renders the agent's view and returns it as CHW floats, roughly zero-mean unit-range.
pub fn observation_chw(scene: &Scene, pose: Pose, frame: &mut Frame) -> Vec<f32> {
    render(scene, &pose.camera(), OBS_SIZE, Channels::All, frame);
    rgb_to_chw(&frame.rgb, OBS_SIZE)
}

/// HWC bytes to CHW floats in [-1, 1].
pub fn rgb_to_chw(rgb: &[u8], size: usize) -> Vec<f32> {
    let n = size * size;
    let mut out = vec![0.0; 3 * n];
    for i in 0..n {
        for c in 0..3 {
            out[c * n + i] = rgb[i * 3 + c] as f32 * (2.0 / 255.0) - 1.0;
        }
    }
    out
}

/// Per-cell supervision: which classes cover each cell — 1 when at least one of its pixels
/// shows the class, else 0 (`[49 × classes]`, row-major cells) — and each cell's mean depth
/// scaled by `DEPTH_SCALE`. Presence, not the covered fraction: a target a few pixels wide must
/// still be a positive, since a few pixels are what SAVN's visibility rule asks for.
pub fn cell_labels(scene: &Scene, frame: &Frame) -> (Vec<f32>, Vec<f32>) {
    let classes = ObjectClass::count();
    let cells = GRID_CELLS * GRID_CELLS;
    let mut cover = vec![0.0f32; cells * classes];
    let mut depth = vec![0.0f32; cells];
    let per_cell = (CELL_PIXELS * CELL_PIXELS) as f32;
    for y in 0..OBS_SIZE {
        for x in 0..OBS_SIZE {
            let cell = (y / CELL_PIXELS) * GRID_CELLS + x / CELL_PIXELS;
            let i = y * OBS_SIZE + x;
            if let Some(inst) = scene.instance(frame.instance[i]) {
                cover[cell * classes + inst.class.id()] = 1.0;
            }
            depth[cell] += frame.depth[i] * DEPTH_SCALE / per_cell;
        }
    }
    (cover, depth)
}

/// Per-cell visibility labels of a frame [49 × classes]: 1 where the cell shows a pixel of one of
/// the `visible` instances (those visible from the frame's pose by SAVN's rule, as the pose
/// graph lists them), for that instance's class.
pub fn visibility_labels(scene: &Scene, frame: &Frame, visible: &[u16]) -> Vec<f32> {
    let classes = ObjectClass::count();
    let mut out = vec![0.0f32; GRID_CELLS * GRID_CELLS * classes];
    if visible.is_empty() {
        return out;
    }
    for y in 0..OBS_SIZE {
        for x in 0..OBS_SIZE {
            let id = frame.instance[y * OBS_SIZE + x];
            if visible.contains(&id) {
                if let Some(inst) = scene.instance(id) {
                    let cell = (y / CELL_PIXELS) * GRID_CELLS + x / CELL_PIXELS;
                    out[cell * classes + inst.class.id()] = 1.0;
                }
            }
        }
    }
    out
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::scene::Split;

    /// Visibility labels: some cell is marked for a class exactly when the pose graph says an
    /// instance of it is visible from the state, and only cells the class covers are marked.
    #[test]
    fn visibility_labels_agree_with_the_pose_graph() {
        let w = &crate::testutil::worlds(Split::Test)[0];
        let classes = ObjectClass::count();
        let mut frame = Frame::default();
        let mut checked = 0;
        for s in (0..w.state_count() as u32)
            .filter(|&s| !w.visible(s).is_empty())
            .take(12)
        {
            observation_chw(&w.scene, w.pose(s), &mut frame);
            let labels = visibility_labels(&w.scene, &frame, w.visible(s));
            let (cover, _) = cell_labels(&w.scene, &frame);
            for (l, c) in labels.iter().zip(&cover) {
                assert!(
                    *l <= *c,
                    "a visibility label on a cell the class does not cover"
                );
            }
            for &class in w.scene.id.room.targets() {
                let marked = (0..GRID_CELLS * GRID_CELLS)
                    .any(|cell| labels[cell * classes + class.id()] == 1.0);
                assert_eq!(marked, w.sees(s, class), "state {s}, {}", class.name());
                checked += 1;
            }
        }
        assert!(checked > 0);
        let none = visibility_labels(&w.scene, &frame, &[]);
        assert!(none.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn labels_mark_each_class_a_cell_shows() {
        let w = &crate::testutil::worlds(Split::Test)[0];
        let (col, row) = w.start_cells()[10];
        let mut frame = Frame::default();
        let x = observation_chw(
            &w.scene,
            Pose {
                col,
                row,
                heading: 3,
                horizon: 1,
            },
            &mut frame,
        );
        assert_eq!(x.len(), 3 * OBS_SIZE * OBS_SIZE);
        assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)));
        let (cover, depth) = cell_labels(&w.scene, &frame);
        let classes = ObjectClass::count();
        // A class is present in a cell exactly when one of the cell's pixels shows it.
        let mut shown = vec![false; GRID_CELLS * GRID_CELLS * classes];
        for y in 0..OBS_SIZE {
            for x in 0..OBS_SIZE {
                if let Some(inst) = w.scene.instance(frame.instance[y * OBS_SIZE + x]) {
                    let cell = (y / CELL_PIXELS) * GRID_CELLS + x / CELL_PIXELS;
                    shown[cell * classes + inst.class.id()] = true;
                }
            }
        }
        for (i, &c) in cover.iter().enumerate() {
            assert_eq!(c, if shown[i] { 1.0 } else { 0.0 }, "label {i}");
        }
        for cell in 0..GRID_CELLS * GRID_CELLS {
            let s: f32 = cover[cell * classes..(cell + 1) * classes].iter().sum();
            assert!(s >= 1.0, "cell {cell} shows no class");
            assert!(depth[cell] > 0.0);
        }
    }
}
