//! Small line plots (learning curves), SVG or raster, written by hand so they need no plotting
//! crate.

use crate::image::Image;

/// Learning curve from a training JSONL log: running training Success (mean over 50 updates) and
/// validation Success against episodes.
pub fn learning_curve_svg(jsonl: &str, title: &str) -> String {
    let mut train: Vec<(f64, f64)> = Vec::new();
    let mut val: Vec<(f64, f64)> = Vec::new();
    let mut window: Vec<f64> = Vec::new();
    for line in jsonl.lines() {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        let Some(ep) = v["episodes"].as_f64() else {
            continue;
        };
        if let Some(s) = v["train_success"].as_f64() {
            window.push(s);
            if window.len() > 50 {
                window.remove(0);
            }
            train.push((ep, window.iter().sum::<f64>() / window.len() as f64));
        }
        if let Some(s) = v["val_success"].as_f64() {
            val.push((ep, s));
        }
    }
    line_plot(
        title,
        "training episodes",
        "Success (%)",
        &[
            ("train (running mean)", "#1f77b4", &train),
            ("validation", "#d62728", &val),
        ],
    )
}

/// Validation points (episodes, Success) of a training JSONL log.
pub fn validation_points(jsonl: &str) -> Vec<(f64, f64)> {
    validation_points_against(jsonl, |v| v["episodes"].as_f64())
}

/// (x, validation Success) of each line of a training JSONL log that has both.
fn validation_points_against(
    jsonl: &str,
    x: impl Fn(&serde_json::Value) -> Option<f64>,
) -> Vec<(f64, f64)> {
    jsonl
        .lines()
        .filter_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
        .filter_map(|v| Some((x(&v)?, v["val_success"].as_f64()?)))
        .collect()
}

/// Distinguishable line colours (Tableau 10, black, light blue): one per run of the
/// reproduction's 12, cycled beyond.
const PALETTE: [&str; 12] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf", "#000000", "#aec7e8",
];

/// Validation Success against training episodes for several runs on one chart: `runs` are
/// (label, JSONL log) pairs.
pub fn validation_curves_svg(title: &str, runs: &[(String, String)]) -> String {
    let points: Vec<Vec<(f64, f64)>> = runs.iter().map(|(_, log)| validation_points(log)).collect();
    let series = run_series(runs, &points);
    line_plot(
        title,
        "training episodes",
        "validation Success (%)",
        &series,
    )
}

/// One named, coloured series of (x, y) points.
pub type Series<'a> = (&'a str, &'a str, &'a [(f64, f64)]);

/// Round gridlines for an x axis whose data reach `xmax`: multiples of a step of 1, 2, 2.5 or 5
/// times a power of ten, the fewest (at most six) that reach `xmax`, from 0. A chart of 138,624
/// episodes gets 0, 25000, …, 150000 rather than fifths of 138,624.
fn x_ticks(xmax: f64) -> Vec<f64> {
    let xmax = xmax.max(f64::MIN_POSITIVE);
    let mut magnitude = 10f64.powf((xmax / 6.0).log10().floor());
    let step = loop {
        if let Some(m) = [1.0, 2.0, 2.5, 5.0]
            .iter()
            .map(|m| m * magnitude)
            .find(|step| (xmax / step).ceil() <= 6.0)
        {
            break m;
        }
        magnitude *= 10.0;
    };
    let n = (xmax / step - 1e-9).ceil().max(1.0) as usize;
    (0..=n).map(|k| step * k as f64).collect()
}

/// The axes' ends of a plot of `series`: x to the data's maximum (at least 1), y to the data's
/// maximum (at least 10) rounded up to a multiple of 5, so the five gridlines fall on whole
/// numbers and their labels are exact.
fn axis_maxima(series: &[Series]) -> (f64, f64) {
    let xmax = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.0))
        .fold(1.0f64, f64::max);
    let ymax = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.1))
        .fold(10.0f64, f64::max);
    (xmax, (ymax / 5.0).ceil() * 5.0)
}

/// One series per run, in the palette's colours: `runs` are (label, log) pairs, `points` each
/// run's points.
fn run_series<'a>(runs: &'a [(String, String)], points: &'a [Vec<(f64, f64)>]) -> Vec<Series<'a>> {
    labelled_series(runs.iter().map(|(label, _)| label.as_str()), points)
}

