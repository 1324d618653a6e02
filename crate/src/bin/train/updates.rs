//! Where a run's updates come from: synchronous A2C on the main thread (the paper's rounds or
//! the mean step; adaptive rounds with `--adapt`), or A3C's workers on their own threads.

use burn::prelude::*;
use spatial_nav::a2c::{curriculum_max_optimal, play_round, A3cRecipe, A3cShared, A3cUpdate};
use spatial_nav::episodes::TrainingSampler;
use spatial_nav::rng::Rng;
use spatial_nav::rollout::FeatureCache;
use spatial_nav::words::WordVectors;
use std::sync::mpsc::Receiver;
use std::sync::Mutex;

pub enum UpdateSource {
    /// Rounds played and applied here, drawing on the run's episode and action streams.
    Synchronous {
        sampler: TrainingSampler,
        rng: Rng,
        envs: usize,
    },
    /// A3C: each worker applies its own updates to the shared policy and reports them here.
    Asynchronous { updates: Receiver<A3cUpdate> },
}

impl UpdateSource {
    /// The next update applied to the shared policy. An update whose loss is not finite leaves
    /// the policy unchanged and is returned as it is, for the caller to stop on.
    pub fn next(
        &mut self,
        shared: &Mutex<A3cShared>,
        cache: &mut FeatureCache,
        words: &WordVectors,
        recipe: &A3cRecipe,
        ad: &Device,
    ) -> Result<A3cUpdate, String> {
        let (sampler, rng, envs) = match self {
            UpdateSource::Asynchronous { updates } => {
                return updates
                    .recv()
                    .map_err(|_| "every A3C worker stopped".to_string())
            }
            UpdateSource::Synchronous { sampler, rng, envs } => (sampler, rng, *envs),
        };
        let mut g = shared.lock().expect("the shared policy");
        let max_optimal = curriculum_max_optimal(g.episodes, recipe.curriculum_until);
        sampler.set_max_optimal(max_optimal);
        let policy = g.policy.take().expect("the shared policy is in place");
        let (grads, stats, grad_norm) =
            play_round(&policy, cache, sampler, words, rng, envs, recipe, ad);
        let next = match grads {
            Some(grads) => g.optim.step(recipe.lr, policy, &grads),
            None => policy,
        };
        g.policy = Some(next);
        if stats.loss.is_finite() {
            g.episodes += stats.episodes as u64;
        }
        Ok(A3cUpdate {
            stats,
            grad_norm,
            max_optimal,
        })
    }

    /// The episode and action streams' states, saved with a checkpoint so that a resumed run
    /// draws on as if it had never stopped. A3C's workers race, so their runs resume from
    /// seeds derived from the update count instead.
    pub fn stream_states(&self) -> Option<(u64, u64)> {
        match self {
            UpdateSource::Synchronous { sampler, rng, .. } => {
                Some((rng.state(), sampler.rng_state()))
            }
            UpdateSource::Asynchronous { .. } => None,
        }
    }
}
