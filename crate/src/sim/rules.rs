//! AI2-THOR/SAVN navigation rules (SPEC §2–3), each in one named function.

use crate::catalog::{ObjectClass, RoomType};
use crate::render::{render, Camera, Channels, Frame};
use crate::scene::{Scene, GRID};
use serde::{Deserialize, Serialize};

/// The 6 actions, in SAVN's order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Action {
    MoveAhead,
    RotateLeft,
    RotateRight,
    LookDown,
    LookUp,
    Done,
}

impl Action {
    pub const ALL: [Action; 6] = [
        Action::MoveAhead,
        Action::RotateLeft,
        Action::RotateRight,
        Action::LookDown,
        Action::LookUp,
        Action::Done,
    ];
    pub const COUNT: usize = 6;

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(i: usize) -> Option<Action> {
        Action::ALL.get(i).copied()
    }

    pub fn name(self) -> &'static str {
        match self {
            Action::MoveAhead => "MoveAhead",
            Action::RotateLeft => "RotateLeft",
            Action::RotateRight => "RotateRight",
            Action::LookDown => "LookDown",
            Action::LookUp => "LookUp",
            Action::Done => "Done",
        }
    }

    pub fn parse(s: &str) -> Result<Action, String> {
        Action::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown action '{s}' (expected one of MoveAhead, RotateLeft, RotateRight, LookDown, LookUp, Done)"))
    }
}

/// Agent state: grid cell, heading index (45° steps, 0 = +z, clockwise) and horizon index
/// (0 = level, 1 = 30° down).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Pose {
    pub col: i32,
    pub row: i32,
    pub heading: u8,
    pub horizon: u8,
}

impl Pose {
    pub const HEADINGS: u8 = 8;
    pub const HORIZONS: u8 = 2;

    /// World position of the agent (cell centre).
    pub fn position(&self) -> (f32, f32) {
        (
            (self.col as f32 + 0.5) * GRID,
            (self.row as f32 + 0.5) * GRID,
        )
    }

    pub fn camera(&self) -> Camera {
        let (x, z) = self.position();
        Camera::new(x, z, self.heading, self.horizon)
    }

    /// Heading in degrees (AI2-THOR's rotation.y).
    pub fn rotation_degrees(&self) -> u32 {
        self.heading as u32 * 45
    }

    /// Horizon in degrees (AI2-THOR's camera horizon; positive looks down).
    pub fn horizon_degrees(&self) -> u32 {
        self.horizon as u32 * 30
    }

    /// Grid offset of one MoveAhead at this heading.
    pub fn forward_offset(&self) -> (i32, i32) {
        const OFFSETS: [(i32, i32); 8] = [
            (0, 1),
            (1, 1),
            (1, 0),
            (1, -1),
            (0, -1),
            (-1, -1),
            (-1, 0),
            (-1, 1),
        ];
        OFFSETS[self.heading as usize % 8]
    }
}

/// The step rule: the pose after `action`, and whether the action succeeded.
/// MoveAhead fails into a blocked cell and, on a diagonal, when either orthogonal neighbour is
/// blocked (no corner cutting); LookUp at 0° and LookDown at 30° fail; Done changes nothing.
pub fn apply_action(scene: &Scene, pose: Pose, action: Action) -> (Pose, bool) {
    let mut next = pose;
    let ok = match action {
        Action::MoveAhead => {
            let (dc, dr) = pose.forward_offset();
            let (c, r) = (pose.col + dc, pose.row + dr);
            let free = scene.is_navigable(c, r)
                && (dc == 0
                    || dr == 0
                    || (scene.is_navigable(pose.col + dc, pose.row)
                        && scene.is_navigable(pose.col, pose.row + dr)));
            if free {
                next.col = c;
                next.row = r;
            }
            free
        }
        Action::RotateLeft => {
            next.heading = (pose.heading + Pose::HEADINGS - 1) % Pose::HEADINGS;
            true
        }
        Action::RotateRight => {
            next.heading = (pose.heading + 1) % Pose::HEADINGS;
            true
        }
        Action::LookDown => {
            let ok = pose.horizon + 1 < Pose::HORIZONS;
            if ok {
                next.horizon += 1;
            }
            ok
        }
        Action::LookUp => {
            let ok = pose.horizon > 0;
            if ok {
                next.horizon -= 1;
            }
            ok
        }
        Action::Done => true,
    };
    (next, ok)
}