/// One series per label, in the palette's colours, with the matching points.
fn labelled_series<'a>(
    labels: impl Iterator<Item = &'a str>,
    points: &'a [Vec<(f64, f64)>],
) -> Vec<Series<'a>> {
    labels
        .zip(points)
        .enumerate()
        .map(|(k, (label, pts))| (label, PALETTE[k % PALETTE.len()], pts.as_slice()))
        .collect()
}

/// A line plot of named series; y from 0 to the data's maximum (at least 10).
pub fn line_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 420.0, 60.0, 20.0, 40.0, 50.0);
    let (xmax, ymax) = axis_maxima(series);
    let px = |x: f64| ml + (w - ml - mr) * x / xmax;
    let py = |y: f64| h - mb - (h - mt - mb) * y / ymax;
    let mut svg = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    svg += &format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        xml(title)
    );
    for k in 0..=5 {
        let y = ymax * k as f64 / 5.0;
        svg += &format!("<line x1=\"{ml}\" x2=\"{}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{:.0}</text>\n", w - mr, py(y), py(y), ml - 6.0, py(y) + 4.0, y);
        let x = xmax * k as f64 / 5.0;
        svg += &format!(
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{:.0}</text>\n",
            px(x),
            h - mb + 18.0,
            x
        );
    }
    svg += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
        w / 2.0,
        h - 10.0,
        xml(xlabel)
    );
    svg += &format!("<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">{}</text>\n", h / 2.0, h / 2.0, xml(ylabel));
    for (k, (name, colour, pts)) in series.iter().enumerate() {
        if !pts.is_empty() {
            let d: Vec<String> = pts
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            svg += &format!(
                "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" points=\"{}\"/>\n",
                d.join(" ")
            );
        }
        let ly = mt + 8.0 + 16.0 * k as f64;
        svg += &format!("<line x1=\"{}\" x2=\"{}\" y1=\"{ly}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"3\"/><text x=\"{}\" y=\"{}\">{}</text>\n", ml + 10.0, ml + 30.0, ml + 36.0, ly + 4.0, xml(name));
    }
    svg + "</svg>\n"
}

/// Validation points (training minutes, Success) of a training JSONL log (`elapsed_s` of each
/// line that has `val_success`).
pub fn validation_points_by_minutes(jsonl: &str) -> Vec<(f64, f64)> {
    validation_points_against(jsonl, |v| Some(v["elapsed_s"].as_f64()? / 60.0))
}

