//! The navigation policies in burn (SPEC §4): the paper's spatial attention ("ours", eqs. 2–9),
//! SAVN's non-adaptive baseline, and the ablations. One recurrent step at a time, batched over
//! environments; every step exposes the attention maps for the page.

use crate::rng::Rng;
use crate::rules::Action;
pub use crate::tape::InputTape;
use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};
use burn::tensor::TensorData;

mod attention;
mod config;
mod deltas;
mod layers;
mod learned_loss;
mod org;
mod scene_prior;
pub use attention::*;
pub use config::{Adaptation, Detector, ModelConfig, ModelKind};
pub use deltas::{BatchDeltas, LinearPath, RowDelta};
pub use layers::{BiasFree, Dense, LstmCell};
pub use learned_loss::{
    learned_interaction_loss, learned_loss_directional, learned_loss_with_slopes, LeakySlopes,
    LearnedLoss, WINDOW,
};
pub use org::{
    detection_cells, org_class_maps, org_joint_cells, org_propagate, org_relation_matrix, OrgGraph,
    OrgJoin, DETECTION_INFO, ORG_ACTION,
};
pub use scene_prior::ScenePriorGraph;

/// Cells of the 7×7 grid.
pub const CELLS: usize = 49;
/// Width of the joint embedding space d (SPEC §4).
pub const EMBED: usize = 64;
/// LSTM hidden size.
pub const HIDDEN: usize = 512;
/// Dropout on the normalised cell embeddings (ours) and the conv outputs (baseline).
pub const DROPOUT: f64 = 0.25;

/// A policy: one of the embeddings, the LSTM, actor and critic.
#[derive(Module, Debug)]
pub struct Policy {
    pub attention: Option<SpatialAttention>,
    pub baseline: Option<BaselineEmbed>,
    pub mha: Option<MhaEmbed>,
    /// Scene Prior's graph branch (beside the baseline's embedding).
    pub scene_prior: Option<ScenePriorGraph>,
    /// The detector setting's relation graph (ORG and ours on ORG).
    pub org: Option<OrgGraph>,
    /// ORG's image, action and join layers (ORG alone; ours on ORG attends instead).
    pub org_join: Option<OrgJoin>,
    pub lstm: LstmCell,
    pub actor: Dense,
    pub critic: Dense,
    /// φ, SAVN's learned interaction loss, in an adaptive policy (last, so a non-adaptive
    /// policy's parameters keep their ids).
    pub learned_loss: Option<LearnedLoss>,
    #[module(skip)]
    pub config: ModelConfig,
}

/// What a policy sees at a step: the encoder's cells [B, 49, d_v] (row-major) and, in the
/// detector setting, the detector's rows [B, C, d_v + 6]: per detector class the appearance
/// under its box, the box over the view's side, the confidence and the target indicator
/// (`FeatureCache::percept`; zeros for a class not detected).
#[derive(Clone, Debug)]
pub struct Percept {
    pub cells: Tensor<3>,
    pub detections: Option<Tensor<3>>,
}

impl From<Tensor<3>> for Percept {
    /// The cells alone, for every policy outside the detector setting.
    fn from(cells: Tensor<3>) -> Percept {
        Percept {
            cells,
            detections: None,
        }
    }
}

impl Percept {
    /// The batch rows `rows` (in that order).
    pub fn rows(&self, rows: &[usize]) -> Percept {
        let idx = row_index(rows, &self.cells.device());
        Percept {
            cells: self.cells.clone().select(0, idx.clone()),
            detections: self.detections.clone().map(|d| d.select(0, idx)),
        }
    }
}

/// The batch rows `rows` as an index tensor for `select`.
fn row_index(rows: &[usize], device: &Device) -> Tensor<1, Int> {
    Tensor::from_data(
        TensorData::new(rows.iter().map(|&r| r as i64).collect(), [rows.len()]),
        device,
    )
}

/// The LSTM's input: a vector per row, or ours' attended embedding (eq. 2) kept as its attention
/// and cells for the tape ([`InputTape::lstm_gates_attended`]).
#[allow(clippy::large_enum_variant)] // made and consumed once per step, never stored
pub enum LstmInput {
    Flat(Tensor<2>),
    Attended {
        p: Tensor<2>,
        s: Tensor<3>,
        /// The tape's record of the map that made `s`.
        cells_record: usize,
    },
}

impl LstmInput {
    /// The input as one vector per row (eq. 2's flattening for an attended one).
    pub fn into_flat(self) -> Tensor<2> {
        match self {
            LstmInput::Flat(x) => x,
            LstmInput::Attended { p, s, .. } => attended_embedding(p, s),
        }
    }
}

/// Recurrent state carried between steps.
#[derive(Clone, Debug)]
pub struct Recurrent {
    pub h: Tensor<2>,
    pub c: Tensor<2>,
    /// The previous step's action probabilities u_a (zeros at the start, as in SAVN).
    pub prev_probs: Tensor<2>,
}

impl Recurrent {
    pub fn zeros(batch: usize, device: &Device) -> Recurrent {
        Recurrent {
            h: Tensor::zeros([batch, HIDDEN], device),
            c: Tensor::zeros([batch, HIDDEN], device),
            prev_probs: Tensor::zeros([batch, Action::COUNT], device),
        }
    }

    /// This state with `fresh` zero rows (episodes starting now) appended.
    pub fn with_fresh_rows(self, fresh: usize) -> Recurrent {
        let device = self.h.device();
        let zeros = Recurrent::zeros(fresh, &device);
        Recurrent {
            h: Tensor::cat(vec![self.h, zeros.h], 0),
            c: Tensor::cat(vec![self.c, zeros.c], 0),
            prev_probs: Tensor::cat(vec![self.prev_probs, zeros.prev_probs], 0),
        }
    }

    /// The state of the batch rows `rows` (in that order), e.g. the episodes still running.
    pub fn rows(&self, rows: &[usize]) -> Recurrent {
        let idx = row_index(rows, &self.h.device());
        Recurrent {
            h: self.h.clone().select(0, idx.clone()),
            c: self.c.clone().select(0, idx.clone()),
            prev_probs: self.prev_probs.clone().select(0, idx),
        }
    }
}

