//! Object detections for the detector-augmented setting (Du et al. 2020, the paper's second
//! experiment): for each detector class, the best detection in the agent's view — its box in
//! pixels of the observation, a confidence, and the pixels behind it — taken from the renderer's
//! instance buffer. Perfect, or degraded as a real detector is ([`DetectorNoise`]): small
//! objects are missed more often, boxes jitter, confidence follows the visible area. Each pose's
//! detections are a function of the scene, the pose and a seed, so they can be cached per state
//! like the encoder's features ([`DetectionCache`]).

use crate::catalog::ObjectClass;
use crate::episodes::Episode;
use crate::observe::{CELL_PIXELS, GRID_CELLS, OBS_SIZE};
use crate::render::{render, Channels, Frame};
use crate::rng::Rng;
use crate::rules::{Action, Pose};
use crate::scene::{Scene, SceneId};
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The classes a detector reports: every catalogue class but the room's floor, walls and ceiling
/// (44; Du et al. detect 22 targets and context classes of AI2-THOR, this is our catalogue's
/// equivalent), in catalogue order.
pub fn detector_classes() -> Vec<ObjectClass> {
    use ObjectClass::*;
    ObjectClass::ALL
        .iter()
        .copied()
        .filter(|c| !matches!(c, Floor | Wall | Ceiling))
        .collect()
}

/// One class's best detection in a view: the instance with the most visible pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    pub class: ObjectClass,
    /// x1, y1, x2, y2 in pixels of the `OBS_SIZE` observation (x2, y2 exclusive), row 0 at the top.
    pub bbox: [f32; 4],
    /// In (0, 1]: 1 for a perfect detector.
    pub confidence: f32,
    /// The instance's visible pixels in the observation (before any degradation).
    pub pixels: u32,
}

/// How far detections fall short of the instance buffer. Areas are fractions of the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorNoise {
    /// The visible area at which a detection is missed half the time: an object covering area `a`
    /// is missed with probability `h / (h + a)`, so the smaller it shows, the likelier it is
    /// missed. 0: nothing is missed.
    pub miss_half_area: f32,
    /// Each box edge moves by up to this fraction of the box's side (uniform), inside the view.
    /// 0: exact boxes.
    pub box_jitter: f32,
    /// The visible area at and above which confidence is 1; below, confidence is the area over
    /// it (at least 0.01). 0: confidence 1.
    pub full_confidence_area: f32,
}

impl DetectorNoise {
    /// Exactly what the instance buffer shows.
    pub const PERFECT: DetectorNoise = DetectorNoise {
        miss_half_area: 0.0,
        box_jitter: 0.0,
        full_confidence_area: 0.0,
    };

    /// The tables' default: an object a 16-pixel cell wide (1/49 of the view) is missed a
    /// third of the time (half at 1% of the view), boxes off by up to 10% a side, full
    /// confidence from 5% of the view.
    pub const DEGRADED: DetectorNoise = DetectorNoise {
        miss_half_area: 0.01,
        box_jitter: 0.1,
        full_confidence_area: 0.05,
    };

    /// Refuses parameters out of range, naming them.
    pub fn validate(&self) -> Result<(), String> {
        let in_unit = |name: &str, v: f32| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(format!("detector {name} must be in [0, 1], not {v}"))
            }
        };
        in_unit("miss_half_area", self.miss_half_area)?;
        in_unit("box_jitter", self.box_jitter)?;
        in_unit("full_confidence_area", self.full_confidence_area)
    }

    /// The chance that a detection of an object showing `area` of the view is missed.
    pub fn miss_probability(&self, area: f32) -> f32 {
        if self.miss_half_area == 0.0 {
            0.0
        } else {
            self.miss_half_area / (self.miss_half_area + area)
        }
    }

    /// The confidence of a detection of an object showing `area` of the view.
    pub fn confidence(&self, area: f32) -> f32 {
        if self.full_confidence_area == 0.0 {
            1.0
        } else {
            (area / self.full_confidence_area).clamp(0.01, 1.0)
        }
    }
}

