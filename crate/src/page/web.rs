//! The page's wasm API: [`App`] translated for JavaScript. Structured results cross as JSON
//! strings, images as `{width, height, data}` with RGBA bytes, and every error as a JS `Error`
//! with the message. Nothing here decides anything.

use crate::app::App;
use crate::image::Image;
use crate::rules::Pose;
use wasm_bindgen::prelude::*;

fn js_err(e: String) -> JsError {
    JsError::new(&e)
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("plain data serialises")
}

/// `{ width, height, data: Uint8ClampedArray (RGBA) }`, ready for `new ImageData(...)`.
fn image_object(im: &Image) -> Result<js_sys::Object, JsError> {
    let mut rgba = Vec::with_capacity(im.width * im.height * 4);
    for px in im.rgb.chunks_exact(3) {
        rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
    }
    let obj = js_sys::Object::new();
    let set = |k: &str, v: JsValue| {
        js_sys::Reflect::set(&obj, &JsValue::from_str(k), &v)
            .map(|_| ())
            .map_err(|_| JsError::new("cannot build the image object"))
    };
    set("width", JsValue::from(im.width as u32))?;
    set("height", JsValue::from(im.height as u32))?;
    set(
        "data",
        js_sys::Uint8ClampedArray::from(rgba.as_slice()).into(),
    )?;
    Ok(obj)
}

#[wasm_bindgen]
pub struct Navigator {
    app: App,
}

impl Default for Navigator {
    fn default() -> Self {
        Self::new()
    }
}

#[wasm_bindgen]
impl Navigator {
    #[wasm_bindgen(constructor)]
    pub fn new() -> Navigator {
        Navigator { app: App::new() }
    }

    /// Loads the encoder from its manifest (JSON text) and burnpack bytes; returns its SHA-256.
    #[wasm_bindgen(js_name = loadEncoder)]
    pub fn load_encoder(&mut self, manifest: &str, bytes: &[u8]) -> Result<String, JsError> {
        self.app.load_encoder(manifest, bytes).map_err(js_err)
    }

    /// Loads a policy; returns `{name, parameters, training_episodes, best_val_success,
    /// attention}` JSON.
    #[wasm_bindgen(js_name = loadPolicy)]
    pub fn load_policy(&mut self, manifest: &str, bytes: &[u8]) -> Result<String, JsError> {
        self.app
            .load_policy(manifest, bytes)
            .map(|i| json(&i))
            .map_err(js_err)
    }

    /// What a policy's manifest (JSON text) says, without loading its weights: the same JSON as
    /// `loadPolicy` returns.
    #[wasm_bindgen(js_name = describePolicy)]
    pub fn describe_policy(&self, manifest: &str) -> Result<String, JsError> {
        self.app
            .describe_policy(manifest)
            .map(|i| json(&i))
            .map_err(js_err)
    }

    /// JSON list of the agents that can play now.
    pub fn agents(&self) -> String {
        json(&self.app.agents())
    }

    /// JSON list of the loaded policies' manifests' figures.
    pub fn policies(&self) -> String {
        json(&self.app.policy_info())
    }

    /// JSON: rooms (name, title, targets, scenes per split) and action names.
    pub fn catalog(&self) -> String {
        self.app.catalog().to_string()
    }

    /// JSON list of the fixed episodes of `split` (val, test or zeroshot).
    pub fn episodes(&self, split: &str) -> Result<String, JsError> {
        self.app.episodes(split).map(|v| json(&v)).map_err(js_err)
    }

    /// JSON list of the zero-shot target classes present in `scene` (never training targets).
    #[wasm_bindgen(js_name = zeroShotTargets)]
    pub fn zero_shot_targets(&mut self, scene: &str) -> Result<String, JsError> {
        self.app
            .zero_shot_targets(scene)
            .map(|v| json(&v))
            .map_err(js_err)
    }

    /// Starts fixed episode `index` of `split`; returns the run id.
    #[wasm_bindgen(js_name = startFixed)]
    pub fn start_fixed(&mut self, agent: &str, split: &str, index: u32) -> Result<u32, JsError> {
        self.app
            .start_fixed(agent, split, index as usize)
            .map_err(js_err)
    }