/// What one step returns: the actor's logits, the critic's value, the next recurrent state and
/// the attention maps (p, p_g, p_a, p_m over the 49 cells, β), for visualisation.
#[derive(Clone, Debug)]
pub struct StepOutput {
    pub logits: Tensor<2>,
    pub value: Tensor<2>,
    pub state: Recurrent,
    pub maps: AttentionMaps,
}

#[derive(Clone, Debug)]
pub struct AttentionMaps {
    pub p: Tensor<2>,
    pub p_g: Tensor<2>,
    pub p_a: Tensor<2>,
    pub p_m: Tensor<2>,
    pub beta: Tensor<2>,
}

impl AttentionMaps {
    /// The placeholder of a policy without spatial attention (the baseline, Scene Prior, ORG):
    /// every map uniform over the cells, β zero.
    pub fn uniform(batch: usize, device: &Device) -> AttentionMaps {
        let uniform = Tensor::ones([batch, CELLS], device) / CELLS as f32;
        AttentionMaps {
            p: uniform.clone(),
            p_g: uniform.clone(),
            p_a: uniform.clone(),
            p_m: uniform,
            beta: Tensor::zeros([batch, 3], device),
        }
    }
}

impl Policy {
    /// A freshly initialised policy (SAVN's initialisation), deterministic from `seed`.
    pub fn new(config: ModelConfig, seed: u64, device: &Device) -> Policy {
        let mut rng = Rng::derived(seed, &[0x1417]);
        let (dv, dw) = (config.feature_dim, config.word_dim);
        let [tg, ta, tm] = config.kind.terms();
        let classes = crate::detect::detector_classes().len();
        // Ours on ORG attends over cells that carry the C class maps beside the d_v features.
        let cell_width = dv
            + if config.kind == ModelKind::OursOrg {
                classes
            } else {
                0
            };
        let attention = matches!(
            config.kind,
            ModelKind::Ours
                | ModelKind::NoTarget
                | ModelKind::NoAction
                | ModelKind::NoMemory
                | ModelKind::Beta1
                | ModelKind::Concat
                | ModelKind::OursOrg
        )
        .then(|| SpatialAttention {
            w_v: Dense::uniform(&mut rng, cell_width, EMBED, device),
            w_g: tg.then(|| Dense::uniform(&mut rng, dw, EMBED, device)),
            w_a: ta.then(|| Dense::uniform(&mut rng, Action::COUNT, EMBED, device)),
            w_m: tm.then(|| Dense::uniform(&mut rng, HIDDEN, EMBED, device)),
            w_beta: (config.kind != ModelKind::Beta1 && config.kind != ModelKind::Concat)
                .then(|| Dense::uniform(&mut rng, HIDDEN, 3, device)),
        });
        let baseline = config.kind.has_baseline_embedding().then(|| BaselineEmbed {
            conv1: Dense::uniform(&mut rng, dv, 64, device),
            word: Dense::uniform(&mut rng, dw, 64, device),
            action: Dense::uniform(&mut rng, Action::COUNT, 10, device),
            conv2: Dense::uniform(&mut rng, 138, 64, device),
        });
        let mha = (config.kind == ModelKind::Mha).then(|| MhaEmbed {
            w_v: Dense::uniform(&mut rng, dv, EMBED, device),
            w_g: Dense::uniform(&mut rng, dw, EMBED, device),
            w_a: Dense::uniform(&mut rng, Action::COUNT, EMBED, device),
            w_m: Dense::uniform(&mut rng, HIDDEN, EMBED, device),
            q: Dense::uniform(&mut rng, EMBED, EMBED, device),
            k: Dense::uniform(&mut rng, EMBED, EMBED, device),
            v: Dense::uniform(&mut rng, EMBED, EMBED, device),
            out: Dense::uniform(&mut rng, EMBED, EMBED, device),
        });
        let scene_prior = (config.kind == ModelKind::ScenePrior)
            .then(|| ScenePriorGraph::new(&mut rng, dv, dw, device));
        let org = config
            .kind
            .uses_detections()
            .then(|| OrgGraph::new(&mut rng, classes, dv, device));
        let org_join =
            (config.kind == ModelKind::Org).then(|| OrgJoin::new(&mut rng, dv, classes, device));
        let lstm = LstmCell::new(&mut rng, config.kind.lstm_input(), device);
        let actor = Dense::normalised_columns(&mut rng, HIDDEN, Action::COUNT, 0.01, device);
        let critic = Dense::normalised_columns(&mut rng, HIDDEN, 1, 1.0, device);
        let learned_loss = config
            .adaptation
            .is_some()
            .then(|| LearnedLoss::new(&mut rng, device));
        Policy {
            attention,
            baseline,
            mha,
            scene_prior,
            org,
            org_join,
            lstm,
            actor,
            critic,
            learned_loss,
            config,
        }
        .with_numbered_ids()
    }

