//! What the browser page calls: `app` (every request the page can make, as plain Rust tested
//! natively), `live` (one episode step by step), and the two wasm layers that only translate,
//! `web` (wasm-bindgen) and `wasm_abi` (C-ABI exports for the Node render test).

#[cfg(feature = "learn")]
pub mod app;
#[cfg(feature = "learn")]
pub mod live;
#[cfg(target_arch = "wasm32")]
pub mod wasm_abi;
#[cfg(all(feature = "web", target_arch = "wasm32"))]
pub mod web;
