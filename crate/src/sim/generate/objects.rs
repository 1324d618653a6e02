//! Small objects on surfaces, and standing objects on the floor.

use super::*;

impl Builder {
    /// Places a small object of `class` on a surface; returns its instance id.
    pub(super) fn small_on(
        &mut self,
        surface: usize,
        class: ObjectClass,
        near: Option<(f32, f32, f32)>,
    ) -> Option<u16> {
        let (w, d, h) = self.small_size(class);
        let r = self.spot_on(surface, w, d, near)?;
        let y = self.surfaces[surface].y;
        Some(self.small_object(class, r, y, h))
    }

    /// `class` on `first` (near `near`), else on the first of `others` that takes it anywhere.
    pub(super) fn small_on_or_any(
        &mut self,
        first: usize,
        class: ObjectClass,
        near: Option<(f32, f32, f32)>,
        others: &[usize],
    ) -> Option<u16> {
        self.small_on(first, class, near)
            .or_else(|| others.iter().find_map(|&s| self.small_on(s, class, None)))
    }

    pub(super) fn small_size(&mut self, class: ObjectClass) -> (f32, f32, f32) {
        use ObjectClass::*;
        let r = &mut self.rng;
        match class {
            Toaster => (r.range(0.24, 0.3), r.range(0.15, 0.19), r.range(0.17, 0.21)),
            Microwave => (r.range(0.45, 0.55), r.range(0.34, 0.4), r.range(0.27, 0.33)),
            CoffeeMachine => (r.range(0.2, 0.26), r.range(0.26, 0.32), r.range(0.34, 0.42)),
            Bowl => {
                let s = r.range(0.14, 0.22);
                (s, s, r.range(0.06, 0.09))
            }
            Box => {
                let s = r.range(0.22, 0.4);
                (s, s * r.range(0.7, 1.0), s * r.range(0.6, 1.0))
            }
            Laptop => (r.range(0.3, 0.36), r.range(0.22, 0.26), r.range(0.2, 0.24)),
            Book => (r.range(0.15, 0.22), r.range(0.2, 0.27), r.range(0.03, 0.06)),
            AlarmClock => (
                r.range(0.12, 0.17),
                r.range(0.06, 0.09),
                r.range(0.09, 0.12),
            ),
            Lamp => {
                let s = r.range(0.22, 0.3);
                (s, s, r.range(0.4, 0.55))
            }
            SoapBottle => (
                r.range(0.06, 0.08),
                r.range(0.06, 0.08),
                r.range(0.15, 0.21),
            ),
            ToiletPaper => (0.11, 0.11, 0.11),
            HousePlant => {
                let s = r.range(0.22, 0.3);
                (s, s, r.range(0.3, 0.45))
            }
            Pillow => (
                r.range(0.38, 0.46),
                r.range(0.12, 0.16),
                r.range(0.36, 0.44),
            ),
            _ => (0.2, 0.2, 0.2),
        }
    }