    /// Numbers the parameters' ids in visit order. burn draws ids at random and a burnpack
    /// records them, so without this the same training saved different bytes in every process
    /// (the kill-and-resume test compares checkpoints byte for byte).
    fn with_numbered_ids(self) -> Policy {
        struct Numbered(u64);
        impl burn::module::ModuleMapper for Numbered {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let (_, value, mapper) = param.consume();
                self.0 += 1;
                Param::from_mapped_value(burn::module::ParamId::from(self.0), value, mapper)
            }
        }
        self.map(&mut Numbered(0))
    }

    /// A Scene Prior policy with the run's frozen inputs, `encoder`'s class head and `words`'
    /// node vectors (a fresh policy holds placeholders); any other policy as it is.
    pub fn with_scene_prior_inputs(
        mut self,
        encoder: &crate::encoder::Encoder,
        words: &crate::words::WordVectors,
    ) -> Policy {
        if let Some(graph) = self.scene_prior.take() {
            self.scene_prior = Some(graph.inputs_from(encoder, words));
        }
        self
    }

    /// The parameters no gradient reaches: Scene Prior's frozen inputs (none elsewhere).
    pub fn frozen_parameters(&self) -> Vec<burn::module::ParamId> {
        self.scene_prior
            .as_ref()
            .map(|g| g.frozen_ids().to_vec())
            .unwrap_or_default()
    }

    /// This policy made adaptive: `adaptation` and a freshly initialised learned loss φ
    /// (deterministic from `seed`), e.g. to meta-train from a non-adaptive policy's θ.
    pub fn with_adaptation(mut self, adaptation: Adaptation, seed: u64) -> Policy {
        let device = self.critic.bias.val().device();
        let mut rng = Rng::derived(seed, &[0x4c70]);
        self.learned_loss = Some(LearnedLoss::new(&mut rng, &device));
        self.config.adaptation = Some(adaptation);
        self.with_numbered_ids()
    }

    /// The adaptation and the learned loss of an adaptive policy; `None` for a non-adaptive one.
    pub fn adaptation(&self) -> Option<(Adaptation, &LearnedLoss)> {
        Some((self.config.adaptation?, self.learned_loss.as_ref()?))
    }

    /// One recurrent step. `features`: the cells [B, 49, d_v] (row-major), with the detector's
    /// rows in the detector setting ([`Percept`]); `words` [B, d_g]. `dropout_rng` is `Some` in
    /// training.
    pub fn step(
        &self,
        features: impl Into<Percept>,
        words: Tensor<2>,
        state: &Recurrent,
        dropout_rng: Option<&mut Rng>,
    ) -> StepOutput {
        self.step_taped(features, words, state, dropout_rng, None)
    }

    /// [`Policy::step`] for training: with a tape, the LSTM input is recorded so that W_ih's
    /// gradient is computed once per rollout ([`InputTape`]).
    pub fn step_taped(
        &self,
        features: impl Into<Percept>,
        words: Tensor<2>,
        state: &Recurrent,
        dropout_rng: Option<&mut Rng>,
        tape: Option<&mut InputTape>,
    ) -> StepOutput {
        let path = LinearPath { tape, deltas: None };
        self.step_through(
            features.into(),
            words,
            state,
            Dropout::from_option(dropout_rng),
            path,
        )
    }

    /// One step with each batch row's own adapted parameters θ_0 + Δ ([`BatchDeltas`]),
    /// through the tape when there is one.
    pub fn step_adapted(
        &self,
        features: impl Into<Percept>,
        words: Tensor<2>,
        state: &Recurrent,
        dropout: Dropout,
        tape: Option<&mut InputTape>,
        deltas: &BatchDeltas,
    ) -> StepOutput {
        let path = LinearPath {
            tape,
            deltas: Some(deltas),
        };
        self.step_through(features.into(), words, state, dropout, path)
    }

    /// The step's attention maps alone, without the LSTM and the heads: the maps are computed
    /// from the previous state, before the recurrent core. The page shows θ_0's maps beside an
    /// adapted policy's this way, at the cost of the attention only.
    pub fn attention_maps(
        &self,
        features: impl Into<Percept>,
        words: Tensor<2>,
        state: &Recurrent,
    ) -> AttentionMaps {
        let mut path = LinearPath {
            tape: None,
            deltas: None,
        };
        self.embed(features.into(), words, state, Dropout::Off, &mut path)
            .1
    }

    fn step_through(
        &self,
        features: Percept,
        words: Tensor<2>,
        state: &Recurrent,
        dropout_rng: Dropout,
        path: LinearPath,
    ) -> StepOutput {
        let mut tape = path;
        let (x, maps) = self.embed(features, words, state, dropout_rng, &mut tape);
        let (h, c) = self
            .lstm
            .forward(x, state.h.clone(), state.c.clone(), &mut tape);
        let logits = self.actor.forward_taped(h.clone(), &mut tape);
        let value = self.critic.forward_taped(h.clone(), &mut tape);
        let probs = softmax(logits.clone(), 1);
        StepOutput {
            logits,
            value,
            state: Recurrent {
                h,
                c,
                prev_probs: probs,
            },
            maps,
        }
    }

    /// The LSTM's input and the step's attention maps: the attended embedding (eqs. 2–9, over
    /// cells that carry ORG's class maps for ours on ORG), the baseline's convolutional joint
    /// embedding, ORG's, or the MHA ablation's.
    fn embed(
        &self,
        percept: Percept,
        words: Tensor<2>,
        state: &Recurrent,
        mut dropout_rng: Dropout,
        tape: &mut LinearPath,
    ) -> (LstmInput, AttentionMaps) {
        let Percept {
            cells: features,
            detections,
        } = percept;
        let [b, _, dv] = features.dims();
        let device = features.device();
        let class_maps = self.org.as_ref().map(|graph| {
            let rows = detections.expect("a detector-setting policy steps on the detector's rows");
            let width = rows.dims()[2];
            let appearance = rows.clone().narrow(2, 0, dv);
            let info = rows.narrow(2, dv, width - dv);
            graph.class_maps(appearance, info, tape)
        });
        // Ours on ORG: eq. 2's s over [v ; o], the cells and the class maps at each cell.
        let (features, class_maps) = match class_maps {
            Some(maps) if self.attention.is_some() => (detection_cells(features, maps), None),
            other => (features, other),
        };
        let (x, maps) = if let Some(att) = &self.attention {
            let cells_record = tape.tape.as_deref().map(InputTape::next_record);
            let s = att.w_v.forward_taped(features, tape);
            let s_hat = dropout(l2_normalise(s.clone()), &mut dropout_rng);
            let mut potential = |w: &Option<Dense>, q: Tensor<2>| {
                w.as_ref().map(|w| {
                    cosine_potential(s_hat.clone(), l2_normalise(w.forward_taped(q, tape)))
                })
            };
            let phi_g = potential(&att.w_g, words);
            let phi_a = potential(&att.w_a, state.prev_probs.clone());
            let phi_m = potential(&att.w_m, state.h.clone());
            let beta = match &att.w_beta {
                Some(w) => w.forward_taped(state.h.clone(), tape),
                None => Tensor::ones([b, 3], &device),
            };
            let p = fused_attention([phi_g.clone(), phi_a.clone(), phi_m.clone()], beta.clone());
            // A removed unit shows as uniform attention.
            let unit = |phi: Option<Tensor<2>>| {
                phi.map(unit_attention)
                    .unwrap_or_else(|| Tensor::ones([b, CELLS], &device) / CELLS as f32)
            };
            let (p_g, p_a, p_m) = (unit(phi_g), unit(phi_a), unit(phi_m));
            let x = if self.config.kind == ModelKind::Concat {
                LstmInput::Flat(Tensor::cat(
                    vec![
                        attended_embedding(p_g.clone(), s.clone()),
                        attended_embedding(p_a.clone(), s.clone()),
                        attended_embedding(p_m.clone(), s),
                    ],
                    1,
                ))
            } else {
                match cells_record {
                    // Training without adapted rows: the tape keeps x factored by cell, and
                    // defers s's gradient to W_v alone, so not where s hangs off the graph.
                    Some(cells_record) if tape.deltas.is_none() && self.org.is_none() => {
                        LstmInput::Attended {
                            p: p.clone(),
                            s,
                            cells_record,
                        }
                    }
                    _ => LstmInput::Flat(attended_embedding(p.clone(), s)),
                }
            };
            (
                x,
                AttentionMaps {
                    p,
                    p_g,
                    p_a,
                    p_m,
                    beta,
                },
            )
        } else if let Some(base) = &self.baseline {
            let graph_features = features.clone();
            let v = dropout(
                relu(base.conv1.forward_taped(features, tape)),
                &mut dropout_rng,
            );
            let w = relu(base.word.forward_taped(words, tape))
                .unsqueeze_dim::<3>(1)
                .repeat_dim(1, CELLS);
            let a = relu(base.action.forward_taped(state.prev_probs.clone(), tape))
                .unsqueeze_dim::<3>(1)
                .repeat_dim(1, CELLS);
            let joint = Tensor::cat(vec![v, w, a], 2);
            let x = dropout(
                relu(base.conv2.forward_taped(joint, tape)),
                &mut dropout_rng,
            )
            .reshape([b, CELLS * 64]);
            let x = LstmInput::Flat(match &self.scene_prior {
                Some(graph) => Tensor::cat(vec![x, graph.embed(graph_features, tape)], 1),
                None => x,
            });
            (x, AttentionMaps::uniform(b, &device))
        } else if let (Some(org), Some(maps)) = (&self.org_join, class_maps) {
            // ORG step 4: the image's and the action's embeddings joined with the class maps.
            let v = dropout(
                relu(org.image.forward_taped(features, tape)),
                &mut dropout_rng,
            );
            let a = relu(org.action.forward_taped(state.prev_probs.clone(), tape));
            let joint = org_joint_cells(v, maps, a);
            let x = dropout(relu(org.join.forward_taped(joint, tape)), &mut dropout_rng)
                .reshape([b, CELLS * EMBED]);
            (LstmInput::Flat(x), AttentionMaps::uniform(b, &device))
        } else {
            let mha = self.mha.as_ref().expect("one embedding per policy");
            let (x, maps) = self.mha_embed(mha, features, words, state, dropout_rng, tape);
            (LstmInput::Flat(x), maps)
        };
        (x, maps)
    }

    /// The MHA ablation: queries g, a, m attend over the cells with 4 heads; the three attended
    /// vectors are averaged (the spatial layout is lost). p is the mean attention over queries
    /// and heads; p_g, p_a, p_m the per-query means over heads.
    fn mha_embed(
        &self,
        mha: &MhaEmbed,
        features: Tensor<3>,
        words: Tensor<2>,
        state: &Recurrent,
        mut dropout_rng: Dropout,
        tape: &mut LinearPath,
    ) -> (Tensor<2>, AttentionMaps) {
        let [b, n, _] = features.dims();
        let s = dropout(
            relu(mha.w_v.forward_taped(features, tape)),
            &mut dropout_rng,
        );
        let queries = Tensor::cat(
            vec![
                mha.w_g.forward_taped(words, tape).unsqueeze_dim::<3>(1),
                mha.w_a
                    .forward_taped(state.prev_probs.clone(), tape)
                    .unsqueeze_dim::<3>(1),
                mha.w_m
                    .forward_taped(state.h.clone(), tape)
                    .unsqueeze_dim::<3>(1),
            ],
            1,
        );
        let hd = EMBED / MHA_HEADS;
        let split = |t: Tensor<3>, len: usize| t.reshape([b, len, MHA_HEADS, hd]).swap_dims(1, 2);
        let q = split(mha.q.forward_taped(queries, tape), 3);
        let k = split(mha.k.forward_taped(s.clone(), tape), n);
        let v = split(mha.v.forward_taped(s, tape), n);
        let scores = q.matmul(k.swap_dims(2, 3)) / (hd as f32).sqrt();
        let weights = softmax(scores, 3); // [B, heads, 3, 49]
        let attended = weights
            .clone()
            .matmul(v)
            .swap_dims(1, 2)
            .reshape([b, 3, EMBED]);
        let x = mha
            .out
            .forward_taped(attended, tape)
            .mean_dim(1)
            .reshape([b, EMBED]);
        let per_query = weights.mean_dim(1).reshape([b, 3, n]);
        let pick = |k: usize| per_query.clone().narrow(1, k, 1).reshape([b, n]);
        let p = per_query.clone().mean_dim(1).reshape([b, n]);
        let device = x.device();
        (
            x,
            AttentionMaps {
                p,
                p_g: pick(0),
                p_a: pick(1),
                p_m: pick(2),
                beta: Tensor::zeros([b, 3], &device),
            },
        )
    }
}

