//! A fingerprint of rendered pixels over fixed scenes and poses, computed the same way natively
//! and in wasm so the two builds can be compared bit for bit (SPEC §7).

use crate::catalog::RoomType;
use crate::render::{render, Channels, Frame};
use crate::rng::{Fnv64, Rng};
use crate::rules::Pose;
use crate::scene::SceneId;
use crate::world::World;

/// The first test scene of each room type.
pub fn checksum_worlds() -> Vec<World> {
    RoomType::ALL
        .iter()
        .map(|&room| World::generate(SceneId { room, index: 26 }))
        .collect()
}

/// `count` poses drawn from a fixed stream over the worlds' start cells, both horizons (also
/// the pose mix the render benchmark times).
pub fn checksum_poses<W: std::borrow::Borrow<World>>(
    worlds: &[W],
    count: usize,
) -> Vec<(usize, Pose)> {
    let mut rng = Rng::new(0xc0ffee);
    (0..count)
        .map(|_| {
            let w = rng.below(worlds.len());
            let cells = worlds[w].borrow().start_cells();
            let (col, row) = cells[rng.below(cells.len())];
            (
                w,
                Pose {
                    col,
                    row,
                    heading: rng.below(8) as u8,
                    horizon: rng.below(2) as u8,
                },
            )
        })
        .collect()
}

/// FNV-1a over RGB, instance ids and depth bits of every frame.
pub fn render_checksum(worlds: &[World], poses: &[(usize, Pose)], size: usize) -> u64 {
    let mut h = Fnv64::default();
    let mut frame = Frame::new(size);
    for &(w, p) in poses {
        render(
            &worlds[w].scene,
            &p.camera(),
            size,
            Channels::All,
            &mut frame,
        );
        h.bytes(&frame.rgb);
        for &i in &frame.instance {
            h.u32(i as u32);
        }
        for &d in &frame.depth {
            h.f32(d);
        }
    }
    h.finish()
}
