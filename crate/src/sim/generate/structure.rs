//! The room's shell: floor, walls and ceiling, the door and light switch, windows, paintings and rugs.

use super::*;

impl Builder {
    pub(super) fn structure(&mut self) {
        let room = self.scene.id.room;
        let (w, d) = (self.scene.width, self.scene.depth);
        let floor_palettes: &[[u8; 3]] = match room {
            RoomType::Kitchen => &[[205, 200, 190], [170, 160, 150], [215, 205, 175]],
            RoomType::LivingRoom | RoomType::Bedroom => {
                &[[160, 115, 75], [185, 145, 100], [125, 90, 60]]
            }
            RoomType::Bathroom => &[[225, 225, 230], [190, 205, 215], [200, 190, 180]],
        };
        let base = *self.rng.pick(floor_palettes);
        let fa = jitter(&mut self.rng, base, 0.08);
        let fb = darker(fa, self.rng.range(0.82, 0.92));
        let floor = self.add_instance(ObjectClass::Floor, Rect::new(0.0, 0.0, w, d), false, fa);
        // Tiles (kitchen, bathroom) or planks (living room, bedroom): a pattern that shows motion.
        let (tx, tz) = match room {
            RoomType::Kitchen => (0.5, 0.5),
            RoomType::Bathroom => (0.3125, 0.3125),
            _ => (1.25, 0.25),
        };
        let nz = (d / tz).ceil() as usize;
        for iz in 0..nz {
            let offset = if tx > tz && iz % 2 == 1 {
                tx / 2.0
            } else {
                0.0
            };
            let mut ix = 0;
            loop {
                let x0 = (ix as f32 * tx - offset).max(0.0);
                if x0 >= w {
                    break;
                }
                let x1 = ((ix + 1) as f32 * tx - offset).min(w);
                let z0 = iz as f32 * tz;
                let z1 = (z0 + tz).min(d);
                let c = if (ix + iz) % 2 == 0 { fa } else { fb };
                let c = if tx > tz {
                    jitter(&mut self.rng, fa, 0.07)
                } else {
                    c
                };
                self.part_faces(floor, [x0, -0.05, z0], [x1, 0.0, z1], c, faces::POS_Y);
                ix += 1;
            }
        }
        let wall_palette: &[[u8; 3]] = &[
            [235, 230, 215],
            [210, 220, 225],
            [225, 210, 190],
            [200, 215, 195],
            [240, 240, 240],
        ];
        let wc = self.tint(wall_palette, 0.05);
        let wall = self.add_instance(ObjectClass::Wall, Rect::new(0.0, 0.0, 0.0, 0.0), false, wc);
        let t = 0.1;
        let h = WALL_HEIGHT;
        let trim = darker(wc, 0.7);
        self.part_faces(wall, [-t, 0.0, -t], [w + t, h, 0.0], wc, faces::POS_Z);
        self.part_faces(wall, [-t, 0.0, d], [w + t, h, d + t], wc, faces::NEG_Z);
        self.part_faces(
            wall,
            [-t, 0.0, 0.0],
            [0.0, h, d],
            darker(wc, 0.97),
            faces::POS_X,
        );
        self.part_faces(
            wall,
            [w, 0.0, 0.0],
            [w + t, h, d],
            darker(wc, 0.97),
            faces::NEG_X,
        );
        // Baseboards.
        let bb = 0.1;
        self.part(wall, [0.0, 0.0, 0.0], [w, bb, 0.015], trim);
        self.part(wall, [0.0, 0.0, d - 0.015], [w, bb, d], trim);
        self.part(wall, [0.0, 0.0, 0.0], [0.015, bb, d], trim);
        self.part(wall, [w - 0.015, 0.0, 0.0], [w, bb, d], trim);
        if room == RoomType::Bathroom || (room == RoomType::Kitchen && self.rng.chance(0.4)) {
            // Wainscot tiles to 1.2 m.
            let tc = jitter(&mut self.rng, [230, 235, 240], 0.05);
            let e = 0.01;
            self.part(wall, [0.0, bb, 0.0], [w, 1.2, e], tc);
            self.part(wall, [0.0, bb, d - e], [w, 1.2, d], tc);
            self.part(wall, [0.0, bb, 0.0], [e, 1.2, d], tc);
            self.part(wall, [w - e, bb, 0.0], [w, 1.2, d], tc);
        }
        let ceiling = self.add_instance(
            ObjectClass::Ceiling,
            Rect::new(0.0, 0.0, 0.0, 0.0),
            false,
            [245, 245, 245],
        );
        self.part_faces(
            ceiling,
            [0.0, h, 0.0],
            [w, h + 0.05, d],
            [245, 245, 242],
            faces::NEG_Y,
        );
    }

    /// A thin box mounted on a wall: `t` along the wall, `y` height, `depth` out of the wall.
    pub(super) fn wall_mounted(
        &self,
        wall: Side,
        t0: f32,
        t1: f32,
        y0: f32,
        y1: f32,
        depth: f32,
    ) -> ([f32; 3], [f32; 3]) {
        let r = self.against(wall, t0, t1 - t0, depth);
        ([r.x0, y0, r.z0], [r.x1, y1, r.z1])
    }