    /// Starts an episode in any scene; `col`, `row`, `heading` all given or all undefined
    /// (random start from `seed`).
    #[wasm_bindgen(js_name = startCustom)]
    #[allow(clippy::too_many_arguments)]
    pub fn start_custom(
        &mut self,
        agent: &str,
        scene: &str,
        target: &str,
        col: Option<i32>,
        row: Option<i32>,
        heading: Option<u8>,
        seed: u32,
    ) -> Result<u32, JsError> {
        let start = match (col, row, heading) {
            (Some(col), Some(row), Some(heading)) => Some(Pose {
                col,
                row,
                heading,
                horizon: 0,
            }),
            (None, None, None) => None,
            _ => return Err(JsError::new("give col, row and heading together, or none")),
        };
        self.app
            .start_custom(agent, scene, target, start, seed as u64)
            .map_err(js_err)
    }

    /// The run's state now (JSON step view, no action).
    pub fn view(&self, run: u32) -> Result<String, JsError> {
        self.app.view(run).map(|v| json(&v)).map_err(js_err)
    }

    /// One step by the run's agent, or by `action` (a name) for a human run; JSON step view.
    pub fn step(&mut self, run: u32, action: Option<String>) -> Result<String, JsError> {
        self.app
            .step(run, action.as_deref())
            .map(|v| json(&v))
            .map_err(js_err)
    }

    /// The agent's view, `size`² pixels.
    pub fn frame(&mut self, run: u32, size: u32) -> Result<js_sys::Object, JsError> {
        image_object(&self.app.frame(run, size as usize).map_err(js_err)?)
    }

    /// The top-down map; `other` adds a second run's path (side by side).
    pub fn map(
        &self,
        run: u32,
        other: Option<u32>,
        px_per_m: f32,
    ) -> Result<js_sys::Object, JsError> {
        image_object(&self.app.map(run, other, px_per_m).map_err(js_err)?)
    }

    /// Forgets a run; false when it did not exist.
    pub fn close(&mut self, run: u32) -> bool {
        self.app.close(run)
    }

    /// Evaluates `agent` on the first `limit` (all when undefined) fixed episodes of `split`,
    /// calling `progress(done, total)`; returns the report JSON, as `eval --json` writes it.
    pub fn evaluate(
        &mut self,
        agent: &str,
        split: &str,
        limit: Option<u32>,
        progress: &js_sys::Function,
    ) -> Result<String, JsError> {
        let report = self
            .app
            .evaluate(agent, split, limit.map(|l| l as usize), reporter(progress))
            .map_err(js_err)?;
        Ok(serde_json::to_string_pretty(&report).expect("report serialises"))
    }

    /// Plays share `share` of `shares` of that evaluation (contiguous, in set order; one per
    /// evaluator worker); returns its outcomes' JSON for `reportOf`.
    #[wasm_bindgen(js_name = evaluateShare)]
    pub fn evaluate_share(
        &mut self,
        agent: &str,
        split: &str,
        limit: Option<u32>,
        share: u32,
        shares: u32,
        progress: &js_sys::Function,
    ) -> Result<String, JsError> {
        let outcomes = self
            .app
            .evaluate_share(
                agent,
                split,
                limit.map(|l| l as usize),
                share as usize,
                shares as usize,
                reporter(progress),
            )
            .map_err(js_err)?;
        Ok(serde_json::to_string(&outcomes).expect("outcomes serialise"))
    }

    /// The report of an evaluation from its shares' outcomes (`evaluateShare`'s JSON arrays,
    /// concatenated in share order), as `evaluate` and `eval --json` give it.
    #[wasm_bindgen(js_name = reportOf)]
    pub fn report_of(
        &self,
        agent: &str,
        split: &str,
        limit: Option<u32>,
        outcomes: &str,
    ) -> Result<String, JsError> {
        let outcomes: Vec<crate::metrics::Outcome> = serde_json::from_str(outcomes)
            .map_err(|e| JsError::new(&format!("outcomes are not an array of outcomes: {e}")))?;
        let report =
            App::report_of(agent, split, limit.map(|l| l as usize), &outcomes).map_err(js_err)?;
        Ok(serde_json::to_string_pretty(&report).expect("report serialises"))
    }
}

/// `progress(done, total)` in JavaScript, as the evaluator calls it (a throwing callback does
/// not stop the evaluation).
fn reporter(progress: &js_sys::Function) -> impl FnMut(usize, usize) + '_ {
    |done, total| {
        let _ = progress.call2(
            &JsValue::NULL,
            &JsValue::from(done as u32),
            &JsValue::from(total as u32),
        );
    }
}
