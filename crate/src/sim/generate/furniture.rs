//! Furniture: cabinets and counters, tables, chairs, sofas, the fridge, and boxes on the floor or on a surface.

use super::*;

impl Builder {
    /// A cabinet-like body with a top surface (counter, nightstand, dresser, vanity, TV stand).
    pub(super) fn cabinet(
        &mut self,
        class: ObjectClass,
        r: Rect,
        facing: Side,
        h: f32,
        body: [u8; 3],
        top: [u8; 3],
        drawers: usize,
    ) -> u16 {
        let inst = self.add_instance(class, r, true, body);
        let mut boxes = vec![
            ((0.0, 1.0), (0.0, 0.95), (0.0, 0.08), darker(body, 0.5)),
            ((0.0, 1.0), (0.0, 0.97), (0.08, h - 0.04), body),
            ((0.0, 1.0), (0.0, 1.0), (h - 0.04, h), top),
        ];
        // Each drawer's front, then its handle.
        let n = drawers.max(1);
        for k in 0..n {
            let a0 = k as f32 / n as f32 + 0.02;
            let a1 = (k + 1) as f32 / n as f32 - 0.02;
            let am = (a0 + a1) / 2.0;
            let (front, handle, handle_a) =
                (darker(body, 0.88), [70, 70, 75], (am - 0.03, am + 0.03));
            boxes.push(((a0, a1), (0.97, 0.985), (0.12, h - 0.08), front));
            boxes.push((handle_a, (0.985, 1.0), (h - 0.17, h - 0.14), handle));
        }
        self.local_parts(Local::new(inst, r, facing), &boxes);
        self.add_surface(r.grown(-0.03), h, class);
        inst
    }

    pub(super) fn table(&mut self, class: ObjectClass, r: Rect, h: f32, c: [u8; 3]) -> u16 {
        let inst = self.add_instance(class, r, true, c);
        self.part(inst, [r.x0, h - 0.04, r.z0], [r.x1, h, r.z1], c);
        let l = 0.05;
        let leg = darker(c, 0.8);
        for (x, z) in [
            (r.x0 + 0.03, r.z0 + 0.03),
            (r.x1 - 0.03 - l, r.z0 + 0.03),
            (r.x0 + 0.03, r.z1 - 0.03 - l),
            (r.x1 - 0.03 - l, r.z1 - 0.03 - l),
        ] {
            self.part(inst, [x, 0.0, z], [x + l, h - 0.04, z + l], leg);
        }
        self.add_surface(r.grown(-0.02), h, class);
        inst
    }

    pub(super) fn chair(&mut self, r: Rect, back: Side, c: [u8; 3]) -> u16 {
        let inst = self.add_instance(ObjectClass::Chair, r, true, c);
        let seat = 0.45;
        self.part(inst, [r.x0, seat - 0.05, r.z0], [r.x1, seat, r.z1], c);
        let l = 0.04;
        for (x, z) in [
            (r.x0, r.z0),
            (r.x1 - l, r.z0),
            (r.x0, r.z1 - l),
            (r.x1 - l, r.z1 - l),
        ] {
            self.part(
                inst,
                [x, 0.0, z],
                [x + l, seat - 0.05, z + l],
                darker(c, 0.7),
            );
        }
        let back_rest = ((0.0, 1.0), (0.0, 0.12), (seat, 0.95), c);
        self.local_parts(Local::new(inst, r, back), &[back_rest]);
        inst
    }

    pub(super) fn sofa(
        &mut self,
        class: ObjectClass,
        r: Rect,
        facing: Side,
        c: [u8; 3],
    ) -> (u16, usize) {
        let inst = self.add_instance(class, r, true, c);
        let arm = if class == ObjectClass::Sofa {
            0.1
        } else {
            0.16
        };
        self.local_parts(
            Local::new(inst, r, facing),
            &[
                ((0.0, 1.0), (0.0, 1.0), (0.0, 0.12), darker(c, 0.5)),
                ((arm, 1.0 - arm), (0.25, 1.0), (0.12, 0.44), c),
                ((0.0, 1.0), (0.0, 0.25), (0.12, 0.85), darker(c, 0.9)),
                ((0.0, arm), (0.25, 1.0), (0.12, 0.62), darker(c, 0.85)),
                ((1.0 - arm, 1.0), (0.25, 1.0), (0.12, 0.62), darker(c, 0.85)),
            ],
        );
        let (smin, smax) = Self::local(r, facing, arm, 1.0 - arm, 0.26, 0.62, 0.44, 0.44);
        let s = self.add_surface(footprint(smin, smax), 0.44, class);
        (inst, s)
    }

    pub(super) fn fridge(&mut self, r: Rect, facing: Side, h: f32) -> u16 {
        let c = self.tint(
            &[
                [235, 235, 235],
                [190, 195, 200],
                [60, 60, 65],
                [215, 225, 230],
            ],
            0.03,
        );
        let inst = self.add_instance(ObjectClass::Fridge, r, true, c);
        let split = self.rng.range(0.55, 0.68) * h;
        let (door, handle) = (darker(c, 0.94), [120, 120, 125]);
        self.local_parts(
            Local::new(inst, r, facing),
            &[
                ((0.0, 1.0), (0.0, 0.97), (0.0, h), c),
                ((0.02, 0.98), (0.97, 0.985), (0.03, split - 0.01), door),
                ((0.02, 0.98), (0.97, 0.985), (split + 0.01, h - 0.03), door),
                (
                    (0.85, 0.9),
                    (0.985, 1.0),
                    (split + 0.08, split + 0.5),
                    handle,
                ),
                (
                    (0.85, 0.9),
                    (0.985, 1.0),
                    (split - 0.45, split - 0.08),
                    handle,
                ),
            ],
        );
        inst
    }

    /// A box on the floor (blocking) or on one of the given surfaces.
    pub(super) fn place_box(&mut self, surfaces: &[ObjectClass]) -> Option<u16> {
        let on_floor = self.rng.chance(0.5);
        if on_floor {
            let s = self.rng.range(0.3, 0.5);
            let d = s * self.rng.range(0.7, 1.0);
            if let Some(r) = self.find_against(&SIDES, s, d, 0.1).map(|(_, r)| r) {
                return Some(self.floor_object(ObjectClass::Box, r));
            }
        }
        let cands = self.surfaces_of(surfaces);
        let mut order: Vec<usize> = cands.clone();
        self.rng.shuffle(&mut order);
        order
            .iter()
            .find_map(|&s| self.small_on(s, ObjectClass::Box, None))
    }
}