    pub(super) fn door_and_switch(&mut self) -> Option<()> {
        let wall = *self.rng.pick(&SIDES);
        let len = self.wall_len(wall);
        let dw = 0.9;
        if len < dw + 0.9 {
            return None;
        }
        let t0 = self.rng.range(0.35, len - dw - 0.45);
        let (min, max) = self.wall_mounted(wall, t0, t0 + dw, 0.0, 2.05, 0.04);
        let c = jitter(&mut self.rng, ObjectClass::Door.map_colour(), 0.2);
        let door = self.add_instance(ObjectClass::Door, footprint(min, max), false, c);
        self.part(door, min, max, c);
        let (kmin, kmax) =
            self.wall_mounted(wall, t0 + dw - 0.12, t0 + dw - 0.06, 0.95, 1.02, 0.08);
        self.part(door, kmin, kmax, [200, 190, 120]);
        self.wall_spans.push((wall, t0 - 0.3, t0 + dw + 0.3));
        self.door = (wall, t0, t0 + dw);
        // The clearance in front of the door stays free of furniture.
        let clear = self.against(wall, t0 - 0.1, dw + 0.2, 1.0);
        self.taken.push(clear);
        // Light switch beside the door at switch height (SPEC §2).
        let side_right = self.rng.chance(0.5);
        let off = self.rng.range(0.12, 0.22);
        let sw = self.rng.range(0.07, 0.09);
        let (s0, s1) = if side_right {
            (t0 + dw + off, t0 + dw + off + sw)
        } else {
            (t0 - off - sw, t0 - off)
        };
        let y0 = self.rng.range(1.2, 1.3);
        let sh = self.rng.range(0.11, 0.13);
        let (smin, smax) = self.wall_mounted(wall, s0, s1, y0, y0 + sh, 0.015);
        let sc = jitter(&mut self.rng, [240, 238, 230], 0.05);
        let switch = self.add_instance(ObjectClass::LightSwitch, footprint(smin, smax), false, sc);
        self.part(switch, smin, smax, sc);
        let (tmin, tmax) = self.wall_mounted(
            wall,
            s0 + sw * 0.35,
            s1 - sw * 0.35,
            y0 + 0.035,
            y0 + 0.085,
            0.025,
        );
        self.part(switch, tmin, tmax, darker(sc, 0.75));
        Some(())
    }

    /// Windows and paintings on free wall spans.
    pub(super) fn wall_decor(&mut self, windows: usize, paintings: usize) {
        for k in 0..windows + paintings {
            let is_window = k < windows;
            for _ in 0..20 {
                let wall = *self.rng.pick(&SIDES);
                let len = self.wall_len(wall);
                let ww = if is_window {
                    self.rng.range(0.8, 1.4)
                } else {
                    self.rng.range(0.45, 0.9)
                };
                if len < ww + 0.4 {
                    continue;
                }
                let t0 = self.rng.range(0.2, len - ww - 0.2);
                if !self.wall_span_free(wall, t0, t0 + ww) {
                    continue;
                }
                self.wall_spans.push((wall, t0 - 0.1, t0 + ww + 0.1));
                if is_window {
                    let y0 = self.rng.range(0.95, 1.1);
                    let y1 = self.rng.range(2.0, 2.2);
                    let (min, max) = self.wall_mounted(wall, t0, t0 + ww, y0, y1, 0.03);
                    let frame = jitter(&mut self.rng, [245, 245, 240], 0.04);
                    let inst =
                        self.add_instance(ObjectClass::Window, footprint(min, max), false, frame);
                    self.part(inst, min, max, frame);
                    let pane = jitter(&mut self.rng, [150, 200, 240], 0.1);
                    let m = 0.06;
                    let mid = (t0 + t0 + ww) / 2.0;
                    for (a, b) in [(t0 + m, mid - 0.02), (mid + 0.02, t0 + ww - m)] {
                        let (pmin, pmax) = self.wall_mounted(wall, a, b, y0 + m, y1 - m, 0.04);
                        self.part(inst, pmin, pmax, pane);
                    }
                } else {
                    let y0 = self.rng.range(1.3, 1.6);
                    let hgt = self.rng.range(0.35, 0.7);
                    let (min, max) = self.wall_mounted(wall, t0, t0 + ww, y0, y0 + hgt, 0.03);
                    let frame = jitter(&mut self.rng, [90, 70, 50], 0.3);
                    let inst =
                        self.add_instance(ObjectClass::Painting, footprint(min, max), false, frame);
                    self.part(inst, min, max, frame);
                    let art = [
                        self.rng.range(40.0, 230.0) as u8,
                        self.rng.range(40.0, 230.0) as u8,
                        self.rng.range(40.0, 230.0) as u8,
                    ];
                    let (amin, amax) = self.wall_mounted(
                        wall,
                        t0 + 0.05,
                        t0 + ww - 0.05,
                        y0 + 0.05,
                        y0 + hgt - 0.05,
                        0.04,
                    );
                    self.part(inst, amin, amax, art);
                }
                break;
            }
        }
    }

    pub(super) fn rug(&mut self, area: Rect) {
        let c = jitter(&mut self.rng, [170, 80, 70], 0.35);
        let c = [c[2], c[0], c[1]];
        let c = if self.rng.chance(0.5) {
            c
        } else {
            jitter(&mut self.rng, [120, 140, 170], 0.3)
        };
        let inst = self.add_instance(ObjectClass::Rug, area, false, c);
        self.part(inst, [area.x0, 0.0, area.z0], [area.x1, 0.012, area.z1], c);
        let b = 0.12;
        if area.width() > 3.0 * b && area.depth() > 3.0 * b {
            self.part(
                inst,
                [area.x0 + b, 0.012, area.z0 + b],
                [area.x1 - b, 0.016, area.z1 - b],
                darker(c, 0.8),
            );
        }
    }
}
