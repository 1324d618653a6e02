//! The kitchen's layout.

use super::*;

impl Builder {
    pub(super) fn kitchen(&mut self) -> Option<()> {
        use ObjectClass::*;
        self.door_and_switch()?;
        // Counter run along one wall with the fridge at one end.
        let wall = *self.rng.pick(&SIDES);
        let len = self.wall_len(wall);
        let fw = self.rng.range(0.7, 0.85);
        let fd = 0.72;
        let run = (len - fw - 0.1).min(self.rng.range(2.4, 3.6));
        if run < 1.8 {
            return None;
        }
        let fridge_first = self.rng.chance(0.5);
        let start = self.rng.range(0.0, (len - run - fw).max(0.0));
        let (fridge_t, counter_t) = if fridge_first {
            (start, start + fw + 0.02)
        } else {
            (start + run + 0.02, start)
        };
        let fr = self.against(wall, fridge_t, fw, fd);
        let cr = self.against(wall, counter_t, run, 0.62);
        if !self.free(&fr) || !self.free(&cr) {
            return None;
        }
        self.taken.push(fr);
        self.taken.push(cr);
        let fh = self.rng.range(1.7, 1.95);
        self.fridge(fr, wall, fh);
        // Counter segments: counter, stove, counter, sink, counter.
        let body = self.tint(
            &[
                [240, 240, 235],
                [150, 110, 70],
                [80, 100, 120],
                [200, 190, 170],
            ],
            0.05,
        );
        let top = self.tint(&[[60, 60, 65], [210, 205, 200], [150, 140, 130]], 0.05);
        let h = 0.9;
        let stove_w = 0.6;
        let sink_w = 0.8;
        let rest = run - stove_w - sink_w;
        let a = rest * self.rng.range(0.35, 0.6);
        // Segment order along the run, measured from the fridge end.
        let segs = [
            (Some(CounterTop), a),
            (Some(Stove), stove_w),
            (Some(CounterTop), rest - a),
            (Some(KitchenSink), sink_w),
        ];
        let mut t = 0.0;
        let mut near_fridge_surface = None;
        for (k, &(class, w)) in segs.iter().enumerate() {
            let class = class.unwrap();
            let along = if fridge_first {
                counter_t + t
            } else {
                counter_t + run - t - w
            };
            t += w;
            if w < 0.2 {
                continue;
            }
            let r = self.against(wall, along, w, 0.62);
            match class {
                Stove => {
                    let sc = jitter(&mut self.rng, [70, 70, 75], 0.15);
                    let inst = self.cabinet(Stove, r, wall, h, sc, [30, 30, 32], 1);
                    self.surfaces.pop(); // nothing stands on the burners
                    let burners = [(0.12, 0.2), (0.58, 0.2), (0.12, 0.58), (0.58, 0.58)];
                    let mut boxes: Vec<LocalBox> = burners
                        .map(|(a, b)| ((a, a + 0.3), (b, b + 0.3), (h, h + 0.012), [15, 15, 15]))
                        .to_vec();
                    boxes.push(((0.0, 1.0), (0.0, 0.12), (h, h + 0.15), sc));
                    self.local_parts(Local::new(inst, r, wall), &boxes);
                }
                KitchenSink => {
                    let inst = self.cabinet(KitchenSink, r, wall, h, body, top, 2);
                    self.surfaces.pop();
                    let (basin, tap) = ([150, 160, 170], [190, 190, 195]);
                    self.local_parts(
                        Local::new(inst, r, wall),
                        &[
                            ((0.15, 0.85), (0.2, 0.8), (h, h + 0.006), basin),
                            ((0.47, 0.53), (0.05, 0.15), (h, h + 0.3), tap),
                            ((0.47, 0.53), (0.05, 0.35), (h + 0.25, h + 0.3), tap),
                        ],
                    );
                }
                _ => {
                    let drawers = (w / 0.45).round().max(1.0) as usize;
                    self.cabinet(CounterTop, r, wall, h, body, top, drawers);
                    if k == 0 {
                        near_fridge_surface = Some(self.surfaces.len() - 1);
                    }
                }
            }
        }
        // Upper cabinets over the run.
        let upper = self.add_instance(Cabinet, cr, false, body);
        let (umin, umax) = Self::local(cr, wall, 0.0, 1.0, 0.0, 0.55, 1.45, 2.15);
        self.part(upper, umin, umax, body);
        let fridge_end = {
            let (min, max) = Self::local(fr, wall, 0.0, 1.0, 0.5, 0.5, 0.0, 0.0);
            (min[0].min(max[0]), min[2].min(max[2]))
        };
        // Toaster and coffee machine on the counter next to the fridge.
        let counter_surfaces = self.surfaces_of(&[CounterTop]);
        let near = near_fridge_surface.or_else(|| counter_surfaces.first().copied())?;
        let (toaster_at, machine_at) = (
            (fridge_end.0, fridge_end.1, 0.9),
            (fridge_end.0, fridge_end.1, 1.1),
        );
        self.small_on_or_any(near, Toaster, Some(toaster_at), &counter_surfaces)?;
        self.small_on_or_any(near, CoffeeMachine, Some(machine_at), &counter_surfaces)?;
        let any_counter = *self.rng.pick(&counter_surfaces);
        self.small_on_or_any(any_counter, Microwave, None, &counter_surfaces)?;
        // Dining table with chairs in the free middle.
        let tw = self.rng.range(0.9, 1.5);
        let td = self.rng.range(0.7, 0.95);
        let (tw, td) = if self.rng.chance(0.5) {
            (tw, td)
        } else {
            (td, tw)
        };
        let tc = jitter(&mut self.rng, [150, 105, 65], 0.25);
        if let Some(r) = self.find_floor(tw, td, 0.9, 0.55) {
            self.table(DiningTable, r, 0.75, tc);
            let cc = jitter(&mut self.rng, tc, 0.15);
            let cs = 0.42;
            let (cx, cz) = ((r.x0 + r.x1) / 2.0, (r.z0 + r.z1) / 2.0);
            let mut seats = vec![
                (
                    Rect::new(cx - cs / 2.0, r.z0 - cs - 0.05, cx + cs / 2.0, r.z0 - 0.05),
                    Side::North,
                ),
                (
                    Rect::new(cx - cs / 2.0, r.z1 + 0.05, cx + cs / 2.0, r.z1 + cs + 0.05),
                    Side::South,
                ),
                (
                    Rect::new(r.x0 - cs - 0.05, cz - cs / 2.0, r.x0 - 0.05, cz + cs / 2.0),
                    Side::East,
                ),
                (
                    Rect::new(r.x1 + 0.05, cz - cs / 2.0, r.x1 + cs + 0.05, cz + cs / 2.0),
                    Side::West,
                ),
            ];
            self.rng.shuffle(&mut seats);
            let n = 2 + self.rng.below(3);
            for &(cr, _) in seats.iter().take(n) {
                if self.free(&cr) {
                    self.taken.push(cr);
                    // The back is on the side away from the table.
                    let back = if cr.z1 <= r.z0 {
                        Side::South
                    } else if cr.z0 >= r.z1 {
                        Side::North
                    } else if cr.x1 <= r.x0 {
                        Side::West
                    } else {
                        Side::East
                    };
                    self.chair(cr, back, cc);
                }
            }
        }
        // Bowl on the table or a counter; box on the floor, a counter or the table.
        let bowl_surfaces = self.surfaces_of(&[DiningTable, CounterTop]);
        let s = *self.rng.pick(&bowl_surfaces);
        self.small_on_or_any(s, Bowl, None, &bowl_surfaces)?;
        self.place_box(&[DiningTable, CounterTop])?;
        // Garbage can on the floor near the counter's end or in a corner.
        let gs = self.rng.range(0.28, 0.38);
        let g = self
            .find_against(&[wall], gs, gs, 0.05)
            .map(|(_, r)| r)
            .or_else(|| self.find_corner(gs, gs))?;
        self.floor_object(GarbageCan, g);
        let windows = 1 + self.rng.below(2);
        let paintings = self.rng.below(2);
        self.wall_decor(windows, paintings);
        Some(())
    }
}
