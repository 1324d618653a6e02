//! The bedroom's layout.

use super::*;

impl Builder {
    pub(super) fn bedroom(&mut self) -> Option<()> {
        use ObjectClass::*;
        self.door_and_switch()?;
        let bed_wall = *self.rng.pick(&SIDES);
        let bw = if self.rng.chance(0.7) {
            self.rng.range(1.4, 1.8)
        } else {
            self.rng.range(0.95, 1.1)
        };
        let bl = self.rng.range(1.95, 2.1);
        let ns = self.rng.range(0.4, 0.5);
        let len = self.wall_len(bed_wall);
        let two = self.rng.chance(0.6);
        let total = bw + ns * if two { 2.0 } else { 1.0 } + 0.1;
        if len < total + 0.3 {
            return None;
        }
        let t0 = self.rng.range(0.1, len - total - 0.1);
        let left_ns = !two && self.rng.chance(0.5);
        let bed_t = if two || left_ns { t0 + ns + 0.05 } else { t0 };
        let br = self.against(bed_wall, bed_t, bw, bl);
        if !self.free(&br) {
            return None;
        }
        self.taken.push(br);
        let frame = jitter(&mut self.rng, [120, 90, 65], 0.3);
        let bed = self.add_instance(Bed, br, true, frame);
        let head = self.rng.range(0.9, 1.15);
        let sheet = jitter(&mut self.rng, [235, 235, 230], 0.05);
        let blanket = [
            self.rng.range(60.0, 220.0) as u8,
            self.rng.range(60.0, 220.0) as u8,
            self.rng.range(60.0, 220.0) as u8,
        ];
        self.local_parts(
            Local::new(bed, br, bed_wall),
            &[
                ((0.0, 1.0), (0.0, 1.0), (0.0, 0.3), frame),
                ((0.0, 1.0), (0.0, 0.04), (0.0, head), frame),
                ((0.02, 0.98), (0.04, 0.99), (0.3, 0.52), sheet),
                ((0.0, 1.0), (0.35, 1.0), (0.5, 0.56), blanket),
            ],
        );
        for (a0, a1) in if bw > 1.2 {
            vec![(0.08, 0.46), (0.54, 0.92)]
        } else {
            vec![(0.15, 0.85)]
        } {
            let (pmin, pmax) = Self::local(br, bed_wall, a0, a1, 0.06, 0.2, 0.52, 0.64);
            let p = self.add_instance(Pillow, footprint(pmin, pmax), false, sheet);
            self.part(p, pmin, pmax, darker(sheet, 0.96));
        }
        // Nightstands beside the bed's head.
        let nc = jitter(&mut self.rng, frame, 0.2);
        let nh = self.rng.range(0.5, 0.62);
        let mut stands = Vec::new();
        let sides: Vec<f32> = if two {
            vec![t0, bed_t + bw + 0.05]
        } else if left_ns {
            vec![t0]
        } else {
            vec![bed_t + bw + 0.05]
        };
        for t in sides {
            let r = self.against(bed_wall, t, ns, 0.42);
            if self.free(&r) {
                self.taken.push(r);
                self.cabinet(Nightstand, r, bed_wall, nh, nc, darker(nc, 0.9), 1);
                stands.push(self.surfaces.len() - 1);
            }
        }
        if stands.is_empty() {
            return None;
        }
        // Dresser and desk on other walls.
        let dw = self.rng.range(1.0, 1.4);
        if let Some((w, r)) = self.find_against(
            &[
                bed_wall.opposite(),
                bed_wall.adjacent()[0],
                bed_wall.adjacent()[1],
            ],
            dw,
            0.5,
            0.35,
        ) {
            let c = jitter(&mut self.rng, nc, 0.15);
            let h = self.rng.range(0.8, 1.0);
            self.cabinet(Dresser, r, w, h, c, darker(c, 0.9), 3);
        }
        let kw = self.rng.range(1.0, 1.3);
        if let Some((w, r)) = self.find_against(&SIDES, kw, 0.6, 0.6) {
            let c = jitter(&mut self.rng, [160, 130, 100], 0.25);
            let desk = self.add_instance(Desk, r, true, c);
            self.local_parts(
                Local::new(desk, r, w),
                &[
                    ((0.0, 1.0), (0.0, 1.0), (0.72, 0.76), c),
                    ((0.0, 0.05), (0.05, 0.95), (0.0, 0.72), darker(c, 0.8)),
                    ((0.95, 1.0), (0.05, 0.95), (0.0, 0.72), darker(c, 0.8)),
                    ((0.6, 0.95), (0.05, 0.95), (0.3, 0.72), darker(c, 0.9)),
                ],
            );
            self.add_surface(r.grown(-0.03), 0.76, Desk);
            let (cmin, cmax) = Self::local(
                r,
                w,
                0.25,
                0.25 + 0.42 / kw,
                1.05,
                1.05 + 0.42 / 0.6,
                0.0,
                0.0,
            );
            let chair_r = footprint(cmin, cmax);
            if self.free(&chair_r) {
                self.taken.push(chair_r);
                // The chair's back faces away from the desk.
                self.chair(chair_r, w.opposite(), darker(c, 0.7));
            }
        }
        // Lamp on a nightstand; alarm clock on a nightstand or the dresser by the bed.
        let lamp_stand = stands[self.rng.below(stands.len())];
        self.small_on(lamp_stand, Lamp, None)?;
        // The dresser only counts as "by the bed" when it stands within 1 m of it.
        let bed_zone = br.grown(1.0);
        let dressers_by_bed: Vec<usize> = self
            .surfaces_of(&[Dresser])
            .into_iter()
            .filter(|&s| self.surfaces[s].area.overlaps(&bed_zone))
            .collect();
        let mut clock_surfaces = stands.clone();
        if self.rng.chance(0.3) {
            clock_surfaces.splice(0..0, dressers_by_bed);
        }
        clock_surfaces
            .iter()
            .find_map(|&s| self.small_on(s, AlarmClock, None))?;
        let book_surfaces = self.surfaces_of(&[Nightstand, Desk, Dresser]);
        let mut order = book_surfaces.clone();
        self.rng.shuffle(&mut order);
        order.iter().find_map(|&s| self.small_on(s, Book, None))?;
        // House plant in a corner (often by the window) or on the dresser.
        let ps = self.rng.range(0.3, 0.45);
        if let Some(r) = self.find_corner(ps, ps) {
            self.floor_object(HousePlant, r);
        } else {
            self.surfaces_of(&[Dresser, Desk])
                .into_iter()
                .find_map(|s| self.small_on(s, HousePlant, None))?;
        }
        let (rw, rd) = (self.rng.range(1.0, 1.6), self.rng.range(0.7, 1.1));
        if let Some(r) = self.find_floor(rw, rd, 0.5, 0.0) {
            self.taken.pop(); // rugs do not block
            self.rug(r);
        }
        let (windows, paintings) = (1 + self.rng.below(2), self.rng.below(3));
        self.wall_decor(windows, paintings);
        Some(())
    }
}
