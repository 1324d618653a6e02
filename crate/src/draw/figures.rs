//! Raster figures for the paper's Figures 2, 4 and 5 (`figures` binary): an attention map over
//! the agent's view, the β-proportion chart, and labelled panels. Plain data in, `Image` out; no
//! model, so it builds everywhere the simulator does.

use crate::image::Image;

/// Side of the attention grid (the paper's n_v).
const GRID: usize = 7;

/// Colour of a value in 0..=1 on a dark-blue → red → yellow ramp (the page's overlay ramp).
pub fn heat_colour(v: f32) -> [u8; 3] {
    let v = v.clamp(0.0, 1.0);
    let stops: [(f32, [f32; 3]); 4] = [
        (0.0, [20.0, 20.0, 120.0]),
        (0.4, [200.0, 30.0, 60.0]),
        (0.75, [250.0, 150.0, 20.0]),
        (1.0, [255.0, 250.0, 120.0]),
    ];
    let k = stops.iter().rposition(|s| s.0 <= v).unwrap_or(0).min(2);
    let (a, b) = (stops[k], stops[k + 1]);
    let t = (v - a.0) / (b.0 - a.0);
    let mix = |i: usize| (a.1[i] + (b.1[i] - a.1[i]) * t).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Bilinear value of the 7×7 map `cells` (row-major, cell centres at half-integers) at the
/// image position (x, y) of a `size`² image.
fn bilinear(cells: &[f32], x: f32, y: f32, size: usize) -> f32 {
    let u = (x + 0.5) / size as f32 * GRID as f32 - 0.5;
    let v = (y + 0.5) / size as f32 * GRID as f32 - 0.5;
    let (u0, v0) = (u.floor(), v.floor());
    let (fu, fv) = (u - u0, v - v0);
    let at = |c: f32, r: f32| {
        let c = (c.max(0.0) as usize).min(GRID - 1);
        let r = (r.max(0.0) as usize).min(GRID - 1);
        cells[r * GRID + c]
    };
    let top = at(u0, v0) * (1.0 - fu) + at(u0 + 1.0, v0) * fu;
    let bottom = at(u0, v0 + 1.0) * (1.0 - fu) + at(u0 + 1.0, v0 + 1.0) * fu;
    top * (1.0 - fv) + bottom * fv
}

/// The agent's view with a 7×7 attention map over it, smoothly upsampled and min–max scaled
/// (as the page draws it), at opacity `alpha`. Returns the image and the map's (min, max).
pub fn attention_overlay(view: &Image, cells: &[f32], alpha: f32) -> (Image, f32, f32) {
    assert_eq!(cells.len(), GRID * GRID, "an attention map has 49 cells");
    assert_eq!(view.width, view.height, "views are square");
    let lo = cells.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = cells.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = (hi - lo).max(1e-12);
    let mut out = view.clone();
    for y in 0..view.height {
        for x in 0..view.width {
            let v = (bilinear(cells, x as f32, y as f32, view.width) - lo) / span;
            out.blend(x as i64, y as i64, heat_colour(v), alpha);
        }
    }
    (out, lo, hi)
}

/// The share of each β unit in one step, |β_k| / Σ|β| (the page's β chart); `None` when β is 0.
pub fn beta_shares(beta: &[f32]) -> Option<[f32; 3]> {
    let total: f32 = beta.iter().map(|b| b.abs()).sum();
    (total > 0.0).then(|| {
        [
            beta[0].abs() / total,
            beta[1].abs() / total,
            beta[2].abs() / total,
        ]
    })
}

pub const UNIT_COLOURS: [[u8; 3]; 3] = [[214, 39, 40], [44, 160, 44], [31, 119, 180]];
pub const UNIT_NAMES: [&str; 3] = ["target", "action", "memory"];

/// Stacked bars of the mean β shares per step (Fig. 5): `shares[t]` is the mean share of each
/// unit at step t+1 and `counts[t]` how many episodes were still running then.
pub fn beta_chart(shares: &[[f32; 3]], counts: &[usize], title: &str) -> Image {
    let labels: Vec<u32> = (1..=shares.len() as u32).collect();
    let axis = BarAxis {
        labels: &labels,
        title: "step of the episode",
        counted: "episodes running:",
    };
    beta_bars(shares, counts, &axis, title)
}

/// The x axis of [`beta_bars`]: each bar's label, the axis title, and what the counts count.
pub struct BarAxis<'a> {
    pub labels: &'a [u32],
    pub title: &'a str,
    pub counted: &'a str,
}