    /// Builds the boxes of a small object standing on `y` in rect `r` with height `h`.
    pub(super) fn small_object(&mut self, class: ObjectClass, r: Rect, y: f32, h: f32) -> u16 {
        use ObjectClass::*;
        let base = class.map_colour();
        let palette: &[[u8; 3]] = match class {
            Toaster => &[[200, 40, 40], [210, 210, 215], [40, 40, 45], [230, 200, 60]],
            Microwave => &[[220, 220, 225], [50, 50, 55], [180, 180, 185]],
            CoffeeMachine => &[[35, 35, 40], [190, 30, 30], [200, 200, 205]],
            Bowl => &[
                [240, 240, 235],
                [60, 110, 190],
                [200, 80, 60],
                [230, 200, 80],
            ],
            Box => &[[190, 150, 95], [170, 130, 80], [210, 180, 120]],
            Laptop => &[[60, 60, 65], [190, 190, 195], [30, 30, 35]],
            Book => &[
                [160, 30, 40],
                [30, 80, 160],
                [40, 130, 60],
                [220, 180, 40],
                [90, 40, 120],
            ],
            AlarmClock => &[[220, 50, 60], [40, 40, 45], [240, 240, 240], [60, 120, 200]],
            Lamp => &[[240, 225, 180], [230, 230, 230], [200, 170, 120]],
            SoapBottle => &[
                [150, 60, 220],
                [60, 180, 200],
                [240, 160, 60],
                [230, 90, 140],
            ],
            ToiletPaper => &[[248, 248, 245]],
            HousePlant => &[[170, 90, 60], [220, 220, 215], [60, 60, 70]],
            Pillow => &[
                [230, 110, 110],
                [240, 220, 160],
                [110, 160, 210],
                [150, 200, 140],
            ],
            _ => &[base],
        };
        let c = self.tint(palette, 0.08);
        let inst = self.add_instance(class, r, false, c);
        let (x0, z0, x1, z1) = (r.x0, r.z0, r.x1, r.z1);
        let (cx, cz) = ((x0 + x1) / 2.0, (z0 + z1) / 2.0);
        match class {
            Toaster => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                let sw = (x1 - x0) * 0.3;
                let sd = (z1 - z0) * 0.12;
                for k in [0.3f32, 0.6] {
                    let zz = lerp(z0, z1, k);
                    self.part(
                        inst,
                        [cx - sw, y + h, zz],
                        [cx + sw, y + h + 0.004, zz + sd],
                        [25, 25, 25],
                    );
                }
                self.part(
                    inst,
                    [x1, y + h * 0.5, cz - 0.015],
                    [x1 + 0.02, y + h * 0.65, cz + 0.015],
                    [30, 30, 30],
                );
            }
            Microwave => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                let m = 0.03;
                let dark = [25, 30, 35];
                // Window and keypad on all four sides so it reads from any approach.
                self.part(
                    inst,
                    [x0 + m, y + m, z0 - 0.005],
                    [x1 - 0.12, y + h - m, z1 + 0.005],
                    dark,
                );
                self.part(
                    inst,
                    [x1 - 0.1, y + h * 0.3, z0 - 0.006],
                    [x1 - 0.03, y + h - m, z1 + 0.006],
                    [120, 200, 120],
                );
            }
            CoffeeMachine => {
                let dz = z1 - z0;
                self.part(inst, [x0, y, z0], [x1, y + 0.04, z1], c);
                self.part(inst, [x0, y, z0], [x1, y + h, z0 + dz * 0.4], c);
                self.part(inst, [x0, y + h * 0.75, z0], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [x0 + 0.04, y + 0.04, z0 + dz * 0.45],
                    [x1 - 0.04, y + h * 0.45, z1 - 0.04],
                    [60, 35, 20],
                );
            }
            Bowl => {
                let m = (x1 - x0) * 0.18;
                self.part(inst, [x0 + m, y, z0 + m], [x1 - m, y + h * 0.4, z1 - m], c);
                self.part(inst, [x0, y + h * 0.4, z0], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [x0 + 0.015, y + h, z0 + 0.015],
                    [x1 - 0.015, y + h + 0.002, z1 - 0.015],
                    darker(c, 0.7),
                );
            }
            Box => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [cx - 0.03, y + h, z0],
                    [cx + 0.03, y + h + 0.003, z1],
                    [200, 190, 160],
                );
                self.part(
                    inst,
                    [x0 - 0.002, y + h * 0.6, z0 - 0.002],
                    [x0 + (x1 - x0) * 0.4, y + h * 0.85, z1 + 0.002],
                    [235, 235, 230],
                );
            }
            Laptop => {
                let dz = z1 - z0;
                self.part(inst, [x0, y, z0], [x1, y + 0.02, z1], c);
                // Screen up at the back edge, facing -z, and its dark panel on both sides.
                self.part(inst, [x0, y + 0.02, z1 - 0.015], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [x0 + 0.015, y + 0.035, z1 - 0.02],
                    [x1 - 0.015, y + h - 0.015, z1 - 0.015],
                    [40, 70, 140],
                );
                self.part(
                    inst,
                    [x0 + 0.02, y + 0.02, z0 + dz * 0.15],
                    [x1 - 0.02, y + 0.024, z0 + dz * 0.65],
                    darker(c, 0.6),
                );
            }
            Book => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [x0 + 0.005, y + 0.004, z0 - 0.002],
                    [x1 - 0.005, y + h - 0.004, z1 + 0.002],
                    [240, 235, 215],
                );
                self.part(inst, [x0 - 0.002, y, z0], [x0 + 0.01, y + h, z1], c);
            }
            AlarmClock => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                let face = [250, 250, 245];
                self.part(
                    inst,
                    [x0 + 0.02, y + 0.02, z0 - 0.004],
                    [x1 - 0.02, y + h - 0.02, z1 + 0.004],
                    face,
                );
                self.part(
                    inst,
                    [cx - 0.003, y + h * 0.5, z0 - 0.006],
                    [cx + 0.003, y + h - 0.025, z1 + 0.006],
                    [20, 20, 20],
                );
                self.part(
                    inst,
                    [x0 + 0.02, y + h, cz - 0.01],
                    [x0 + 0.05, y + h + 0.02, cz + 0.01],
                    c,
                );
                self.part(
                    inst,
                    [x1 - 0.05, y + h, cz - 0.01],
                    [x1 - 0.02, y + h + 0.02, cz + 0.01],
                    c,
                );
            }
            Lamp => {
                let bw = (x1 - x0) * 0.3;
                self.part(
                    inst,
                    [cx - bw, y, cz - bw],
                    [cx + bw, y + 0.04, cz + bw],
                    darker(c, 0.5),
                );
                self.part(
                    inst,
                    [cx - 0.015, y + 0.04, cz - 0.015],
                    [cx + 0.015, y + h * 0.55, cz + 0.015],
                    [90, 80, 70],
                );
                self.part(inst, [x0, y + h * 0.55, z0], [x1, y + h, z1], c);
                let m = (x1 - x0) * 0.12;
                self.part(
                    inst,
                    [x0 + m, y + h, z0 + m],
                    [x1 - m, y + h + 0.01, z1 - m],
                    [255, 250, 220],
                );
            }
            SoapBottle => {
                self.part(inst, [x0, y, z0], [x1, y + h * 0.75, z1], c);
                self.part(
                    inst,
                    [cx - 0.015, y + h * 0.75, cz - 0.015],
                    [cx + 0.015, y + h, cz + 0.015],
                    [240, 240, 240],
                );
                self.part(
                    inst,
                    [cx - 0.015, y + h * 0.9, cz - 0.04],
                    [cx + 0.015, y + h, cz],
                    [240, 240, 240],
                );
                self.part(
                    inst,
                    [x0 - 0.002, y + h * 0.2, z0 - 0.002],
                    [x1 + 0.002, y + h * 0.45, z1 + 0.002],
                    [250, 250, 250],
                );
            }
            ToiletPaper => {
                self.part(inst, [x0, y, z0], [x1, y + h, z1], c);
                self.part(
                    inst,
                    [cx - 0.02, y + h, cz - 0.02],
                    [cx + 0.02, y + h + 0.002, cz + 0.02],
                    [170, 150, 120],
                );
            }
            HousePlant => {
                let pw = (x1 - x0) * 0.22;
                self.part(
                    inst,
                    [x0 + pw, y, z0 + pw],
                    [x1 - pw, y + h * 0.35, z1 - pw],
                    c,
                );
                let leaf = jitter(&mut self.rng, [50, 140, 50], 0.2);
                self.part(inst, [x0, y + h * 0.35, z0], [x1, y + h * 0.8, z1], leaf);
                let m = (x1 - x0) * 0.2;
                self.part(
                    inst,
                    [x0 + m, y + h * 0.8, z0 + m],
                    [x1 - m, y + h, z1 - m],
                    darker(leaf, 0.85),
                );
            }
            _ => self.part(inst, [x0, y, z0], [x1, y + h, z1], c),
        }
        inst
    }

    /// A standing object on the floor (garbage can, box, plant) that blocks movement.
    pub(super) fn floor_object(&mut self, class: ObjectClass, r: Rect) -> u16 {
        use ObjectClass::*;
        match class {
            GarbageCan => {
                let c = self.tint(
                    &[[60, 60, 65], [200, 200, 205], [40, 110, 60], [70, 90, 150]],
                    0.1,
                );
                let h = self.rng.range(0.4, 0.6);
                let inst = self.add_instance(class, r, true, c);
                let m = 0.03;
                self.part(
                    inst,
                    [r.x0 + m, 0.0, r.z0 + m],
                    [r.x1 - m, h * 0.9, r.z1 - m],
                    c,
                );
                self.part(
                    inst,
                    [r.x0, h * 0.9, r.z0],
                    [r.x1, h, r.z1],
                    darker(c, 0.75),
                );
                inst
            }
            HousePlant => {
                let h = self.rng.range(0.6, 1.1);
                let inst = self.small_object(class, r, 0.0, h);
                self.scene.instances[inst as usize - 1].blocks = true;
                inst
            }
            _ => {
                let h = r.width().min(r.depth()) * self.rng.range(0.7, 1.1);
                let inst = self.small_object(class, r, 0.0, h);
                self.scene.instances[inst as usize - 1].blocks = true;
                inst
            }
        }
    }
}