/// Resolution of the instance render that decides visibility (SPEC §2).
pub const VISIBILITY_RESOLUTION: usize = 128;
/// Fraction of that render an instance must cover.
pub const VISIBILITY_MIN_FRACTION: f64 = 0.001;
/// Maximum horizontal distance to the instance's footprint, metres.
pub const VISIBILITY_MAX_DISTANCE: f32 = 1.0;

/// Smallest pixel count that is at least 0.1% of the 128×128 render (17 of 16384).
pub fn visibility_min_pixels() -> u32 {
    let n = (VISIBILITY_RESOLUTION * VISIBILITY_RESOLUTION) as f64 * VISIBILITY_MIN_FRACTION;
    n.ceil() as u32
}

/// The visibility rule: an instance covering `pixels` of the 128×128 instance render is visible
/// from a point `distance` metres (horizontally) from its footprint iff it covers at least 0.1%
/// of the frame and is within 1.0 m.
pub fn is_visible(pixels: u32, distance: f32) -> bool {
    pixels >= visibility_min_pixels() && distance <= VISIBILITY_MAX_DISTANCE
}

/// Ids of instances of `classes` visible from `pose` (renders only when one is within reach).
pub fn visible_instances(
    scene: &Scene,
    pose: Pose,
    classes: &[ObjectClass],
    frame: &mut Frame,
) -> Vec<u16> {
    let (x, z) = pose.position();
    let near: Vec<(u16, f32)> = scene
        .instances
        .iter()
        .filter(|i| classes.contains(&i.class))
        .map(|i| (i.id, i.footprint.distance_to(x, z)))
        .filter(|&(_, d)| d <= VISIBILITY_MAX_DISTANCE)
        .collect();
    if near.is_empty() {
        return Vec::new();
    }
    render(
        scene,
        &pose.camera(),
        VISIBILITY_RESOLUTION,
        Channels::Instances,
        frame,
    );
    let counts = frame.instance_pixel_counts(scene.instances.len());
    near.into_iter()
        .filter(|&(id, d)| is_visible(counts[id as usize], d))
        .map(|(id, _)| id)
        .collect()
}

/// The success rule: Done issued while an instance of the target is visible, within the cap.
pub fn is_success(action: Action, target_visible: bool, steps_taken: u32, cap: u32) -> bool {
    action == Action::Done && target_visible && steps_taken <= cap
}

/// How a step leaves its episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepEnd {
    /// The episode goes on.
    Continues,
    /// The agent issued Done; `success` is the success rule's verdict.
    Done { success: bool },
    /// A movement used the last step of the cap: the episode ends, failed.
    Capped,
}

impl StepEnd {
    pub fn success(self) -> bool {
        self == StepEnd::Done { success: true }
    }

    pub fn ended(self) -> bool {
        self != StepEnd::Continues
    }
}

/// The episode-step rule (SPEC §1), the one place an episode takes a step: `Env`, the A2C
/// rollout and the evaluator all call it. Done keeps the state and is judged by
/// [`is_success`] on `sees_target`; any other action moves the agent (`advance`: the pose rule
/// [`apply_action`], or its precomputed graph) and the episode ends when it used the last step
/// of the cap. `steps_taken` counts this action.
pub fn episode_step<S>(
    state: S,
    action: Action,
    steps_taken: u32,
    cap: u32,
    sees_target: impl FnOnce(&S) -> bool,
    advance: impl FnOnce(S, Action) -> S,
) -> (S, StepEnd) {
    if action == Action::Done {
        let success = is_success(action, sees_target(&state), steps_taken, cap);
        return (state, StepEnd::Done { success });
    }
    let next = advance(state, action);
    let end = if steps_taken >= cap {
        StepEnd::Capped
    } else {
        StepEnd::Continues
    };
    (next, end)
}

/// SAVN's reward: +5 on success, −0.01 for every other step.
pub fn reward(success: bool) -> f32 {
    if success {
        5.0
    } else {
        -0.01
    }
}

/// Step caps: 30 actions in training; 100 in evaluation, 200 for living rooms.
pub fn step_cap(room: RoomType, training: bool) -> u32 {
    match (training, room) {
        (true, _) => 30,
        (false, RoomType::LivingRoom) => 200,
        (false, _) => 100,
    }
}