/// The best detection of every detector class present in `frame`'s instance buffer (rendered at
/// `OBS_SIZE`), in catalogue order, degraded by `noise` from a stream keyed by `seed`.
pub fn detections_in(
    scene: &Scene,
    frame: &Frame,
    noise: &DetectorNoise,
    seed: u64,
) -> Vec<Detection> {
    let size = frame.size;
    let n = scene.instances.len() + 1;
    let mut pixels = vec![0u32; n];
    let mut boxes = vec![[usize::MAX, usize::MAX, 0, 0]; n];
    for y in 0..size {
        for x in 0..size {
            let id = frame.instance[y * size + x] as usize;
            if id == 0 || id >= n {
                continue;
            }
            pixels[id] += 1;
            let b = &mut boxes[id];
            b[0] = b[0].min(x);
            b[1] = b[1].min(y);
            b[2] = b[2].max(x + 1);
            b[3] = b[3].max(y + 1);
        }
    }
    let classes = detector_classes();
    let mut best: HashMap<ObjectClass, usize> = HashMap::new();
    for inst in &scene.instances {
        let id = inst.id as usize;
        if id >= n || pixels[id] == 0 || !classes.contains(&inst.class) {
            continue;
        }
        let slot = best.entry(inst.class).or_insert(id);
        if pixels[id] > pixels[*slot] {
            *slot = id;
        }
    }
    let view = (size * size) as f32;
    let mut out = Vec::new();
    for class in classes {
        let Some(&id) = best.get(&class) else {
            continue;
        };
        let mut rng = Rng::derived(seed, &[class.id() as u64]);
        let area = pixels[id] as f32 / view;
        if rng.chance(noise.miss_probability(area)) {
            continue;
        }
        let b = boxes[id].map(|v| v as f32);
        let (w, h) = (b[2] - b[0], b[3] - b[1]);
        let mut jitter = |v: f32, side: f32| v + rng.range(-1.0, 1.0) * noise.box_jitter * side;
        let mut bbox = [
            jitter(b[0], w),
            jitter(b[1], h),
            jitter(b[2], w),
            jitter(b[3], h),
        ];
        let s = size as f32;
        bbox[0] = bbox[0].clamp(0.0, s - 1.0);
        bbox[1] = bbox[1].clamp(0.0, s - 1.0);
        bbox[2] = bbox[2].clamp(bbox[0] + 1.0, s);
        bbox[3] = bbox[3].clamp(bbox[1] + 1.0, s);
        out.push(Detection {
            class,
            bbox,
            confidence: noise.confidence(area),
            pixels: pixels[id],
        });
    }
    out
}

/// Intersection over union of two boxes (x1, y1, x2, y2).
pub fn iou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let area = |r: [f32; 4]| (r[2] - r[0]) * (r[3] - r[1]);
    let union = area(a) + area(b) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// The appearance of a detection: the mean of the encoder's cell features (`[49 × channels]`,
/// row-major cells of the 7 × 7 grid) over the cells its box overlaps.
pub fn appearance_under_box(cells: &[f32], channels: usize, bbox: [f32; 4]) -> Vec<f32> {
    assert_eq!(cells.len(), GRID_CELLS * GRID_CELLS * channels);
    let cell_of = |v: f32| ((v / CELL_PIXELS as f32) as usize).min(GRID_CELLS - 1);
    // x2 and y2 are exclusive: the last pixel inside is just below them.
    let (c0, c1) = (cell_of(bbox[0]), cell_of((bbox[2] - 1e-3).max(bbox[0])));
    let (r0, r1) = (cell_of(bbox[1]), cell_of((bbox[3] - 1e-3).max(bbox[1])));
    let mut out = vec![0.0f32; channels];
    let mut count = 0.0f32;
    for r in r0..=r1 {
        for c in c0..=c1 {
            let cell = &cells[(r * GRID_CELLS + c) * channels..][..channels];
            out.iter_mut().zip(cell).for_each(|(o, v)| *o += v);
            count += 1.0;
        }
    }
    out.iter_mut().for_each(|o| *o /= count);
    out
}

/// Values per class in [`detection_rows`]: the appearance, then box x1, y1, x2, y2 as fractions
/// of the view's side, then the confidence.
pub fn detection_row_width(channels: usize) -> usize {
    channels + 5
}