/// Parameter count of a module.
pub fn parameter_count<M: Module>(m: &M) -> usize {
    m.num_params()
}

/// The largest difference of `b` from `a`, relative to `a`'s largest magnitude (tests).
#[cfg(all(test, not(target_arch = "wasm32")))]
pub(crate) fn relative_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().fold(1e-6f32, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::tape::TapedGradient;
    use burn::module::{ModuleVisitor, ParamId};
    use std::collections::HashMap;

    const DV: usize = 8;
    const DW: usize = 5;

    /// Every policy's name is recognised as one, with and without adaptation, and the
    /// adaptive baseline is SAVN; other names are not.
    #[test]
    fn policy_names_are_recognised() {
        let mut names = Vec::new();
        for kind in ModelKind::ALL {
            let mut config = ModelConfig::new(kind, DV, DW);
            names.push(config.name());
            config.adaptation = Some(Adaptation::for_kind(kind));
            names.push(config.name());
        }
        assert!(
            names.contains(&"savn".to_string()) && names.contains(&"ours-adaptive".to_string())
        );
        for name in &names {
            assert!(ModelConfig::is_policy_name(name), "{name}");
        }
        let unique: std::collections::HashSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "two policies share a name");
        for other in [
            "robot",
            "baseline-adaptive",
            "savn-adaptive",
            "-adaptive",
            "random",
        ] {
            assert!(!ModelConfig::is_policy_name(other), "{other}");
        }
    }

    fn device() -> Device {
        Device::flex()
    }

    fn random(shape: [usize; 3], seed: u64, device: &Device) -> Tensor<3> {
        let mut rng = Rng::new(seed);
        let n = shape.iter().product();
        Tensor::from_data(
            TensorData::new(
                (0..n).map(|_| rng.range(-1.0, 1.0)).collect::<Vec<f32>>(),
                shape,
            ),
            device,
        )
    }

    fn random2(shape: [usize; 2], seed: u64, device: &Device) -> Tensor<2> {
        random([1, shape[0], shape[1]], seed, device).reshape(shape)
    }

    fn policy(kind: ModelKind, device: &Device) -> Policy {
        Policy::new(ModelConfig::new(kind, DV, DW), 3, device)
    }

    /// What `kind` sees in `b` views: random cells, and for a detector-setting kind random
    /// detector rows (appearance, box and confidence in [0, 1], the indicator one-hot on a
    /// class of each row's own).
    fn seen(kind: ModelKind, b: usize, seed: u64, device: &Device) -> Percept {
        let cells = random([b, CELLS, DV], seed, device);
        if !kind.uses_detections() {
            return cells.into();
        }
        let c = crate::detect::detector_classes().len();
        let mut rng = Rng::new(seed ^ 0xde7ec7);
        let mut v = Vec::with_capacity(b * c * (DV + DETECTION_INFO));
        for row in 0..b {
            for class in 0..c {
                v.extend((0..DV).map(|_| rng.range(-1.0, 1.0)));
                v.extend((0..DETECTION_INFO - 1).map(|_| rng.range(0.0, 1.0)));
                v.push(if class == (7 * row + 3) % c { 1.0 } else { 0.0 });
            }
        }
        Percept {
            cells,
            detections: Some(Tensor::from_data(
                TensorData::new(v, [b, c, DV + DETECTION_INFO]),
                device,
            )),
        }
    }

    /// Rows `rows` of [`seen`]'s `b` views for `seed`.
    fn seen_rows(kind: ModelKind, b: usize, rows: &[usize], seed: u64, device: &Device) -> Percept {
        let all = seen(kind, b, seed, device);
        Percept {
            cells: all.cells.select(0, row_index(rows, device)),
            detections: all.detections.map(|t| t.select(0, row_index(rows, device))),
        }
    }

    /// Both detector-setting policies act on the detections; ORG knows its target by the
    /// indicator alone (its word vector changes nothing), ours on ORG by its word vector too.
    #[test]
    fn the_detections_steer_the_detector_policies_and_org_ignores_the_word() {
        let d = device();
        for kind in [ModelKind::Org, ModelKind::OursOrg] {
            let p = policy(kind, &d);
            let st = warm_state(&p, 2, &d);
            let views = seen(kind, 2, 60, &d);
            let words = random2([2, DW], 61, &d);
            let base = vec2(p.step(views.clone(), words.clone(), &st, None).logits);
            let other = Percept {
                cells: views.cells.clone(),
                detections: seen(kind, 2, 62, &d).detections,
            };
            let moved = vec2(p.step(other, words.clone(), &st, None).logits);
            assert_ne!(
                moved,
                base,
                "{}: the detections change nothing",
                kind.name()
            );
            let reworded = vec2(p.step(views, random2([2, DW], 63, &d), &st, None).logits);
            match kind {
                ModelKind::Org => assert_eq!(reworded, base, "ORG read the word vector"),
                _ => assert_ne!(reworded, base, "ours on ORG ignores its word vector"),
            }
        }
    }

    /// A state after one step, so h and u_a are not zero.
    fn warm_state(p: &Policy, b: usize, device: &Device) -> Recurrent {
        let out = p.step(
            seen(p.config.kind, b, 1, device),
            random2([b, DW], 2, device),
            &Recurrent::zeros(b, device),
            None,
        );
        out.state
    }

    fn vec2(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// Training drops finished episodes from the batch (`a2c_loss`): a step on some rows of a
    /// state must give exactly those rows of the step on the whole batch, for every model.
    #[test]
    fn a_step_on_some_rows_equals_those_rows_of_the_whole_batch() {
        let d = device();
        let rows = [3usize, 0, 2];
        for kind in ModelKind::ALL {
            let p = policy(kind, &d);
            let st = warm_state(&p, 4, &d);
            let feats = seen(kind, 4, 5, &d);
            let words = random2([4, DW], 6, &d);
            let whole = p.step(feats.clone(), words.clone(), &st, None);
            let idx = Tensor::<1, Int>::from_data(
                TensorData::new(rows.iter().map(|&r| r as i64).collect(), [rows.len()]),
                &d,
            );
            let part = p.step(
                feats.rows(&rows),
                words.select(0, idx),
                &st.rows(&rows),
                None,
            );
            let (a, b) = (vec2(whole.logits), vec2(part.logits));
            let (ha, hb) = (vec2(whole.state.h), vec2(part.state.h));
            for (k, &r) in rows.iter().enumerate() {
                for j in 0..Action::COUNT {
                    let (x, y) = (a[r * Action::COUNT + j], b[k * Action::COUNT + j]);
                    assert!(
                        (x - y).abs() < 1e-5,
                        "{kind:?} row {r} logit {j}: {x} vs {y}"
                    );
                }
                for j in 0..HIDDEN {
                    let (x, y) = (ha[r * HIDDEN + j], hb[k * HIDDEN + j]);
                    assert!((x - y).abs() < 1e-5, "{kind:?} row {r} h {j}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn every_attention_distribution_sums_to_one() {
        let d = device();
        for kind in ModelKind::ALL {
            let p = policy(kind, &d);
            let st = warm_state(&p, 3, &d);
            let out = p.step(seen(kind, 3, 4, &d), random2([3, DW], 5, &d), &st, None);
            for (name, m) in [
                ("p", out.maps.p),
                ("p_g", out.maps.p_g),
                ("p_a", out.maps.p_a),
                ("p_m", out.maps.p_m),
            ] {
                let v = vec2(m);
                assert_eq!(v.len(), 3 * CELLS);
                for row in v.chunks(CELLS) {
                    let s: f32 = row.iter().sum();
                    assert!((s - 1.0).abs() < 1e-5, "{} {name} sums to {s}", kind.name());
                    assert!(row.iter().all(|&x| x >= 0.0));
                }
            }
            let probs = vec2(softmax(out.logits, 1));
            for row in probs.chunks(Action::COUNT) {
                assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn attention_maps_alone_are_the_steps_maps() {
        let d = device();
        for kind in ModelKind::ALL {
            let p = policy(kind, &d);
            let st = warm_state(&p, 3, &d);
            let (f, w) = (seen(kind, 3, 4, &d), random2([3, DW], 5, &d));
            let step = p.step(f.clone(), w.clone(), &st, None).maps;
            let alone = p.attention_maps(f, w, &st);
            for (a, b) in [
                (step.p, alone.p),
                (step.p_g, alone.p_g),
                (step.p_a, alone.p_a),
                (step.p_m, alone.p_m),
                (step.beta, alone.beta),
            ] {
                assert_eq!(vec2(a), vec2(b), "{}", kind.name());
            }
        }
    }

    #[test]
    fn fused_p_is_the_normalised_product_of_eq9() {
        let d = device();
        let p = policy(ModelKind::Ours, &d);
        let st = warm_state(&p, 2, &d);
        let out = p.step(
            random([2, CELLS, DV], 6, &d),
            random2([2, DW], 7, &d),
            &st,
            None,
        );
        let (pf, pg, pa, pm, beta) = (
            vec2(out.maps.p),
            vec2(out.maps.p_g),
            vec2(out.maps.p_a),
            vec2(out.maps.p_m),
            vec2(out.maps.beta),
        );
        for b in 0..2 {
            let (bg, ba, bm) = (
                beta[b * 3] as f64,
                beta[b * 3 + 1] as f64,
                beta[b * 3 + 2] as f64,
            );
            let prod: Vec<f64> = (0..CELLS)
                .map(|i| {
                    (pg[b * CELLS + i] as f64).powf(bg)
                        * (pa[b * CELLS + i] as f64).powf(ba)
                        * (pm[b * CELLS + i] as f64).powf(bm)
                })
                .collect();
            let z: f64 = prod.iter().sum();
            for i in 0..CELLS {
                let want = prod[i] / z;
                assert!(
                    (pf[b * CELLS + i] as f64 - want).abs() < 1e-5,
                    "cell {i}: {} vs {want}",
                    pf[b * CELLS + i]
                );
            }
        }
    }

    #[test]
    fn each_ablation_removes_exactly_its_term() {
        let d = device();
        let feats = random([2, CELLS, DV], 8, &d);
        let words = random2([2, DW], 9, &d);
        for kind in [
            ModelKind::NoTarget,
            ModelKind::NoAction,
            ModelKind::NoMemory,
            ModelKind::Beta1,
            ModelKind::Ours,
        ] {
            let p = policy(kind, &d);
            let st = warm_state(&p, 2, &d);
            let out = p.step(feats.clone(), words.clone(), &st, None);
            let att = p.attention.as_ref().unwrap();
            // Recompute eq. 9 by hand with exactly the terms this model should keep.
            let keep = kind.terms();
            assert_eq!(
                [att.w_g.is_some(), att.w_a.is_some(), att.w_m.is_some()],
                keep,
                "{}: parameters of a removed term",
                kind.name()
            );
            let s_hat = l2_normalise(att.w_v.forward(feats.clone()));
            let phi = |w: &Option<Dense>, q: Tensor<2>| {
                w.as_ref()
                    .map(|w| cosine_potential(s_hat.clone(), l2_normalise(w.forward(q))))
            };
            let (phi_g, phi_a, phi_m) = (
                phi(&att.w_g, words.clone()),
                phi(&att.w_a, st.prev_probs.clone()),
                phi(&att.w_m, st.h.clone()),
            );
            let beta = match &att.w_beta {
                Some(w) => w.forward(st.h.clone()),
                None => Tensor::ones([2, 3], &d),
            };
            let want = fused_attention([phi_g, phi_a, phi_m], beta.clone());
            let (got, want) = (vec2(out.maps.p.clone()), vec2(want));
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-6, "{}", kind.name());
            }
            if kind == ModelKind::Beta1 {
                assert!(vec2(out.maps.beta).iter().all(|&b| b == 1.0));
            }
            // The removed input no longer moves p.
            let changed = match kind {
                ModelKind::NoTarget => {
                    p.step(feats.clone(), random2([2, DW], 99, &d), &st, None)
                        .maps
                        .p
                }
                ModelKind::NoAction => {
                    p.step(
                        feats.clone(),
                        words.clone(),
                        &Recurrent {
                            prev_probs: random2([2, 6], 98, &d),
                            ..st.clone()
                        },
                        None,
                    )
                    .maps
                    .p
                }
                _ => continue,
            };
            assert_eq!(
                vec2(changed),
                got,
                "{} still depends on its removed input",
                kind.name()
            );
        }
        // ...while ours depends on all three.
        let p = policy(ModelKind::Ours, &d);
        let st = warm_state(&p, 2, &d);
        let base = vec2(p.step(feats.clone(), words.clone(), &st, None).maps.p);
        assert_ne!(
            vec2(
                p.step(feats.clone(), random2([2, DW], 99, &d), &st, None)
                    .maps
                    .p
            ),
            base
        );
        assert_ne!(
            vec2(
                p.step(
                    feats.clone(),
                    words.clone(),
                    &Recurrent {
                        prev_probs: random2([2, 6], 98, &d),
                        ..st.clone()
                    },
                    None
                )
                .maps
                .p
            ),
            base
        );
    }

    struct GradCheck<'a> {
        grads: &'a burn::optim::GradientsParams,
        frozen: Vec<ParamId>,
        zero: Vec<String>,
        total: usize,
    }

    impl ModuleVisitor for GradCheck<'_> {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            if self.frozen.contains(&p.id) {
                return;
            }
            self.total += 1;
            let nonzero = self
                .grads
                .get::<D>(p.id)
                .map(|g| g.abs().sum().into_scalar::<f32>() > 0.0)
                .unwrap_or(false);
            if !nonzero {
                self.zero.push(format!("{:?} {:?}", p.id, p.val().dims()));
            }
        }
    }

    #[test]
    fn every_parameter_receives_a_gradient() {
        let d = device().autodiff();
        for kind in ModelKind::ALL {
            let p = policy(kind, &d);
            let mut rng = Rng::new(1);
            let mut st = Recurrent::zeros(2, &d);
            let mut loss: Option<Tensor<1>> = None;
            for t in 0..3 {
                let out = p.step(
                    seen(kind, 2, 10 + t, &d),
                    random2([2, DW], 20, &d),
                    &st,
                    Some(&mut rng),
                );
                let term =
                    out.logits.clone().narrow(1, t as usize, 1).sum() + out.value.clone().sum();
                loss = Some(match loss {
                    Some(l) => l + term,
                    None => term,
                });
                st = out.state;
            }
            let grads = burn::optim::GradientsParams::from_grads(loss.unwrap().backward(), &p);
            let mut check = GradCheck {
                grads: &grads,
                frozen: p.frozen_parameters(),
                zero: Vec::new(),
                total: 0,
            };
            p.visit(&mut check);
            assert!(check.total > 0);
            assert!(
                check.zero.is_empty(),
                "{}: no gradient for {:?}",
                kind.name(),
                check.zero
            );
        }
    }

    /// A BPTT loss over 4 steps of 3 rows, with or without the tape; dropout seeded
    /// identically. Row r's terms are weighted by `weights[r]`, so a one-hot weight gives that
    /// row's (episode's) own loss. With `shrink`, row 1's episode ends after two steps and
    /// rows 0 and 2 go on, in the rollout's way (`set_rows`, `Recurrent::rows`).
    fn rollout_loss(
        p: &Policy,
        d: &Device,
        weights: [f32; 3],
        shrink: bool,
        tape: Option<&mut InputTape>,
    ) -> Tensor<1> {
        let mut rng = Rng::new(7);
        let mut st = Recurrent::zeros(3, d);
        let mut loss: Option<Tensor<1>> = None;
        let mut tape = tape;
        let mut live = vec![0, 1, 2];
        for t in 0..4 {
            if shrink && t == 2 {
                live = vec![0, 2];
                st = st.rows(&live);
                if let Some(tape) = tape.as_deref_mut() {
                    tape.set_rows(&live);
                }
            }
            let b = live.len();
            let w: Vec<f32> = live.iter().map(|&r| weights[r]).collect();
            let w = Tensor::<2>::from_data(TensorData::new(w, [b, 1]), d);
            // The last step shows each live episode its view of step 1 again (a turn undone),
            // which Scene Prior's branch then reuses.
            let view = match t {
                3 => seen_rows(p.config.kind, 3, &live, 41, d),
                _ => seen(p.config.kind, b, 40 + t, d),
            };
            let out = p.step_taped(
                view,
                random2([b, DW], 50, d),
                &st,
                Some(&mut rng),
                tape.as_deref_mut(),
            );
            let term = ((out.logits.clone().narrow(1, t as usize, 1) * 3.0
                + out.value.clone().powf_scalar(2.0))
                * w)
                .sum();
            loss = Some(match loss {
                Some(l) => l + term,
                None => term,
            });
            st = out.state;
        }
        loss.unwrap()
    }

    /// Every trainable parameter's gradient, flattened, by id.
    fn plain_gradients(p: &Policy, loss: Tensor<1>) -> HashMap<ParamId, Vec<f32>> {
        struct Collect<'a> {
            grads: &'a burn::optim::GradientsParams,
            frozen: Vec<ParamId>,
            out: HashMap<ParamId, Vec<f32>>,
        }
        impl ModuleVisitor for Collect<'_> {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                if self.frozen.contains(&p.id) {
                    assert!(
                        self.grads.get::<D>(p.id).is_none(),
                        "a frozen parameter has a gradient"
                    );
                    return;
                }
                let g = self.grads.get::<D>(p.id).expect("plain gradient");
                self.out.insert(p.id, flat(g));
            }
        }
        let grads = burn::optim::GradientsParams::from_grads(loss.backward(), p);
        let mut c = Collect {
            grads: &grads,
            frozen: p.frozen_parameters(),
            out: HashMap::new(),
        };
        p.visit(&mut c);
        c.out
    }

    fn flat<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .unwrap()
    }

    #[test]
    fn taped_gradients_equal_plain_autodiff() {
        let d = device().autodiff();
        for kind in ModelKind::ALL {
            let p = policy(kind, &d);
            let plain = plain_gradients(&p, rollout_loss(&p, &d, [1.0; 3], false, None));
            let mut tape = InputTape::default();
            let mut raw = rollout_loss(&p, &d, [1.0; 3], false, Some(&mut tape)).backward();
            let taped: HashMap<ParamId, Vec<f32>> = tape
                .gradients(&mut raw)
                .into_iter()
                .map(TapedGradient::into_values)
                .collect();
            let untracked = burn::optim::GradientsParams::from_grads(raw, &p);
            assert_eq!(
                untracked.len(),
                0,
                "every parameter is untracked under a tape"
            );
            assert_eq!(plain.len(), taped.len(), "{}", kind.name());
            for (id, a) in &plain {
                let diff = relative_difference(a, &taped[id]);
                assert!(diff < 1e-4, "{}: {id:?} differs by {diff}", kind.name());
            }
        }
    }

    /// The tape equals plain autodiff when episodes finish and leave the batch (rows 0 and 2
    /// go on after two steps, in the rollout's way: `set_rows` and `Recurrent::rows`), for
    /// every kind whose LSTM input the tape keeps factored by cell, for the baseline, and for
    /// Scene Prior (whose node terms the tape keeps per episode).
    #[test]
    fn taped_gradients_equal_plain_autodiff_as_the_batch_shrinks() {
        let d = device().autodiff();
        for kind in [
            ModelKind::Ours,
            ModelKind::NoTarget,
            ModelKind::NoMemory,
            ModelKind::Baseline,
            ModelKind::ScenePrior,
            ModelKind::Org,
            ModelKind::OursOrg,
        ] {
            let p = policy(kind, &d);
            let plain = plain_gradients(&p, rollout_loss(&p, &d, [1.0; 3], true, None));
            let mut tape = InputTape::default();
            let mut raw = rollout_loss(&p, &d, [1.0; 3], true, Some(&mut tape)).backward();
            let taped: HashMap<ParamId, Vec<f32>> = tape
                .gradients(&mut raw)
                .into_iter()
                .map(TapedGradient::into_values)
                .collect();
            assert_eq!(plain.len(), taped.len(), "{}", kind.name());
            for (id, a) in &plain {
                let diff = relative_difference(a, &taped[id]);
                assert!(diff < 1e-4, "{}: {id:?} differs by {diff}", kind.name());
            }
        }
    }

    /// The tape's per-episode gradients equal each episode's own loss differentiated alone.
    #[test]
    fn per_episode_gradients_equal_each_episodes_own_autodiff() {
        let d = device().autodiff();
        for kind in [
            ModelKind::Ours,
            ModelKind::Baseline,
            ModelKind::Mha,
            ModelKind::ScenePrior,
            ModelKind::Org,
            ModelKind::OursOrg,
        ] {
            let p = policy(kind, &d);
            let mut tape = InputTape::default();
            let mut raw = rollout_loss(&p, &d, [1.0; 3], false, Some(&mut tape)).backward();
            let stacked = tape.episode_gradients(&mut raw, 3);
            for e in 0..3 {
                let mut one_hot = [0.0; 3];
                one_hot[e] = 1.0;
                let own = plain_gradients(&p, rollout_loss(&p, &d, one_hot, false, None));
                assert_eq!(own.len(), stacked.len());
                for (id, a) in &own {
                    let diff = relative_difference(a, &stacked[id].dense_step(e));
                    assert!(
                        diff < 1e-4,
                        "{} episode {e}: {id:?} differs by {diff}",
                        kind.name()
                    );
                }
            }
        }
    }

    #[test]
    fn save_then_load_reproduces_outputs_bit_for_bit() {
        let d = device();
        for kind in [
            ModelKind::Ours,
            ModelKind::Baseline,
            ModelKind::Mha,
            ModelKind::ScenePrior,
            ModelKind::OursOrg,
        ] {
            let p = policy(kind, &d);
            let bytes = crate::artifacts::module_bytes(p.clone());
            let record =
                burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
                    .unwrap();
            let q = Policy::new(p.config.clone(), 12345, &d)
                .try_load_record(record)
                .unwrap();
            let st = warm_state(&p, 2, &d);
            let (a, b) = (
                p.step(seen(kind, 2, 30, &d), random2([2, DW], 31, &d), &st, None),
                q.step(seen(kind, 2, 30, &d), random2([2, DW], 31, &d), &st, None),
            );
            let bits = |t: Tensor<2>| vec2(t).iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            assert_eq!(bits(a.logits), bits(b.logits), "{}", kind.name());
            assert_eq!(bits(a.value), bits(b.value));
            assert_eq!(bits(a.maps.p), bits(b.maps.p));
        }
    }

    #[test]
    fn parameter_counts() {
        let d = device();
        let count = |kind| policy(kind, &d).num_params();
        // LSTMCell(3136, 512) alone is 4·512·(3136 + 512) + 4·512 = 7,473,152.
        assert!(count(ModelKind::Ours) > 7_473_152);
        assert!(count(ModelKind::Concat) > 2 * count(ModelKind::Ours));
        assert!(count(ModelKind::Mha) < count(ModelKind::Ours) / 2);
        // ORG's graph over the C detector classes of d_v-wide appearance: Linear(6 → C), 4 × Linear(C →
        // C), Linear(d_v + 6 → 128), Linear(128 → 49); its own layers Linear(d_v → 64),
        // Linear(6 → 10) and Linear(64 + C + 10 → 64); ours on ORG widens W_v by C rows.
        let c = crate::detect::detector_classes().len();
        let linear = |i: usize, o: usize| i * o + o;
        let graph =
            linear(6, c) + 4 * linear(c, c) + linear(DV + DETECTION_INFO, 128) + linear(128, CELLS);
        let core = count(ModelKind::Baseline)
            - policy(ModelKind::Baseline, &d)
                .baseline
                .unwrap()
                .num_params();
        let org_own = linear(DV, 64) + linear(6, 10) + linear(64 + c + 10, 64);
        assert_eq!(count(ModelKind::Org), core + graph + org_own);
        assert_eq!(
            count(ModelKind::OursOrg),
            count(ModelKind::Ours) + graph + c * 64
        );
    }
}