fn hex_colour(c: &str) -> [u8; 3] {
    let v = u32::from_str_radix(c.trim_start_matches('#'), 16).unwrap_or(0);
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// [`line_plot`] as a raster image (for PNG files): the same axes, gridlines, legend and
/// colours, with the 5×7 font. Each point is marked with a small square.
pub fn line_plot_image(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> Image {
    let (w, h, ml, mr, mt, mb) = (900i64, 540i64, 70i64, 24i64, 68i64, 60i64);
    let (data_xmax, ymax) = axis_maxima(series);
    let xticks = x_ticks(data_xmax);
    let xmax = *xticks
        .last()
        .expect("x_ticks gives at least 0 and one step");
    let px = |x: f64| (ml as f64 + (w - ml - mr) as f64 * x / xmax) as f32;
    let py = |y: f64| (h as f64 - mb as f64 - (h - mt - mb) as f64 * y / ymax) as f32;
    let (black, grey) = ([0, 0, 0], [221, 221, 221]);
    let mut img = Image::new(w as usize, h as usize, [255, 255, 255]);
    let tw = Image::text_width(title, 2);
    img.text((w - tw) / 2, 14, title, 2, black);
    for k in 0..=5 {
        let y = ymax * k as f64 / 5.0;
        img.line(ml as f32, py(y), (w - mr) as f32, py(y), 1, grey);
        let label = format!("{y:.0}");
        img.text(
            ml - 8 - Image::text_width(&label, 2),
            py(y) as i64 - 7,
            &label,
            2,
            black,
        );
    }
    // As many decimals as the step has (0.2: one, 0.25: two; 25000: none).
    let step = xticks[1];
    let decimals = (0..4)
        .find(|&d| {
            let scaled = step * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6
        })
        .unwrap_or(4) as usize;
    for &x in &xticks {
        let label = format!("{x:.decimals$}");
        let lw = Image::text_width(&label, 2);
        // Centred under its tick, but kept inside the image (the last one would overhang).
        let left = (px(x) as i64 - lw / 2).min(w - lw - 2);
        img.text(left, h - mb + 10, &label, 2, black);
    }
    img.line(ml as f32, py(0.0), (w - mr) as f32, py(0.0), 1, black);
    img.line(ml as f32, py(0.0), ml as f32, py(ymax), 1, black);
    let xw = Image::text_width(xlabel, 2);
    img.text((w - xw) / 2, h - 24, xlabel, 2, black);
    img.text(8, mt - 24, ylabel, 2, black);
    for (_, colour, pts) in series {
        let c = hex_colour(colour);
        for pair in pts.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            img.line(px(a.0), py(a.1), px(b.0), py(b.1), 2, c);
        }
        for &(x, y) in pts.iter() {
            let (cx, cy) = (px(x) as i64, py(y) as i64);
            img.fill_rect(cx - 3, cy - 3, cx + 4, cy + 4, c);
        }
    }
    // The legend goes on a white box in the plot's corner that covers the least data.
    let (bw, bh) = legend_size(series);
    let (left, right, top, bottom) = (ml + 4, w - mr - bw - 4, mt + 2, py(0.0) as i64 - bh - 4);
    let corners = [(left, top), (right, top), (right, bottom), (left, bottom)];
    let drawn: Vec<(f32, f32)> = series
        .iter()
        .flat_map(|s| s.2.windows(2).flat_map(|p| segment_samples(p[0], p[1])))
        .chain(series.iter().flat_map(|s| s.2.iter().copied()))
        .map(|(x, y)| (px(x), py(y)))
        .collect();
    let (lx, ly) = corners[least_covered(&corners, (bw, bh), &drawn)];
    img.fill_rect(lx, ly, lx + bw, ly + bh, [255, 255, 255]);
    img.stroke_rect(lx, ly, lx + bw, ly + bh, grey);
    for (k, (name, colour, _)) in series.iter().enumerate() {
        let y = ly + 10 + 22 * k as i64;
        img.fill_rect(lx + 8, y, lx + 36, y + 4, hex_colour(colour));
        img.text(lx + 44, y - 5, name, 2, black);
    }
    img
}

/// The raster legend's box (width, height) in pixels: a swatch and a label per series.
fn legend_size(series: &[Series]) -> (i64, i64) {
    let label = series
        .iter()
        .map(|s| Image::text_width(s.0, 2))
        .max()
        .unwrap_or(0);
    (44 + label + 8, 22 * series.len() as i64 + 4)
}

/// Points along a drawn segment (in data coordinates), so that a line counts as covering the
/// places it crosses, not only its ends.
fn segment_samples(a: (f64, f64), b: (f64, f64)) -> impl Iterator<Item = (f64, f64)> {
    (1..8).map(move |k| {
        let t = k as f64 / 8.0;
        (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
    })
}

/// Which of the candidate top-left `corners` puts a box of `size` over the fewest of the drawn
/// pixel positions; the first such corner on a tie.
fn least_covered(corners: &[(i64, i64)], size: (i64, i64), drawn: &[(f32, f32)]) -> usize {
    let covered = |&(x, y): &(i64, i64)| {
        drawn
            .iter()
            .filter(|&&(px, py)| {
                let (px, py) = (px as i64, py as i64);
                (x - 4..=x + size.0 + 4).contains(&px) && (y - 4..=y + size.1 + 4).contains(&py)
            })
            .count()
    };
    (0..corners.len())
        .min_by_key(|&k| (covered(&corners[k]), k))
        .expect("at least one corner")
}

/// Validation Success against training minutes for several runs on one raster chart: `runs`
/// are (label, JSONL log) pairs.
pub fn validation_by_minutes_image(title: &str, runs: &[(String, String)]) -> Image {
    let points: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|(_, log)| validation_points_by_minutes(log))
        .collect();
    let series = run_series(runs, &points);
    line_plot_image(title, "training minutes", "validation Success (%)", &series)
}

/// Validation Success against the episodes each run's policy has trained, for several runs on
/// one raster chart: `runs` are (label, JSONL log, episodes trained before the log's first)
/// triples. The third is the episodes of the policy a run started from (`train --init`; 0 for a
/// run from scratch), so that an adaptive phase's curve continues its base's.
pub fn validation_by_episodes_image(title: &str, runs: &[(String, String, f64)]) -> Image {
    let points: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|(_, log, start)| {
            validation_points(log)
                .into_iter()
                .map(|(x, y)| (x + start, y))
                .collect()
        })
        .collect();
    let series = labelled_series(runs.iter().map(|(label, _, _)| label.as_str()), &points);
    line_plot_image(title, "episodes trained", "validation Success (%)", &series)
}

