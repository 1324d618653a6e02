//! Reference agents: Random (uniform over the 6 actions) and the Oracle (a shortest path, then
//! Done), and the loop that runs any agent over episodes.

use crate::env::{Env, EnvConfig, Observation};
use crate::episodes::Episode;
use crate::metrics::Outcome;
use crate::rng::Rng;
use crate::rules::Action;
use crate::world::{World, MOVES};
use std::sync::Arc;

/// A policy over the environment. `begin` sees the episode and the world (the Oracle is
/// privileged; learned agents only use the observation).
pub trait Agent {
    fn name(&self) -> String;
    /// Side of the RGB frame the agent needs, 0 for none.
    fn frame_size(&self) -> usize;
    fn begin(&mut self, world: &World, episode: &Episode, episode_seed: u64);
    fn act(&mut self, world: &World, env: &Env, obs: &Observation) -> Action;
}

/// Uniform over the 6 actions from a portable stream seeded per episode.
pub struct RandomAgent {
    rng: Rng,
}

impl RandomAgent {
    pub fn new() -> RandomAgent {
        RandomAgent { rng: Rng::new(0) }
    }
}

impl Default for RandomAgent {
    fn default() -> Self {
        Self::new()
    }
}

impl Agent for RandomAgent {
    fn name(&self) -> String {
        "random".into()
    }
    fn frame_size(&self) -> usize {
        0
    }
    fn begin(&mut self, _: &World, _: &Episode, episode_seed: u64) {
        self.rng = Rng::new(episode_seed);
    }
    fn act(&mut self, _: &World, _: &Env, _: &Observation) -> Action {
        Action::ALL[self.rng.below(Action::COUNT)]
    }
}

/// Follows a BFS-shortest path to a state that sees the target, then issues Done.
#[derive(Default)]
pub struct OracleAgent {
    dist: Vec<u32>,
}

impl Agent for OracleAgent {
    fn name(&self) -> String {
        "oracle".into()
    }
    fn frame_size(&self) -> usize {
        0
    }
    fn begin(&mut self, world: &World, episode: &Episode, _: u64) {
        self.dist = world.distances_to(episode.target);
    }
    fn act(&mut self, world: &World, env: &Env, _: &Observation) -> Action {
        let s = world.state(env.pose()).expect("agent stays on the grid");
        let d = self.dist[s as usize];
        if d == 0 {
            return Action::Done;
        }
        // The first move (in SAVN's action order) that gets one step closer.
        (0..MOVES.len())
            .find(|&k| self.dist[world.successor(s, k) as usize] == d - 1)
            .map(|k| MOVES[k])
            .unwrap_or(Action::Done)
    }
}

/// The seed of an episode's action stream: the same natively and in the browser.
pub fn episode_seed(base: u64, index: usize) -> u64 {
    base ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// Plays one episode to its end; returns the outcome and the actions taken.
pub fn run_episode(
    world: &Arc<World>,
    agent: &mut dyn Agent,
    episode: &Episode,
    seed: u64,
) -> Result<(Outcome, Vec<Action>), String> {
    let mut env = Env::new(
        world.clone(),
        EnvConfig {
            frame_size: agent.frame_size(),
            training: false,
        },
    );
    let mut obs = env.reset(episode)?;
    agent.begin(world, episode, seed);
    let mut actions = Vec::new();
    loop {
        let a = agent.act(world, &env, &obs);
        actions.push(a);
        let step = env.step(a)?;
        if step.terminated || step.truncated {
            let outcome = Outcome {
                scene: episode.scene,
                optimal: episode.optimal,
                taken: step.info.steps,
                success: step.info.success,
            };
            return Ok((outcome, actions));
        }
        obs = step.observation;
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::episodes::fixed_set;
    use crate::metrics::Report;
    use crate::scene::Split;

    fn evaluate(agent: &mut dyn Agent) -> Report {
        let set = fixed_set(Split::Test).unwrap();
        let worlds = crate::testutil::worlds(Split::Test);
        let outcomes: Vec<Outcome> = set
            .episodes
            .iter()
            .enumerate()
            .map(|(i, ep)| {
                let w = worlds.iter().find(|w| w.scene.id == ep.scene).unwrap();
                run_episode(w, agent, ep, episode_seed(0, i)).unwrap().0
            })
            .collect();
        Report::new(&agent.name(), "test", &outcomes)
    }

    #[test]
    fn oracle_is_perfect_on_the_whole_test_set() {
        let r = evaluate(&mut OracleAgent::default());
        assert_eq!(r.episodes, 1000);
        assert_eq!(r.overall.success, 100.0);
        assert_eq!(r.overall.spl, 100.0);
        assert_eq!(r.overall.spl_l5, 100.0);
    }

    #[test]
    fn random_is_far_below() {
        let r = evaluate(&mut RandomAgent::new());
        assert!(r.overall.success < 10.0, "{}", r.overall.success);
        assert!(r.overall.spl < 5.0, "{}", r.overall.spl);
        // ...but not zero: short episodes are sometimes solved by chance.
        assert!(r.overall.success > 0.0);
    }

    #[test]
    fn random_streams_are_per_episode_and_reproducible() {
        let set = fixed_set(Split::Test).unwrap();
        let w = crate::testutil::worlds(Split::Test)
            .iter()
            .find(|w| w.scene.id == set.episodes[0].scene)
            .unwrap();
        let a = run_episode(w, &mut RandomAgent::new(), &set.episodes[0], 42)
            .unwrap()
            .1;
        let b = run_episode(w, &mut RandomAgent::new(), &set.episodes[0], 42)
            .unwrap()
            .1;
        let c = run_episode(w, &mut RandomAgent::new(), &set.episodes[0], 43)
            .unwrap()
            .1;
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
