//! Learning: word vectors, returns, the frozen encoder, the policies, SAVN's adaptation and the
//! batched inference runner (burn, native and wasm alike); the training loop, its optimiser,
//! checkpoints and the meta-gradient are native only. Nothing here knows the page.

pub mod returns;
pub mod words;

#[cfg(feature = "learn")]
pub mod adapt;
#[cfg(feature = "learn")]
pub mod artifacts;
#[cfg(feature = "learn")]
pub mod encoder;
#[cfg(feature = "learn")]
pub mod model;
#[cfg(feature = "learn")]
pub mod probe;
#[cfg(feature = "learn")]
pub mod quantise;
#[cfg(feature = "learn")]
pub mod rollout;
#[cfg(feature = "learn")]
pub mod tape;

#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod a2c;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod amsgrad;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod backend;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod checkpoint;
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub mod meta;
