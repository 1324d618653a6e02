//! The bathroom's layout.

use super::*;

impl Builder {
    pub(super) fn bathroom(&mut self) -> Option<()> {
        use ObjectClass::*;
        self.door_and_switch()?;
        // Bathtub across one short end.
        let tub_wall = *self.rng.pick(&SIDES);
        let tl = self.rng.range(1.4, 1.7).min(self.wall_len(tub_wall) - 0.05);
        let tub_t = if self.rng.chance(0.5) {
            0.0
        } else {
            self.wall_len(tub_wall) - tl
        };
        let tub_d = self.rng.range(0.68, 0.75);
        let tr = self.against(tub_wall, tub_t, tl, tub_d);
        let mut tub_surface = None;
        if self.free(&tr) {
            self.taken.push(tr);
            let c = jitter(&mut self.rng, [240, 242, 245], 0.03);
            let tub = self.add_instance(Bathtub, tr, true, c);
            let water = jitter(&mut self.rng, [170, 210, 230], 0.05);
            self.local_parts(
                Local::new(tub, tr, tub_wall),
                &[
                    ((0.0, 1.0), (0.0, 1.0), (0.0, 0.55), c),
                    ((0.07, 0.93), (0.12, 0.88), (0.55, 0.556), water),
                ],
            );
            let (rmin, rmax) = Self::local(tr, tub_wall, 0.0, 1.0, 0.88, 1.0, 0.55, 0.55);
            tub_surface = Some(self.add_surface(footprint(rmin, rmax), 0.55, Bathtub));
        }
        // Toilet against a wall with the paper beside it.
        let (toilet_wall, tlr) = self.find_against(&SIDES, 0.45, 0.7, 0.2)?;
        let c = jitter(&mut self.rng, [245, 245, 248], 0.02);
        let toilet = self.add_instance(Toilet, tlr, true, c);
        self.local_parts(
            Local::new(toilet, tlr, toilet_wall),
            &[
                ((0.05, 0.95), (0.0, 0.28), (0.38, 0.8), c),
                ((0.15, 0.85), (0.25, 0.95), (0.0, 0.38), c),
                ((0.08, 0.92), (0.25, 1.0), (0.38, 0.42), darker(c, 0.95)),
            ],
        );
        let tank_top = Self::local(tlr, toilet_wall, 0.05, 0.95, 0.0, 0.28, 0.8, 0.8);
        // Toilet paper: on a wall holder beside the toilet, or on the tank.
        let left = self.rng.chance(0.5);
        let a = if left { -0.35 } else { 1.1 };
        let (pmin, pmax) = Self::local(tlr, toilet_wall, a, a + 0.25, 0.4, 0.56, 0.62, 0.73);
        let pr = footprint(pmin, pmax);
        if self.inside(&pr) && self.free(&pr) && self.rng.chance(0.8) {
            let (hmin, hmax) =
                Self::local(tlr, toilet_wall, a + 0.05, a + 0.2, 0.0, 0.4, 0.7, 0.71);
            let paper = self.small_object(ToiletPaper, pr.grown(-0.03), 0.62, 0.11);
            self.part(paper, hmin, hmax, [180, 180, 185]);
        } else {
            let top = footprint(tank_top.0, tank_top.1);
            let s = self.add_surface(top.grown(-0.02), 0.8, Toilet);
            self.small_on(s, ToiletPaper, None)?;
        }
        // Vanity with the sink basin, a mirror above, soap beside the sink.
        let vw = self.rng.range(0.6, 1.1);
        let (vwall, vr) = self.find_against(&SIDES, vw, 0.5, 0.2)?;
        let vc = jitter(&mut self.rng, [190, 165, 130], 0.25);
        let vtop = jitter(&mut self.rng, [230, 228, 225], 0.05);
        self.cabinet(Vanity, vr, vwall, 0.85, vc, vtop, 2);
        let vanity_surface = self.surfaces.len() - 1;
        let (smin, smax) = Self::local(
            vr,
            vwall,
            0.5 - 0.22 / vw,
            0.5 + 0.22 / vw,
            0.2,
            0.85,
            0.85,
            0.85,
        );
        let sink_r = footprint(smin, smax);
        let sink_c = jitter(&mut self.rng, [250, 250, 252], 0.02);
        let sink = self.add_instance(Sink, sink_r, false, sink_c);
        self.part(
            sink,
            [sink_r.x0, 0.85, sink_r.z0],
            [sink_r.x1, 0.9, sink_r.z1],
            sink_c,
        );
        self.part(
            sink,
            [sink_r.x0 + 0.04, 0.9, sink_r.z0 + 0.04],
            [sink_r.x1 - 0.04, 0.902, sink_r.z1 - 0.04],
            [175, 195, 210],
        );
        let tap = ((0.48, 0.52), (0.05, 0.2), (0.85, 1.1), [200, 200, 205]);
        self.local_parts(Local::new(sink, vr, vwall), &[tap]);
        self.surfaces[vanity_surface].used.push(sink_r.grown(0.02));
        let (mmin, mmax) = Self::local(vr, vwall, 0.1, 0.9, 0.0, 0.03, 1.2, 1.9);
        let mirror = self.add_instance(Mirror, footprint(mmin, mmax), false, [200, 220, 230]);
        let glass = jitter(&mut self.rng, [200, 222, 232], 0.05);
        self.part(mirror, mmin, mmax, glass);
        let sink_centre = ((sink_r.x0 + sink_r.x1) / 2.0, (sink_r.z0 + sink_r.z1) / 2.0);
        let soap_on_tub = tub_surface.is_some() && self.rng.chance(0.3);
        let soap = if soap_on_tub {
            self.small_on(tub_surface.unwrap(), SoapBottle, None)
        } else {
            None
        };
        soap.or_else(|| {
            self.small_on(
                vanity_surface,
                SoapBottle,
                Some((sink_centre.0, sink_centre.1, 0.4)),
            )
        })?;
        // Towel on a free wall and a bath mat.
        for _ in 0..10 {
            let w = *self.rng.pick(&SIDES);
            let len = self.wall_len(w);
            let t = self.rng.range(0.2, len - 0.7);
            if self.wall_span_free(w, t, t + 0.5) && self.free(&self.against(w, t, 0.5, 0.1)) {
                self.wall_spans.push((w, t, t + 0.5));
                let (tmin, tmax) = self.wall_mounted(w, t, t + 0.5, 0.9, 1.5, 0.05);
                let c = jitter(&mut self.rng, [120, 180, 200], 0.4);
                let towel = self.add_instance(Towel, footprint(tmin, tmax), false, c);
                self.part(towel, tmin, tmax, c);
                break;
            }
        }
        if let Some(r) = self.find_floor(0.8, 0.5, 0.3, 0.0) {
            self.taken.pop();
            let c = jitter(&mut self.rng, [140, 200, 170], 0.3);
            let mat = self.add_instance(BathMat, r, false, c);
            self.part(mat, [r.x0, 0.0, r.z0], [r.x1, 0.015, r.z1], c);
        }
        let windows = self.rng.below(2);
        self.wall_decor(windows, 0);
        Some(())
    }
}
