//! The environment in the Gymnasium style: `reset(episode) -> Observation` and
//! `step(action) -> Step { observation, reward, terminated, truncated, info }`.

use crate::catalog::ObjectClass;
use crate::episodes::Episode;
use crate::render::{render, Channels, Frame};
use crate::rules::{apply_action, episode_step, reward, step_cap, Action, Pose, StepEnd};
use crate::world::World;
use std::sync::Arc;

/// What the agent receives each step.
#[derive(Clone, Debug)]
pub struct Observation {
    /// Row-major RGB of `frame_size`², empty when frames are switched off.
    pub rgb: Vec<u8>,
    pub frame_size: usize,
    pub target: ObjectClass,
}

/// Facts about a step that the agent does not observe.
#[derive(Clone, Debug, PartialEq)]
pub struct StepInfo {
    pub pose: Pose,
    /// Whether the action did what it says (a blocked MoveAhead or LookUp at 0° fails).
    pub action_ok: bool,
    /// Actions taken so far, this one included (P when the episode ends).
    pub steps: u32,
    pub success: bool,
    pub target_visible: bool,
    pub optimal: u32,
}

#[derive(Clone, Debug)]
pub struct Step {
    pub observation: Observation,
    pub reward: f32,
    /// The agent issued Done.
    pub terminated: bool,
    /// The step cap ran out first.
    pub truncated: bool,
    pub info: StepInfo,
}

#[derive(Clone, Copy, Debug)]
pub struct EnvConfig {
    /// Side of the RGB observation; 0 skips rendering (agents that do not look).
    pub frame_size: usize,
    /// Training caps episodes at 30 steps; evaluation at 100 (200 in living rooms).
    pub training: bool,
}

pub struct Env {
    world: Arc<World>,
    config: EnvConfig,
    episode: Option<Episode>,
    pose: Pose,
    steps: u32,
    finished: bool,
    frame: Frame,
    pub path: Vec<Pose>,
}

impl Env {
    pub fn new(world: Arc<World>, config: EnvConfig) -> Env {
        Env {
            world,
            config,
            episode: None,
            pose: Pose {
                col: 0,
                row: 0,
                heading: 0,
                horizon: 0,
            },
            steps: 0,
            finished: true,
            frame: Frame::default(),
            path: Vec::new(),
        }
    }

    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    pub fn steps(&self) -> u32 {
        self.steps
    }

    pub fn cap(&self) -> u32 {
        step_cap(self.world.scene.id.room, self.config.training)
    }

    /// Starts an episode; fails if it belongs to another scene or starts off the grid.
    pub fn reset(&mut self, episode: &Episode) -> Result<Observation, String> {
        if episode.scene != self.world.scene.id {
            return Err(format!(
                "episode is in {} but this environment holds {}",
                episode.scene, self.world.scene.id
            ));
        }
        if self.world.state(episode.start).is_none() {
            return Err(format!(
                "start pose {:?} is not a navigable state of {}",
                episode.start, episode.scene
            ));
        }
        self.episode = Some(episode.clone());
        self.pose = episode.start;
        self.steps = 0;
        self.finished = false;
        self.path = vec![episode.start];
        Ok(self.observe())
    }

    /// Whether an instance of the target is visible now (the visibility rule, precomputed).
    pub fn target_visible(&self) -> bool {
        self.visible_at(self.pose)
    }

    fn visible_at(&self, pose: Pose) -> bool {
        let ep = self.episode.as_ref().expect("reset before asking");
        self.world.sees(
            self.world.state(pose).expect("pose stays navigable"),
            ep.target,
        )
    }

    pub fn step(&mut self, action: Action) -> Result<Step, String> {
        let Some(ep) = self.episode.clone() else {
            return Err("step before reset".into());
        };
        if self.finished {
            return Err("the episode has ended; call reset".into());
        }
        self.steps += 1;
        let cap = self.cap();
        let mut action_ok = true;
        let (next, end) = episode_step(
            self.pose,
            action,
            self.steps,
            cap,
            |&pose| self.visible_at(pose),
            |pose, action| {
                let (next, ok) = apply_action(&self.world.scene, pose, action);
                action_ok = ok;
                next
            },
        );
        self.pose = next;
        if action != Action::Done {
            self.path.push(next);
        }
        let visible = self.target_visible();
        let success = end.success();
        let terminated = matches!(end, StepEnd::Done { .. });
        let truncated = end == StepEnd::Capped;
        self.finished = end.ended();
        Ok(Step {
            observation: self.observe(),
            reward: reward(success),
            terminated,
            truncated,
            info: StepInfo {
                pose: next,
                action_ok,
                steps: self.steps,
                success,
                target_visible: visible,
                optimal: ep.optimal,
            },
        })
    }

    fn observe(&mut self) -> Observation {
        let target = self.episode.as_ref().expect("episode set").target;
        let size = self.config.frame_size;
        if size == 0 {
            return Observation {
                rgb: Vec::new(),
                frame_size: 0,
                target,
            };
        }
        render(
            &self.world.scene,
            &self.pose.camera(),
            size,
            Channels::All,
            &mut self.frame,
        );
        Observation {
            rgb: self.frame.rgb.clone(),
            frame_size: size,
            target,
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::episodes::fixed_set;
    use crate::scene::Split;

    fn first_episode() -> (Arc<World>, Episode) {
        let set = fixed_set(Split::Test).unwrap();
        let ep = set.episodes[0].clone();
        let w = crate::testutil::worlds(Split::Test)
            .iter()
            .find(|w| w.scene.id == ep.scene)
            .unwrap()
            .clone();
        (w, ep)
    }

    #[test]
    fn gym_cycle_with_frames_caps_and_errors() {
        let (w, ep) = first_episode();
        let mut env = Env::new(
            w.clone(),
            EnvConfig {
                frame_size: 64,
                training: true,
            },
        );
        assert!(env
            .step(Action::LookDown)
            .unwrap_err()
            .contains("before reset"));
        let obs = env.reset(&ep).unwrap();
        assert_eq!(obs.rgb.len(), 64 * 64 * 3);
        assert_eq!(obs.target, ep.target);
        // Rotating in place never ends the episode until the 30-step training cap truncates it.
        for k in 1..=30 {
            let s = env.step(Action::RotateRight).unwrap();
            assert_eq!(s.info.steps, k);
            assert_eq!(s.reward, -0.01);
            assert!(!s.terminated);
            assert_eq!(s.truncated, k == 30);
        }
        assert!(env.step(Action::Done).unwrap_err().contains("ended"));
        // Done ends at once; failing without the target in view.
        env.reset(&ep).unwrap();
        let visible = env.target_visible();
        let s = env.step(Action::Done).unwrap();
        assert!(s.terminated && s.info.success == visible);
        // Episodes from another scene are refused.
        let mut other = ep.clone();
        other.scene.index = 27;
        assert!(env
            .reset(&other)
            .unwrap_err()
            .contains("this environment holds"));
    }

    #[test]
    fn evaluation_caps_are_100_and_200() {
        use crate::catalog::RoomType;
        for (room, cap) in [
            (RoomType::Kitchen, 100),
            (RoomType::LivingRoom, 200),
            (RoomType::Bedroom, 100),
            (RoomType::Bathroom, 100),
        ] {
            let w = crate::testutil::worlds(Split::Test)
                .iter()
                .find(|w| w.scene.id.room == room)
                .expect("a test scene of every room type")
                .clone();
            let env = Env::new(
                w,
                EnvConfig {
                    frame_size: 0,
                    training: false,
                },
            );
            assert_eq!(env.cap(), cap, "{room:?}");
        }
    }
}