/// A view's detections as one row per detector class, in `classes`' order (the ORG agent's
/// input, docs/TRAINING.md "The detector setting"): the appearance under the box
/// ([`appearance_under_box`] over the encoder's `cells`), the box divided by the view's side,
/// and the confidence; a class not detected in the view is a row of zeros.
pub fn detection_rows(
    detections: &[Detection],
    classes: &[ObjectClass],
    cells: &[f32],
    channels: usize,
) -> Vec<f32> {
    let width = detection_row_width(channels);
    let mut rows = vec![0.0f32; classes.len() * width];
    for det in detections {
        let Some(k) = classes.iter().position(|&c| c == det.class) else {
            continue;
        };
        let row = &mut rows[k * width..(k + 1) * width];
        row[..channels].copy_from_slice(&appearance_under_box(cells, channels, det.bbox));
        for (v, b) in row[channels..channels + 4].iter_mut().zip(det.bbox) {
            *v = b / OBS_SIZE as f32;
        }
        row[channels + 4] = det.confidence;
    }
    rows
}

/// The target indicator over `classes` (1 on the target's row, 0 elsewhere; all 0 when the
/// target is not a detector class).
pub fn target_indicator(classes: &[ObjectClass], target: ObjectClass) -> Vec<f32> {
    classes
        .iter()
        .map(|&c| if c == target { 1.0 } else { 0.0 })
        .collect()
}

/// The detector a detector-setting policy sees (`train --detector`, recorded in its manifest):
/// [`DetectorNoise::DEGRADED`], the tables' default, or [`DetectorNoise::PERFECT`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Detector {
    Degraded,
    Perfect,
}

impl Detector {
    pub const ALL: [Detector; 2] = [Detector::Degraded, Detector::Perfect];

    pub fn name(self) -> &'static str {
        match self {
            Detector::Degraded => "degraded",
            Detector::Perfect => "perfect",
        }
    }

    pub fn parse(s: &str) -> Result<Detector, String> {
        Detector::ALL
            .into_iter()
            .find(|d| d.name() == s.trim())
            .ok_or_else(|| format!("unknown detector '{s}' (expected degraded or perfect)"))
    }

    pub fn noise(self) -> DetectorNoise {
        match self {
            Detector::Degraded => DetectorNoise::DEGRADED,
            Detector::Perfect => DetectorNoise::PERFECT,
        }
    }
}

/// The seed of the policies' detector: a pose's detections are a property of the simulated
/// detector, the same in training, validation, test and on the page (as its frame is).
pub const DETECTOR_SEED: u64 = 0x0de7_ec70;

/// What `detector` reports in `pose`'s view: the instance buffer rendered into `frame` and
/// degraded from the pose's own stream under [`DETECTOR_SEED`].
pub fn view_detections(
    scene: &Scene,
    pose: Pose,
    detector: Detector,
    frame: &mut Frame,
) -> Vec<Detection> {
    pose_detections(scene, pose, &detector.noise(), DETECTOR_SEED, frame)
}

/// A pose's detections under `noise`: its instance buffer rendered into `frame`, degraded from
/// the pose's own stream under `seed` ([`pose_stream`]).
pub fn pose_detections(
    scene: &Scene,
    pose: Pose,
    noise: &DetectorNoise,
    seed: u64,
    frame: &mut Frame,
) -> Vec<Detection> {
    render_instances(scene, pose, frame);
    detections_in(scene, frame, noise, pose_stream(seed, scene.id, pose))
}

/// Along an episode's path (its start, then each action's move), the views in which
/// `detector` reports the episode's target, and the views: the frames the agent acted on.
/// The paper's "test images in which the target was detected", per agent.
pub fn target_detected_along(
    world: &World,
    episode: &Episode,
    actions: &[Action],
    detector: Detector,
    frame: &mut Frame,
) -> (usize, usize) {
    let Some(mut state) = world.state(episode.start) else {
        return (0, 0);
    };
    let mut detected = 0;
    for &a in actions {
        let seen = view_detections(&world.scene, world.pose(state), detector, frame);
        detected += seen.iter().any(|d| d.class == episode.target) as usize;
        if a != Action::Done {
            state = world.move_state(state, a);
        }
    }
    (detected, actions.len())
}

/// Renders the instance buffer a pose's detections are taken from (the observation's size).
pub fn render_instances(scene: &Scene, pose: Pose, frame: &mut Frame) {
    render(scene, &pose.camera(), OBS_SIZE, Channels::Instances, frame);
}

/// The seed of a pose's degradation stream under a run's `seed`: the same pose always draws
/// the same misses and jitter.
pub fn pose_stream(seed: u64, scene: SceneId, pose: Pose) -> u64 {
    let labels = [
        scene.room.index() as u64,
        scene.index as u64,
        pose.col as u64,
        pose.row as u64,
        pose.heading as u64,
        pose.horizon as u64,
    ];
    Rng::derived(seed, &labels).next_u64()
}

