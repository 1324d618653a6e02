//! Plain C-ABI exports for measuring the renderer in wasm under Node (no bindings needed):
//! `tests/wasm_render.mjs` loads the module, compares the pixel checksum with the native one and
//! times rendering. Translation only; all logic lives in the simulator modules.

use crate::checksum::{checksum_poses, checksum_worlds, render_checksum};
use crate::render::{render, Channels, Frame};
use crate::rules::Pose;
use crate::world::World;
use std::cell::RefCell;

struct Bench {
    worlds: Vec<World>,
    poses: Vec<(usize, Pose)>,
    frame: Frame,
}

thread_local! {
    static BENCH: RefCell<Option<Bench>> = const { RefCell::new(None) };
}

fn with_bench<T>(f: impl FnOnce(&mut Bench) -> T) -> T {
    BENCH.with(|b| {
        let mut b = b.borrow_mut();
        let bench = b.get_or_insert_with(|| {
            let worlds = checksum_worlds();
            let poses = checksum_poses(&worlds, 256);
            Bench {
                worlds,
                poses,
                frame: Frame::default(),
            }
        });
        f(bench)
    })
}

/// Builds the four checksum scenes (timed separately by the caller).
#[no_mangle]
pub extern "C" fn sn_prepare() -> u32 {
    with_bench(|b| b.poses.len() as u32)
}

/// Pixel checksum of `count` fixed poses at `size`² (same value as `bench --checksum`).
#[no_mangle]
pub extern "C" fn sn_checksum(size: u32, count: u32) -> u64 {
    with_bench(|b| {
        let poses = checksum_poses(&b.worlds, count as usize);
        render_checksum(&b.worlds, &poses, size as usize)
    })
}

/// Renders `frames` frames (RGB + instance + depth) at `size`²; returns the last centre id.
#[no_mangle]
pub extern "C" fn sn_render(size: u32, frames: u32) -> u32 {
    with_bench(|b| {
        let size = size as usize;
        for k in 0..frames as usize {
            let (w, p) = b.poses[k % b.poses.len()];
            render(
                &b.worlds[w].scene,
                &p.camera(),
                size,
                Channels::All,
                &mut b.frame,
            );
        }
        b.frame
            .instance
            .get(size * size / 2 + size / 2)
            .copied()
            .unwrap_or(0) as u32
    })
}