/// The mean validation Success of `points` (episodes, Success) over each stretch of episodes
/// between consecutive `edges` (a point at x counts in the stretch lo < x ≤ hi), with the number
/// of validations averaged; `None` for a stretch without any.
pub fn validation_means_over(points: &[(f64, f64)], edges: &[f64]) -> Vec<Option<(f64, usize)>> {
    edges
        .windows(2)
        .map(|e| {
            let inside: Vec<f64> = points
                .iter()
                .filter(|p| e[0] < p.0 && p.0 <= e[1])
                .map(|p| p.1)
                .collect();
            (!inside.is_empty()).then(|| {
                (
                    inside.iter().sum::<f64>() / inside.len() as f64,
                    inside.len(),
                )
            })
        })
        .collect()
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn curve_has_both_series() {
        let log = "{\"episodes\":12,\"train_success\":10.0}\n{\"episodes\":24,\"train_success\":20.0,\"val_success\":15.0}\n";
        let svg = learning_curve_svg(log, "t & <x>");
        assert!(svg.starts_with("<svg"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("t &amp; &lt;x&gt;"));
    }

    #[test]
    fn validation_curves_draw_one_line_per_run_from_its_val_points() {
        let a = "{\"episodes\":12,\"train_success\":10.0}\n{\"episodes\":24,\"val_success\":15.0}\n{\"episodes\":36,\"val_success\":25.5}\n";
        let b = "{\"episodes\":24,\"val_success\":5.0}\n";
        assert_eq!(validation_points(a), [(24.0, 15.0), (36.0, 25.5)]);
        let svg = validation_curves_svg(
            "v",
            &[
                ("ours s1".into(), a.into()),
                ("baseline s1".into(), b.into()),
            ],
        );
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("ours s1") && svg.contains("baseline s1"));
        assert!(svg.contains(PALETTE[0]) && svg.contains(PALETTE[1]));
    }

    #[test]
    fn the_minutes_chart_reads_elapsed_time_and_draws_each_run_in_its_colour() {
        let a = "{\"episodes\":12,\"elapsed_s\":30.0}\n{\"episodes\":24,\"elapsed_s\":120.0,\"val_success\":15.0}\n{\"episodes\":36,\"elapsed_s\":600.0,\"val_success\":20.0}\n";
        let b = "{\"episodes\":24,\"elapsed_s\":300.0,\"val_success\":5.0}\n";
        assert_eq!(validation_points_by_minutes(a), [(2.0, 15.0), (10.0, 20.0)]);
        let img =
            validation_by_minutes_image("v", &[("a".into(), a.into()), ("b".into(), b.into())]);
        let count = |c: [u8; 3]| img.rgb.chunks(3).filter(|p| *p == c).count();
        assert!(
            count(hex_colour(PALETTE[0])) > 100,
            "run a's line and points"
        );
        assert!(
            count(hex_colour(PALETTE[1])) > 40,
            "run b's point and legend"
        );
        assert_eq!(&img.to_png()[1..4], b"PNG");
    }

    #[test]
    fn the_episodes_chart_starts_each_run_after_the_episodes_of_its_init_policy() {
        let base =
            "{\"episodes\":12,\"val_success\":10.0}\n{\"episodes\":48,\"val_success\":30.0}\n";
        let adaptive = "{\"episodes\":12,\"val_success\":40.0}\n";
        let runs = [
            ("base".to_string(), base.to_string(), 0.0),
            ("adaptive".to_string(), adaptive.to_string(), 48.0),
        ];
        let img = validation_by_episodes_image("v", &runs);
        let (w, h, ml, mr, mt, mb) = (900.0, 540.0, 70.0, 24.0, 68.0, 60.0);
        // x runs to 60 (48 + 12), y to 40: the adaptive point's square sits at the top right.
        let (px, py) = (
            ml + (w - ml - mr) * 60.0 / 60.0,
            h - mb - (h - mt - mb) * 40.0 / 40.0,
        );
        let at = |x: f64, y: f64| {
            let i = (y as usize * img.width + x as usize) * 3;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        assert_eq!(
            at(px - 1.0, py),
            hex_colour(PALETTE[1]),
            "the adaptive run's point, moved by 48"
        );
        // Unmoved, it would sit at x = 12 of 60.
        let unmoved = ml + (w - ml - mr) * 12.0 / 60.0;
        assert_ne!(at(unmoved, py), hex_colour(PALETTE[1]));
        assert_eq!(
            at(
                ml + (w - ml - mr) * 48.0 / 60.0,
                h - mb - (h - mt - mb) * 30.0 / 40.0
            ),
            hex_colour(PALETTE[0]),
            "the base's last point"
        );
    }

    #[test]
    fn the_raster_legend_moves_to_the_corner_the_data_leaves_empty() {
        // Data along the top from the left edge, and across the bottom right: the top right is free.
        let (w, ml, mr, mt) = (900i64, 70i64, 24i64, 68i64);
        let high: Vec<(f64, f64)> = (0..=40).map(|k| (k as f64, 100.0)).collect();
        let low: Vec<(f64, f64)> = (60..=100).map(|k| (k as f64, 0.0)).collect();
        let series = [
            ("high", PALETTE[0], &high[..]),
            ("low", PALETTE[1], &low[..]),
        ];
        let img = line_plot_image("t", "x", "y", &series);
        let (bw, _) = legend_size(&series);
        let at = |x: i64, y: i64| {
            let i = (y as usize * img.width + x as usize) * 3;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        let (right, top) = (w - mr - bw - 4, mt + 2);
        assert_eq!(
            at(right + 20, top + 11),
            hex_colour(PALETTE[0]),
            "first swatch, top right"
        );
        assert_eq!(
            at(right + 20, top + 33),
            hex_colour(PALETTE[1]),
            "second swatch"
        );
        assert_eq!(
            at(right + 2, top + 2),
            [255, 255, 255],
            "the legend's white box"
        );
        // The top-left corner keeps the data drawn there: no legend box painted over it.
        // y = 100 is the axis's top (its maximum), at the top margin.
        let y_top = mt;
        assert_eq!(at(ml + 60, y_top), hex_colour(PALETTE[0]));
    }

    #[test]
    fn stretch_means_take_each_validation_once_by_its_upper_edge() {
        let pts = [(10.0, 20.0), (20.0, 30.0), (25.0, 50.0), (40.0, 70.0)];
        let means = validation_means_over(&pts, &[0.0, 20.0, 30.0, 35.0, 40.0]);
        assert_eq!(
            means,
            [Some((25.0, 2)), Some((50.0, 1)), None, Some((70.0, 1))]
        );
        assert!(validation_means_over(&pts, &[0.0]).is_empty());
    }

    #[test]
    fn the_least_covered_corner_counts_only_what_falls_inside_its_box() {
        let corners = [(0, 0), (100, 0), (100, 100)];
        let drawn = [(10.0, 10.0), (110.0, 5.0), (112.0, 20.0), (300.0, 300.0)];
        assert_eq!(least_covered(&corners, (30, 30), &drawn), 2);
        assert_eq!(
            least_covered(&corners, (30, 30), &[]),
            0,
            "the first corner on a tie"
        );
    }

    #[test]
    fn x_ticks_are_round_steps_from_zero_reaching_the_data() {
        assert_eq!(
            x_ticks(138_624.0),
            [0.0, 25e3, 50e3, 75e3, 100e3, 125e3, 150e3]
        );
        assert_eq!(x_ticks(240_000.0), [0.0, 50e3, 100e3, 150e3, 200e3, 250e3]);
        assert_eq!(x_ticks(60.0), [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        let unit = x_ticks(1.0);
        assert_eq!(unit.len(), 6);
        assert!((unit[1] - 0.2).abs() < 1e-12 && (unit[5] - 1.0).abs() < 1e-12);
        for xmax in [0.37, 7.0, 13.0, 99.0, 101.0, 4_506_295.0] {
            let t = x_ticks(xmax);
            let step = t[1];
            let mantissa = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 2.5, 5.0]
                    .iter()
                    .any(|m| (m - mantissa).abs() < 1e-9),
                "{xmax}: step {step}"
            );
            assert!(t.len() <= 7 && *t.last().unwrap() >= xmax, "{xmax}: {t:?}");
            assert!(
                t[t.len() - 2] < xmax,
                "{xmax}: no tick past the first one to reach it"
            );
        }
    }

    #[test]
    fn y_labels_are_exact_values_of_their_gridlines() {
        // Data up to 10.4: the axis runs to 15, gridlines every 3.
        let pts = [(1.0, 2.0), (2.0, 10.4)];
        let svg = line_plot("t", "x", "y", &[("a", "#000", &pts)]);
        let labels: Vec<&str> = svg
            .split("text-anchor=\"end\">")
            .skip(1)
            .map(|t| t.split('<').next().unwrap())
            .collect();
        assert_eq!(labels, ["0", "3", "6", "9", "12", "15"]);
    }
}
