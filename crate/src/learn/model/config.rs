//! What a policy is: its kind (ours, the baseline, the ablations), its configuration, and
//! its adaptation (SAVN's window, inner steps and α), as the weights manifest records them.

use super::{CELLS, EMBED, HIDDEN, WINDOW};
pub use crate::detect::Detector;
use serde::{Deserialize, Serialize};

/// Which policy (one `--model` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    Ours,
    Baseline,
    NoTarget,
    NoAction,
    NoMemory,
    Beta1,
    Mha,
    Concat,
    /// Scene Prior (Yang et al. 2018, as SAVN builds it): the baseline's embedding joined with a
    /// graph branch over the object classes (`scene_prior.rs`).
    ScenePrior,
    /// Du et al. 2020's object relation graph (the detector setting's agent, `org.rs`): the
    /// detections' relation graph as 7 × 7 class maps, joined with the image's cells.
    Org,
    /// Ours in the detector setting: eqs. 2–9 over cells that carry ORG's class maps.
    OursOrg,
}

impl ModelKind {
    pub const ALL: [ModelKind; 11] = [
        ModelKind::Ours,
        ModelKind::Baseline,
        ModelKind::NoTarget,
        ModelKind::NoAction,
        ModelKind::NoMemory,
        ModelKind::Beta1,
        ModelKind::Mha,
        ModelKind::Concat,
        ModelKind::ScenePrior,
        ModelKind::Org,
        ModelKind::OursOrg,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Ours => "ours",
            ModelKind::Baseline => "baseline",
            ModelKind::NoTarget => "no-target",
            ModelKind::NoAction => "no-action",
            ModelKind::NoMemory => "no-memory",
            ModelKind::Beta1 => "beta1",
            ModelKind::Mha => "mha",
            ModelKind::Concat => "concat",
            ModelKind::ScenePrior => "scene-prior",
            ModelKind::Org => "org",
            ModelKind::OursOrg => "ours-org",
        }
    }

    pub fn parse(s: &str) -> Result<ModelKind, String> {
        ModelKind::ALL
            .into_iter()
            .find(|k| k.name() == s.trim())
            .ok_or_else(|| {
                let names: Vec<&str> = ModelKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown model '{s}' (expected one of {})", names.join(", "))
            })
    }

    /// Which of the three attention terms of eq. 9 the model keeps (target, action, memory).
    pub(super) fn terms(self) -> [bool; 3] {
        match self {
            ModelKind::NoTarget => [false, true, true],
            ModelKind::NoAction => [true, false, true],
            ModelKind::NoMemory => [true, true, false],
            _ => [true, true, true],
        }
    }

    /// Whether the model attends over the 7 × 7 grid (every model but the baseline, Scene
    /// Prior and ORG, whose attention maps are uniform placeholders).
    pub fn has_spatial_attention(self) -> bool {
        !matches!(
            self,
            ModelKind::Baseline | ModelKind::ScenePrior | ModelKind::Org
        )
    }

    /// Whether the model reads the detector's rows (the detector setting): ORG and ours on ORG.
    pub fn uses_detections(self) -> bool {
        matches!(self, ModelKind::Org | ModelKind::OursOrg)
    }

    /// Whether the model is SAVN's baseline embedding, alone or with the Scene Prior graph.
    pub fn has_baseline_embedding(self) -> bool {
        matches!(self, ModelKind::Baseline | ModelKind::ScenePrior)
    }

    /// The LSTM's input width d_in.
    pub fn lstm_input(self) -> usize {
        match self {
            ModelKind::Concat => 3 * CELLS * EMBED,
            ModelKind::Mha => EMBED,
            ModelKind::ScenePrior => CELLS * EMBED + super::scene_prior::GRAPH_OUT,
            _ => CELLS * EMBED,
        }
    }

    /// Floating-point operations of one training env step in the LSTM's two matmuls alone:
    /// forward, input gradient and weight gradient, 2 × (d_in + 512) × 2048 each. A lower bound
    /// on the whole step (ours: 44.8 of ~46 MFLOP), so a GEMM rate over it bounds the training
    /// rate from above.
    pub fn lstm_training_flops_per_step(self) -> f64 {
        3.0 * 2.0 * ((self.lstm_input() + HIDDEN) * 4 * HIDDEN) as f64
    }
}