/// Success weighted by path length for one episode: S · L / max(P, L).
pub fn spl(success: bool, optimal: u32, taken: u32) -> f64 {
    if !success {
        return 0.0;
    }
    optimal as f64 / optimal.max(taken).max(1) as f64
}

/// SAVN's convention for the optimal length: steps to a visible state plus the final Done.
pub fn optimal_length(steps_to_visible: u32) -> u32 {
    steps_to_visible + 1
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::catalog::ObjectClass;
    use crate::scene::{faces, Instance, Part, Rect, SceneId};

    /// A 2 m × 2 m room (8×8 cells) with the given blocked cells.
    fn grid_scene(blocked: &[(i32, i32)]) -> Scene {
        let mut nav = vec![true; 64];
        for &(c, r) in blocked {
            nav[(r * 8 + c) as usize] = false;
        }
        Scene {
            id: SceneId::new(RoomType::Kitchen, 1).unwrap(),
            width: 2.0,
            depth: 2.0,
            cols: 8,
            rows: 8,
            instances: vec![],
            parts: vec![],
            navigable: nav,
        }
    }

    fn pose(col: i32, row: i32, heading: u8) -> Pose {
        Pose {
            col,
            row,
            heading,
            horizon: 0,
        }
    }

    #[test]
    fn move_ahead_and_collisions() {
        let s = grid_scene(&[(3, 4)]);
        assert_eq!(
            apply_action(&s, pose(3, 2, 0), Action::MoveAhead),
            (pose(3, 3, 0), true)
        );
        // Blocked cell ahead: the agent stays and the action fails.
        assert_eq!(
            apply_action(&s, pose(3, 3, 0), Action::MoveAhead),
            (pose(3, 3, 0), false)
        );
        // Out of the room fails too.
        assert_eq!(
            apply_action(&s, pose(0, 0, 6), Action::MoveAhead),
            (pose(0, 0, 6), false)
        );
        // Diagonal moves change both coordinates.
        assert_eq!(
            apply_action(&s, pose(1, 1, 1), Action::MoveAhead),
            (pose(2, 2, 1), true)
        );
    }

    #[test]
    fn no_corner_cutting() {
        // Going north-east from (2,3): (3,4) free target but (3,3)... block the east neighbour.
        let s = grid_scene(&[(3, 3)]);
        assert!(!apply_action(&s, pose(2, 3, 1), Action::MoveAhead).1);
        let s = grid_scene(&[(2, 4)]);
        assert!(!apply_action(&s, pose(2, 3, 1), Action::MoveAhead).1);
        let s = grid_scene(&[]);
        assert_eq!(
            apply_action(&s, pose(2, 3, 1), Action::MoveAhead),
            (pose(3, 4, 1), true)
        );
    }

    #[test]
    fn rotations_and_look_bounds() {
        let s = grid_scene(&[]);
        assert_eq!(
            apply_action(&s, pose(1, 1, 0), Action::RotateLeft)
                .0
                .heading,
            7
        );
        assert_eq!(
            apply_action(&s, pose(1, 1, 7), Action::RotateRight)
                .0
                .heading,
            0
        );
        let level = pose(1, 1, 0);
        assert_eq!(apply_action(&s, level, Action::LookUp), (level, false));
        let (down, ok) = apply_action(&s, level, Action::LookDown);
        assert!(ok && down.horizon == 1);
        assert_eq!(apply_action(&s, down, Action::LookDown), (down, false));
        assert_eq!(apply_action(&s, down, Action::LookUp), (level, true));
        assert_eq!(apply_action(&s, level, Action::Done), (level, true));
    }

    #[test]
    fn visibility_threshold_and_distance() {
        assert_eq!(visibility_min_pixels(), 17);
        assert!(is_visible(17, 1.0));
        assert!(!is_visible(16, 0.5));
        assert!(!is_visible(1000, 1.01));
    }

    /// A box of the given size placed `dist` metres in front of the agent at eye height.
    fn scene_with_target(dist: f32, half: f32) -> (Scene, Pose) {
        let mut s = grid_scene(&[]);
        s.width = 6.0;
        s.depth = 6.0;
        s.cols = 24;
        s.rows = 24;
        s.navigable = vec![true; 24 * 24];
        let p = pose(4, 4, 0);
        let (x, z) = p.position();
        let (min, max) = (
            [x - half, 1.5 - half, z + dist],
            [x + half, 1.5 + half, z + dist + 0.1],
        );
        s.instances.push(Instance {
            id: 1,
            class: ObjectClass::Toaster,
            footprint: Rect::new(min[0], min[2], max[0], max[2]),
            blocks: false,
            colour: [1, 2, 3],
        });
        s.parts.push(Part {
            min,
            max,
            colour: [1, 2, 3],
            faces: faces::ALL,
            instance: 1,
        });
        (s, p)
    }

    #[test]
    fn visibility_on_constructed_cases() {
        let mut f = Frame::default();
        // Large box 0.9 m ahead: visible.
        let (s, p) = scene_with_target(0.9, 0.1);
        assert_eq!(
            visible_instances(&s, p, &[ObjectClass::Toaster], &mut f),
            vec![1]
        );
        // Same box 1.1 m ahead: too far, whatever its size on screen.
        let (s, p) = scene_with_target(1.1, 0.3);
        assert!(visible_instances(&s, p, &[ObjectClass::Toaster], &mut f).is_empty());
        // Tiny box (1 cm) 0.9 m ahead: about 2 px, below 0.1%.
        let (s, p) = scene_with_target(0.9, 0.005);
        assert!(visible_instances(&s, p, &[ObjectClass::Toaster], &mut f).is_empty());
        // Behind the agent: in reach but not in view.
        let (s, mut p) = scene_with_target(0.9, 0.1);
        p.heading = 4;
        assert!(visible_instances(&s, p, &[ObjectClass::Toaster], &mut f).is_empty());
        // Other classes are not asked about.
        let (s, p) = scene_with_target(0.9, 0.1);
        assert!(visible_instances(&s, p, &[ObjectClass::Fridge], &mut f).is_empty());
    }

    #[test]
    fn success_reward_caps_spl() {
        assert!(is_success(Action::Done, true, 5, 100));
        assert!(!is_success(Action::Done, false, 5, 100));
        assert!(!is_success(Action::MoveAhead, true, 5, 100));
        assert!(!is_success(Action::Done, true, 101, 100));
        assert_eq!(reward(true), 5.0);
        assert_eq!(reward(false), -0.01);
        assert_eq!(step_cap(RoomType::Kitchen, true), 30);
        assert_eq!(step_cap(RoomType::LivingRoom, true), 30);
        assert_eq!(step_cap(RoomType::Kitchen, false), 100);
        assert_eq!(step_cap(RoomType::LivingRoom, false), 200);
        assert_eq!(spl(true, 5, 10), 0.5);
        assert_eq!(spl(true, 5, 5), 1.0);
        assert_eq!(spl(true, 5, 3), 1.0);
        assert_eq!(spl(false, 5, 5), 0.0);
        assert_eq!(optimal_length(0), 1);
    }

    #[test]
    fn episode_step_ends_on_done_or_the_cap() {
        let advance = |s: u32, a: Action| s + 1 + a.index() as u32;
        // Done stays put, asks about visibility once, and is judged by the success rule.
        for seen in [true, false] {
            let mut asked = 0;
            let (s, end) = episode_step(
                7u32,
                Action::Done,
                3,
                30,
                |_| {
                    asked += 1;
                    seen
                },
                |_, _| unreachable!("Done does not move"),
            );
            assert_eq!((s, end, asked), (7, StepEnd::Done { success: seen }, 1));
        }
        // Done after the cap fails even with the target in view.
        let (_, end) = episode_step(7u32, Action::Done, 31, 30, |_| true, advance);
        assert_eq!(end, StepEnd::Done { success: false });
        // Movements move, never ask about visibility, and the one using the last step ends it.
        for (taken, want) in [
            (1, StepEnd::Continues),
            (29, StepEnd::Continues),
            (30, StepEnd::Capped),
        ] {
            let (s, end) = episode_step(
                7u32,
                Action::RotateLeft,
                taken,
                30,
                |_| unreachable!(),
                advance,
            );
            assert_eq!((s, end), (7 + 1 + Action::RotateLeft.index() as u32, want));
            assert!(!end.success());
            assert_eq!(end.ended(), want == StepEnd::Capped);
        }
    }
}