/// Every pose's detections, computed on first use: keyed by scene and pose, under one noise
/// setting and seed (a pose's detections never change within a run, as a cached feature does
/// not).
pub struct DetectionCache {
    noise: DetectorNoise,
    seed: u64,
    frame: Frame,
    by_pose: HashMap<(SceneId, Pose), Vec<Detection>>,
    renders: usize,
}

impl DetectionCache {
    pub fn new(noise: DetectorNoise, seed: u64) -> Result<DetectionCache, String> {
        noise.validate()?;
        Ok(DetectionCache {
            noise,
            seed,
            frame: Frame::new(OBS_SIZE),
            by_pose: HashMap::new(),
            renders: 0,
        })
    }

    /// The detections of `pose` in `scene`.
    pub fn get(&mut self, scene: &Scene, pose: Pose) -> &[Detection] {
        let (noise, seed, frame) = (&self.noise, self.seed, &mut self.frame);
        let renders = &mut self.renders;
        self.by_pose.entry((scene.id, pose)).or_insert_with(|| {
            *renders += 1;
            pose_detections(scene, pose, noise, seed, frame)
        })
    }

    /// Views rendered so far: one per pose first asked for.
    pub fn renders(&self) -> usize {
        self.renders
    }

    /// Poses cached so far.
    pub fn len(&self) -> usize {
        self.by_pose.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_pose.is_empty()
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::catalog::RoomType;
    use crate::world::World;

    fn views() -> (World, Vec<Pose>) {
        let world = World::generate(SceneId {
            room: RoomType::Kitchen,
            index: 26,
        });
        let poses: Vec<Pose> = (0..world.state_count() as u32)
            .step_by(37)
            .map(|s| world.pose(s))
            .collect();
        (world, poses)
    }

    #[test]
    fn perfect_detections_are_the_instance_buffer() {
        let (world, poses) = views();
        let scene = &world.scene;
        let mut frame = Frame::default();
        let mut seen = 0;
        for &pose in &poses {
            render_instances(scene, pose, &mut frame);
            let found = detections_in(scene, &frame, &DetectorNoise::PERFECT, 1);
            for d in &found {
                assert_eq!(d.confidence, 1.0);
                // The box is the tight box of the instance with the most pixels of its class.
                let ids: Vec<u16> = scene
                    .instances
                    .iter()
                    .filter(|i| i.class == d.class)
                    .map(|i| i.id)
                    .collect();
                let counts = frame.instance_pixel_counts(scene.instances.len());
                let most = ids.iter().map(|&i| counts[i as usize]).max().unwrap();
                assert_eq!(d.pixels, most);
                let mut inside = 0;
                for y in 0..OBS_SIZE {
                    for x in 0..OBS_SIZE {
                        let id = frame.instance[y * OBS_SIZE + x];
                        let (xf, yf) = (x as f32, y as f32);
                        let in_box =
                            xf >= d.bbox[0] && xf < d.bbox[2] && yf >= d.bbox[1] && yf < d.bbox[3];
                        if ids.contains(&id) && counts[id as usize] == most && in_box {
                            inside += 1;
                        }
                    }
                }
                assert_eq!(
                    inside, most,
                    "{d:?}: every pixel of the instance is in its box"
                );
                seen += 1;
            }
            // Floor, walls and ceiling are never reported; every other class shown is.
            assert!(found
                .iter()
                .all(|d| !matches!(d.class, ObjectClass::Floor | ObjectClass::Wall)));
            let shown: std::collections::BTreeSet<ObjectClass> = frame
                .instance
                .iter()
                .filter_map(|&id| scene.instance(id).map(|i| i.class))
                .filter(|c| detector_classes().contains(c))
                .collect();
            assert_eq!(shown.len(), found.len());
        }
        assert!(seen > 50, "only {seen} detections over the sampled views");
    }

    #[test]
    fn degradation_misses_small_objects_more_and_jitters_boxes() {
        let (world, poses) = views();
        let scene = &world.scene;
        let mut frame = Frame::default();
        let noise = DetectorNoise::DEGRADED;
        let (mut small, mut small_missed, mut large, mut large_missed) = (0, 0, 0, 0);
        let mut ious = Vec::new();
        for (k, &pose) in poses.iter().enumerate() {
            render_instances(scene, pose, &mut frame);
            let perfect = detections_in(scene, &frame, &DetectorNoise::PERFECT, k as u64);
            let degraded = detections_in(scene, &frame, &noise, k as u64);
            // The same seed gives the same detections.
            assert_eq!(degraded, detections_in(scene, &frame, &noise, k as u64));
            for p in &perfect {
                let area = p.pixels as f32 / (OBS_SIZE * OBS_SIZE) as f32;
                let got = degraded.iter().find(|d| d.class == p.class);
                if area < 0.005 {
                    small += 1;
                    small_missed += got.is_none() as usize;
                } else if area > 0.05 {
                    large += 1;
                    large_missed += got.is_none() as usize;
                }
                if let Some(d) = got {
                    assert_eq!(d.confidence, noise.confidence(area));
                    assert!(d.bbox[0] < d.bbox[2] && d.bbox[1] < d.bbox[3]);
                    assert!(d.bbox.iter().all(|&v| (0.0..=OBS_SIZE as f32).contains(&v)));
                    ious.push(iou(d.bbox, p.bbox));
                }
            }
        }
        let rate = |m: usize, n: usize| m as f64 / n.max(1) as f64;
        assert!(small > 20 && large > 20, "{small} small, {large} large");
        assert!(
            rate(small_missed, small) > 0.5 && rate(large_missed, large) < 0.25,
            "missed {small_missed}/{small} small and {large_missed}/{large} large"
        );
        let mean_iou = ious.iter().sum::<f32>() / ious.len() as f32;
        assert!(mean_iou > 0.6 && mean_iou < 0.99, "mean IoU {mean_iou}");
    }

    #[test]
    fn noise_rules_and_bad_parameters() {
        let n = DetectorNoise::DEGRADED;
        assert!((n.miss_probability(0.01) - 0.5).abs() < 1e-6);
        assert!(n.miss_probability(0.001) > n.miss_probability(0.1));
        assert_eq!(DetectorNoise::PERFECT.miss_probability(0.0001), 0.0);
        assert_eq!(n.confidence(0.2), 1.0);
        assert!((n.confidence(0.025) - 0.5).abs() < 1e-6);
        let bad = DetectorNoise {
            box_jitter: 1.5,
            ..DetectorNoise::DEGRADED
        };
        let err = DetectionCache::new(bad, 0).err().unwrap();
        assert!(
            err.contains("box_jitter must be in [0, 1], not 1.5"),
            "{err}"
        );
        assert!(DetectorNoise {
            miss_half_area: -0.1,
            ..DetectorNoise::PERFECT
        }
        .validate()
        .is_err());
    }

    #[test]
    fn the_cache_gives_a_pose_the_same_detections_and_renders_once() {
        let (world, poses) = views();
        let mut cache = DetectionCache::new(DetectorNoise::DEGRADED, 7).unwrap();
        let first: Vec<Vec<Detection>> = poses
            .iter()
            .map(|&p| cache.get(&world.scene, p).to_vec())
            .collect();
        assert_eq!(cache.len(), poses.len());
        assert_eq!(cache.renders(), poses.len());
        for (p, d) in poses.iter().zip(&first) {
            assert_eq!(cache.get(&world.scene, *p), d.as_slice());
        }
        assert_eq!(
            cache.renders(),
            poses.len(),
            "the second pass rendered again"
        );
    }

    /// A policy's detector names parse back to themselves, a bad name is refused by name, and
    /// its view detections are the cache's under the detector's seed and noise.
    #[test]
    fn policy_detectors_parse_and_see_what_the_cache_sees() {
        for d in Detector::ALL {
            assert_eq!(Detector::parse(d.name()), Ok(d));
        }
        let err = Detector::parse("blurry").unwrap_err();
        assert!(
            err.contains("'blurry'") && err.contains("degraded"),
            "{err}"
        );
        let (world, poses) = views();
        let mut frame = Frame::new(OBS_SIZE);
        for d in Detector::ALL {
            let mut cache = DetectionCache::new(d.noise(), DETECTOR_SEED).unwrap();
            for &p in &poses {
                let seen = view_detections(&world.scene, p, d, &mut frame);
                assert_eq!(cache.get(&world.scene, p), seen.as_slice());
            }
        }
    }

    /// Along the oracle's paths a perfect detector reports the target in the last view (the
    /// target is in view there), one view per action; degrading only drops detections.
    #[test]
    fn the_target_is_detected_along_the_oracles_path() {
        use crate::agents::{run_episode, OracleAgent};
        let world = std::sync::Arc::new(World::generate(SceneId {
            room: RoomType::Kitchen,
            index: 26,
        }));
        let mut frame = Frame::default();
        for ep in crate::episodes::scene_episodes(&world, 4, 5) {
            let (outcome, actions) =
                run_episode(&world, &mut OracleAgent::default(), &ep, 1).unwrap();
            assert!(outcome.success);
            let (perfect, views) =
                target_detected_along(&world, &ep, &actions, Detector::Perfect, &mut frame);
            assert_eq!(views, actions.len());
            let (degraded, _) =
                target_detected_along(&world, &ep, &actions, Detector::Degraded, &mut frame);
            assert!(degraded <= perfect, "{degraded} > {perfect}");
            let last = world.state(ep.start).map(|mut s| {
                for &a in &actions[..actions.len() - 1] {
                    s = world.move_state(s, a);
                }
                s
            });
            let seen = view_detections(
                &world.scene,
                world.pose(last.unwrap()),
                Detector::Perfect,
                &mut frame,
            );
            assert!(
                seen.iter().any(|d| d.class == ep.target),
                "the Done view lacks the target"
            );
            assert!(perfect >= 1);
        }
    }

    #[test]
    fn appearance_is_the_mean_of_the_cells_under_the_box() {
        let channels = 2;
        let cells: Vec<f32> = (0..49 * channels).map(|i| i as f32).collect();
        // One cell: (row 1, col 2) spans x 32..48, y 16..32.
        let one = appearance_under_box(&cells, channels, [33.0, 17.0, 47.0, 31.0]);
        let at = |r: usize, c: usize, k: usize| cells[(r * 7 + c) * channels + k];
        assert_eq!(one, vec![at(1, 2, 0), at(1, 2, 1)]);
        // A box ending exactly on a cell border does not reach the next cell.
        let two = appearance_under_box(&cells, channels, [32.0, 16.0, 64.0, 32.0]);
        assert_eq!(two[0], (at(1, 2, 0) + at(1, 3, 0)) / 2.0);
        // The whole view: the mean of all 49.
        let all = appearance_under_box(&cells, channels, [0.0, 0.0, 112.0, 112.0]);
        let mean0 = (0..49).map(|c| cells[c * channels]).sum::<f32>() / 49.0;
        assert!((all[0] - mean0).abs() < 1e-4);
    }

    /// A detected class's row holds its appearance, box over the view's side and confidence;
    /// an undetected class's row is zeros; a detection of a class outside the list is dropped.
    #[test]
    fn detection_rows_lay_out_each_class_and_zero_the_undetected() {
        use ObjectClass::*;
        let channels = 2;
        let cells: Vec<f32> = (0..49 * channels).map(|i| i as f32).collect();
        let classes = [Toaster, Towel, Sink];
        let det = |class, bbox| Detection {
            class,
            bbox,
            confidence: 0.5,
            pixels: 10,
        };
        let dets = [
            det(Sink, [33.0, 17.0, 47.0, 31.0]),
            det(Bed, [0.0, 0.0, 16.0, 16.0]),
        ];
        let rows = detection_rows(&dets, &classes, &cells, channels);
        let width = detection_row_width(channels);
        assert_eq!(rows.len(), 3 * width);
        assert!(rows[..2 * width].iter().all(|&v| v == 0.0), "{rows:?}");
        let sink = &rows[2 * width..];
        let side = OBS_SIZE as f32;
        let appearance = appearance_under_box(&cells, channels, [33.0, 17.0, 47.0, 31.0]);
        assert_eq!(&sink[..channels], &appearance[..]);
        assert_eq!(
            &sink[channels..],
            &[33.0 / side, 17.0 / side, 47.0 / side, 31.0 / side, 0.5]
        );
        assert_eq!(target_indicator(&classes, Towel), vec![0.0, 1.0, 0.0]);
        assert_eq!(target_indicator(&classes, Bed), vec![0.0; 3]);
    }

    #[test]
    fn iou_by_hand() {
        assert_eq!(iou([0.0, 0.0, 2.0, 2.0], [0.0, 0.0, 2.0, 2.0]), 1.0);
        assert!((iou([0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 3.0, 2.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(iou([0.0, 0.0, 1.0, 1.0], [2.0, 2.0, 3.0, 3.0]), 0.0);
    }
}
