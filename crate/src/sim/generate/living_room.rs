//! The living room's layout.

use super::*;

impl Builder {
    pub(super) fn living_room(&mut self) -> Option<()> {
        use ObjectClass::*;
        self.door_and_switch()?;
        let sofa_wall = *self.rng.pick(&SIDES);
        let sw = self.rng.range(1.7, 2.3);
        let sd = self.rng.range(0.85, 0.95);
        let sofa_len = self.wall_len(sofa_wall);
        let st = (sofa_len - sw) / 2.0 + self.rng.range(-0.4, 0.4);
        let sr = self.against(sofa_wall, st, sw, sd);
        if !self.free(&sr) {
            return None;
        }
        self.taken.push(sr);
        let sofa_c = self.tint(
            &[
                [90, 110, 150],
                [150, 60, 50],
                [120, 120, 115],
                [90, 130, 100],
                [170, 150, 120],
            ],
            0.1,
        );
        let (_, seat) = self.sofa(Sofa, sr, sofa_wall, sofa_c);
        // Pillows on the sofa, leaning on its back.
        let np = 1 + self.rng.below(3);
        for _ in 0..np {
            self.small_on(seat, Pillow, None);
        }
        if !self.scene.instances.iter().any(|i| i.class == Pillow) {
            return None;
        }
        // TV stand on the opposite wall, facing the sofa.
        let tv_wall = sofa_wall.opposite();
        let tw = self.rng.range(1.2, 1.8);
        let td = self.rng.range(0.4, 0.5);
        let th = self.rng.range(0.45, 0.6);
        let centre =
            (st + sw / 2.0).clamp(tw / 2.0 + 0.05, self.wall_len(tv_wall) - tw / 2.0 - 0.05);
        let mut placed = None;
        for k in 0..8 {
            let t = centre - tw / 2.0 + (k as f32 - 3.5) * 0.15;
            let r = self.against(tv_wall, t, tw, td);
            if self.free(&r) {
                placed = Some(r);
                break;
            }
        }
        let tr = placed?;
        self.taken.push(tr);
        let stand_c = jitter(&mut self.rng, [80, 65, 55], 0.3);
        self.cabinet(TvStand, tr, tv_wall, th, stand_c, darker(stand_c, 0.85), 2);
        let stand_surface = self.surfaces.len() - 1;
        let tvw = (tw - 0.2).min(self.rng.range(0.9, 1.3));
        let tvh = tvw * self.rng.range(0.55, 0.6);
        let tv_foot = Self::local(
            tr,
            tv_wall,
            0.5 - tvw / tw / 2.0,
            0.5 + tvw / tw / 2.0,
            0.3,
            0.45,
            th,
            th + tvh + 0.05,
        );
        let tv = self.add_instance(
            Television,
            footprint(tv_foot.0, tv_foot.1),
            false,
            [20, 20, 22],
        );
        let am = 0.5 - tvw / tw / 2.0;
        let screen = jitter(&mut self.rng, [40, 60, 90], 0.4);
        let (panel, glass) = ((am, 1.0 - am), (am + 0.02, 1.0 - am - 0.02));
        let (panel_y, glass_y) = ((th + 0.08, th + 0.08 + tvh), (th + 0.1, th + 0.06 + tvh));
        self.local_parts(
            Local::new(tv, tr, tv_wall),
            &[
                ((0.42, 0.58), (0.25, 0.55), (th, th + 0.02), [30, 30, 30]),
                ((0.47, 0.53), (0.35, 0.42), (th, th + 0.08), [30, 30, 30]),
                (panel, (0.3, 0.42), panel_y, [25, 25, 28]),
                (glass, (0.42, 0.43), glass_y, screen),
            ],
        );
        self.surfaces[stand_surface]
            .used
            .push(footprint(tv_foot.0, tv_foot.1));
        // Coffee table between them on a rug.
        let cw = self.rng.range(0.9, 1.3).min(sw - 0.3);
        let cd = self.rng.range(0.5, 0.65);
        let gap = self.rng.range(0.5, 0.7);
        let (cmin, cmax) = Self::local(
            sr,
            sofa_wall,
            0.5 - cw / sw / 2.0,
            0.5 + cw / sw / 2.0,
            1.0 + gap / sd,
            1.0 + (gap + cd) / sd,
            0.0,
            0.0,
        );
        let cr = footprint(cmin, cmax);
        let mut coffee = None;
        if self.free(&cr.grown(0.4)) {
            let rug = cr.grown(self.rng.range(0.4, 0.7));
            let rug = Rect::new(
                rug.x0.max(0.05),
                rug.z0.max(0.05),
                rug.x1.min(self.scene.width - 0.05),
                rug.z1.min(self.scene.depth - 0.05),
            );
            self.rug(rug);
            self.taken.push(cr);
            let c = jitter(&mut self.rng, [130, 95, 65], 0.3);
            let h = self.rng.range(0.38, 0.46);
            self.table(CoffeeTable, cr, h, c);
            coffee = Some(self.surfaces.len() - 1);
        }
        // An armchair and a side desk or shelf.
        let aw = self.rng.range(0.75, 0.9);
        if let Some((w, r)) = self.find_against(&sofa_wall.adjacent(), aw, aw, 0.3) {
            let c = jitter(&mut self.rng, sofa_c, 0.2);
            self.sofa(ArmChair, r, w, c);
        }
        let shelf_w = self.rng.range(0.8, 1.2);
        let shelf_h = self.rng.range(0.9, 1.5);
        if let Some((w, r)) = self.find_against(&SIDES, shelf_w, 0.38, 0.25) {
            let c = jitter(&mut self.rng, [150, 120, 90], 0.3);
            let inst = self.cabinet(Shelf, r, w, shelf_h, c, darker(c, 0.9), 1);
            let board = |k: f32| {
                let y = shelf_h * k / 3.0;
                ((0.04, 0.96), (0.97, 1.0), (y - 0.02, y), darker(c, 0.7))
            };
            self.local_parts(Local::new(inst, r, w), &[board(1.0), board(2.0)]);
        }
        // Laptop on the coffee table (or the stand); bowl on the coffee table, stand or shelf.
        let laptop_on = coffee.unwrap_or(stand_surface);
        let laptop_surfaces = self.surfaces_of(&[TvStand, Shelf, CoffeeTable]);
        self.small_on_or_any(laptop_on, Laptop, None, &laptop_surfaces)?;
        let bowl_surfaces = self.surfaces_of(&[CoffeeTable, TvStand, Shelf]);
        let s = *self.rng.pick(&bowl_surfaces);
        self.small_on_or_any(s, Bowl, None, &bowl_surfaces)?;
        self.place_box(&[Shelf, TvStand, CoffeeTable])?;
        let gs = self.rng.range(0.28, 0.36);
        let g = self
            .find_corner(gs, gs)
            .or_else(|| self.find_against(&SIDES, gs, gs, 0.05).map(|(_, r)| r))?;
        self.floor_object(GarbageCan, g);
        if let Some(r) = self.find_corner(0.35, 0.35) {
            let inst = self.add_instance(FloorLamp, r, true, [230, 210, 150]);
            let (cx, cz) = ((r.x0 + r.x1) / 2.0, (r.z0 + r.z1) / 2.0);
            self.part(
                inst,
                [cx - 0.12, 0.0, cz - 0.12],
                [cx + 0.12, 0.04, cz + 0.12],
                [50, 50, 50],
            );
            self.part(
                inst,
                [cx - 0.015, 0.04, cz - 0.015],
                [cx + 0.015, 1.4, cz + 0.015],
                [60, 60, 60],
            );
            let shade = jitter(&mut self.rng, [240, 225, 180], 0.05);
            self.part(inst, [r.x0, 1.4, r.z0], [r.x1, 1.7, r.z1], shade);
        }
        let windows = 1 + self.rng.below(2);
        let paintings = 1 + self.rng.below(2);
        self.wall_decor(windows, paintings);
        Some(())
    }
}