/// Stacked bars of mean β shares, one bar per x value: `shares[i]` the mean share of each unit
/// at `axis.labels[i]`, `counts[i]` how many steps the mean is over (first and last printed).
pub fn beta_bars(shares: &[[f32; 3]], counts: &[usize], axis: &BarAxis, title: &str) -> Image {
    let (w, h) = (900i64, 420i64);
    let (left, right, top, bottom) = (60i64, 150i64, 40i64, 50i64);
    let mut im = Image::new(w as usize, h as usize, [255, 255, 255]);
    im.text(left, 12, title, 2, [0, 0, 0]);
    let plot_w = w - left - right;
    let plot_h = h - top - bottom;
    let n = shares.len().max(1) as i64;
    for (t, s) in shares.iter().enumerate() {
        let x0 = left + t as i64 * plot_w / n;
        let x1 = (left + (t as i64 + 1) * plot_w / n - 1).max(x0 + 1);
        let mut y = (top + plot_h) as f32;
        for k in 0..3 {
            let y1 = y - s[k] * plot_h as f32;
            im.fill_rect(x0, y1.round() as i64, x1, y.round() as i64, UNIT_COLOURS[k]);
            y = y1;
        }
    }
    // Axes, ticks and labels.
    im.fill_rect(left - 1, top, left, top + plot_h + 1, [0, 0, 0]);
    im.fill_rect(
        left - 1,
        top + plot_h,
        left + plot_w,
        top + plot_h + 1,
        [0, 0, 0],
    );
    for q in 0..=4 {
        let y = top + plot_h - q * plot_h / 4;
        im.fill_rect(left - 5, y, left - 1, y + 1, [0, 0, 0]);
        let label = format!("{}%", q * 25);
        im.text(
            left - 8 - Image::text_width(&label, 1),
            y - 3,
            &label,
            1,
            [0, 0, 0],
        );
    }
    let tick_every = if n > 40 { 10 } else { 5 };
    let label_at = |t: usize| axis.labels.get(t).copied().unwrap_or(t as u32 + 1);
    // Every tick_every-th label, the first bar's and label 1 (the step chart's first step, the
    // distance chart's last).
    let ticked = |t: i64| {
        let l = label_at(t as usize);
        t == 0 || l == 1 || l % tick_every as u32 == 0
    };
    for t in (0..n).filter(|&t| ticked(t)) {
        let x = left + t * plot_w / n + plot_w / n / 2;
        im.fill_rect(x, top + plot_h, x + 1, top + plot_h + 5, [0, 0, 0]);
        let label = format!("{}", label_at(t as usize));
        im.text(
            x - Image::text_width(&label, 1) / 2,
            top + plot_h + 8,
            &label,
            1,
            [0, 0, 0],
        );
    }
    im.text(
        left + plot_w / 2 - Image::text_width(axis.title, 1) / 2,
        h - 22,
        axis.title,
        1,
        [0, 0, 0],
    );
    for k in 0..3 {
        let y = top + 10 + k as i64 * 22;
        im.fill_rect(
            left + plot_w + 14,
            y,
            left + plot_w + 28,
            y + 14,
            UNIT_COLOURS[k],
        );
        im.text(left + plot_w + 34, y + 4, UNIT_NAMES[k], 1, [0, 0, 0]);
    }
    if let (Some(first), Some(last)) = (counts.first(), counts.last()) {
        let grey = [90, 90, 90];
        let (x, last_at) = (left + plot_w + 14, label_at(counts.len() - 1));
        im.text(x, top + 90, axis.counted, 1, grey);
        im.text(
            x,
            top + 104,
            &format!("{first} at {}", label_at(0)),
            1,
            grey,
        );
        im.text(x, top + 116, &format!("{last} at {last_at}"), 1, grey);
    }
    im
}

/// `img` with a caption band of `lines` above it, widened to fit the longest line.
pub fn captioned(img: &Image, lines: &[String]) -> Image {
    let band = 6 + 12 * lines.len() as i64;
    let text = lines
        .iter()
        .map(|l| Image::text_width(l, 1) + 6)
        .max()
        .unwrap_or(0);
    let width = img.width.max(text as usize);
    let mut out = Image::new(width, img.height + band as usize, [255, 255, 255]);
    for (i, l) in lines.iter().enumerate() {
        out.text(3, 4 + 12 * i as i64, l, 1, [0, 0, 0]);
    }
    out.blit(img, 0, band);
    out
}