/// Sizes the model is built for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    pub kind: ModelKind,
    /// Channels of the encoder's 7×7 grid (d_v).
    pub feature_dim: usize,
    /// Word-vector width (d_g).
    pub word_dim: usize,
    /// SAVN's adaptation (the inner steps on the learned loss); `None` for a non-adaptive
    /// policy (and in every manifest written before adaptation existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<Adaptation>,
    /// The detector whose rows a detector-setting policy reads (ORG, ours on ORG); `None` for
    /// every other policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<Detector>,
}

impl ModelConfig {
    /// A non-adaptive policy's sizes.
    pub fn new(kind: ModelKind, feature_dim: usize, word_dim: usize) -> ModelConfig {
        ModelConfig {
            kind,
            feature_dim,
            word_dim,
            adaptation: None,
            detector: kind.uses_detections().then_some(Detector::Degraded),
        }
    }

    /// Refuses a configuration no policy is built for: a detector on a policy that reads no
    /// detections, none on one that does, an adaptive detector-setting policy (they train
    /// non-adaptive, as Du et al.'s), an adaptation out of range.
    pub fn validate(&self) -> Result<(), String> {
        let kind = self.kind.name();
        match (self.kind.uses_detections(), self.detector) {
            (true, None) => return Err(format!("a '{kind}' policy needs a detector")),
            (false, Some(d)) => {
                return Err(format!(
                "a '{kind}' policy reads no detections, yet its manifest names the '{}' detector",
                d.name()
            ))
            }
            _ => {}
        }
        if let Some(a) = self.adaptation {
            if self.kind.uses_detections() {
                return Err(format!(
                    "a '{kind}' policy does not adapt (the detector setting trains non-adaptive)"
                ));
            }
            a.validate()?;
        }
        Ok(())
    }

    /// The policy's name on the page, in reports and as its weights' file name: the kind's
    /// name, "savn" for the adaptive baseline (SAVN is that model), "<kind>-adaptive" otherwise.
    pub fn name(&self) -> String {
        match (self.adaptation, self.kind) {
            (None, kind) => kind.name().to_string(),
            (Some(_), ModelKind::Baseline) => "savn".to_string(),
            (Some(_), kind) => format!("{}-adaptive", kind.name()),
        }
    }

    /// Whether `name` is what [`ModelConfig::name`] gives some policy, adaptive or not.
    pub fn is_policy_name(name: &str) -> bool {
        ModelKind::ALL.into_iter().any(|kind| {
            [None, Some(Adaptation::for_kind(kind))]
                .into_iter()
                .any(|adaptation| {
                    ModelConfig {
                        adaptation,
                        ..ModelConfig::new(kind, 0, 0)
                    }
                    .name()
                        == name
                })
        })
    }
}

/// SAVN's adaptation (docs/ADAPTIVE.md §2): after every `window` steps of an episode that is
/// still running, one plain SGD step θ ← θ − α·∇_θ L_φ on the window just played, at most
/// `steps` times per episode; in training and at test time alike.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adaptation {
    pub window: usize,
    pub steps: usize,
    pub alpha: f32,
}

impl Adaptation {
    /// SAVN's gradient_limit: at most 4 inner steps per episode.
    pub const MAX_STEPS: usize = 4;
    /// The inner step size α of SAVN (the baseline with adaptation).
    pub const SAVN_ALPHA: f32 = 1e-4;
    /// α of ours and its ablations (the paper's code).
    pub const OURS_ALPHA: f32 = 0.01;

    /// The paper's setting for a model: α 0.01 (the paper's code) for ours and its
    /// ablations, 1e-4 for the baseline, which with adaptation is SAVN.
    pub fn for_kind(kind: ModelKind) -> Adaptation {
        Adaptation {
            window: WINDOW,
            steps: Adaptation::MAX_STEPS,
            alpha: if kind == ModelKind::Baseline {
                Adaptation::SAVN_ALPHA
            } else {
                Adaptation::OURS_ALPHA
            },
        }
    }

    /// Refuses a setting the learned loss cannot run: its conv takes exactly 6 steps as
    /// channels; 1–4 inner steps; a finite α in (0, 1].
    pub fn validate(&self) -> Result<(), String> {
        if self.window != WINDOW {
            return Err(format!(
                "adaptation window {} is not supported: the learned loss reads windows of {WINDOW} steps",
                self.window
            ));
        }
        if !(1..=Adaptation::MAX_STEPS).contains(&self.steps) {
            return Err(format!(
                "adaptation steps {} is out of range (1 to {})",
                self.steps,
                Adaptation::MAX_STEPS
            ));
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(format!(
                "adaptation alpha {} is out of range (a number in (0, 1])",
                self.alpha
            ));
        }
        Ok(())
    }
}