/// Lays images out left to right with `gap` pixels between them, tops aligned.
pub fn row(images: &[Image], gap: usize) -> Image {
    let w = images.iter().map(|i| i.width).sum::<usize>() + gap * images.len().saturating_sub(1);
    let h = images.iter().map(|i| i.height).max().unwrap_or(1);
    let mut out = Image::new(w.max(1), h, [255, 255, 255]);
    let mut x = 0;
    for im in images {
        out.blit(im, x as i64, 0);
        x += im.width + gap;
    }
    out
}

/// Stacks images top to bottom with `gap` pixels between them, left aligned.
pub fn column(images: &[Image], gap: usize) -> Image {
    let h = images.iter().map(|i| i.height).sum::<usize>() + gap * images.len().saturating_sub(1);
    let w = images.iter().map(|i| i.width).max().unwrap_or(1);
    let mut out = Image::new(w, h.max(1), [255, 255, 255]);
    let mut y = 0;
    for im in images {
        out.blit(im, 0, y as i64);
        y += im.height + gap;
    }
    out
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    fn pixel(im: &Image, x: usize, y: usize) -> [u8; 3] {
        let i = (y * im.width + x) * 3;
        [im.rgb[i], im.rgb[i + 1], im.rgb[i + 2]]
    }

    #[test]
    fn overlay_is_hottest_over_the_attended_cell() {
        // 21 px per cell: pixel (115, 52) is the exact centre of row 2, column 5.
        let view = Image::new(147, 147, [128, 128, 128]);
        let mut cells = vec![0.01f32; 49];
        cells[2 * 7 + 5] = 0.5;
        let (im, lo, hi) = attention_overlay(&view, &cells, 1.0);
        assert_eq!((lo, hi), (0.01, 0.5));
        assert_eq!(pixel(&im, 115, 52), heat_colour(1.0));
        assert_eq!(pixel(&im, 10, 140), heat_colour(0.0));
        assert_ne!(pixel(&im, 115 - 21, 52), heat_colour(1.0));
    }

    #[test]
    fn heat_ramp_is_continuous_and_ends_at_its_stops() {
        assert_eq!(heat_colour(0.0), [20, 20, 120]);
        assert_eq!(heat_colour(1.0), [255, 250, 120]);
        for i in 0..100 {
            let (a, b) = (
                heat_colour(i as f32 / 100.0),
                heat_colour((i + 1) as f32 / 100.0),
            );
            for k in 0..3 {
                assert!((a[k] as i32 - b[k] as i32).abs() <= 12, "jump at {i}");
            }
        }
    }

    #[test]
    fn beta_shares_sum_to_one_and_ignore_sign() {
        let s = beta_shares(&[-2.0, 1.0, 1.0]).unwrap();
        assert_eq!(s, [0.5, 0.25, 0.25]);
        assert!(beta_shares(&[0.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn beta_chart_stacks_the_shares() {
        // One step, all target: the bar is the target colour from the axis up to the top.
        let im = beta_chart(&[[1.0, 0.0, 0.0]], &[10], "t");
        assert_eq!(pixel(&im, 300, 45), UNIT_COLOURS[0]);
        assert_eq!(pixel(&im, 300, 360), UNIT_COLOURS[0]);
        let im = beta_chart(&[[0.0, 0.0, 1.0]], &[10], "t");
        assert_eq!(pixel(&im, 300, 200), UNIT_COLOURS[2]);
    }

    #[test]
    fn beta_bars_put_each_share_in_its_own_bar_in_order() {
        // Two bars labelled far to near: the left all memory, the right half target.
        let axis = BarAxis {
            labels: &[9, 1],
            title: "optimal actions left",
            counted: "views:",
        };
        let im = beta_bars(&[[0.0, 0.0, 1.0], [0.5, 0.5, 0.0]], &[5, 7], &axis, "t");
        // The plot spans x 60..750 and y 40..370: bar 0 is x 60..404, bar 1 x 405..749.
        assert_eq!(pixel(&im, 200, 60), UNIT_COLOURS[2]);
        assert_eq!(pixel(&im, 600, 360), UNIT_COLOURS[0]);
        assert_eq!(pixel(&im, 600, 60), UNIT_COLOURS[1]);
    }
}
