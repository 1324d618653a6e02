//! The Scene Prior agent's graph branch (Yang et al. 2018, as SAVN's `models/gcn.py` builds it;
//! docs/ADAPTIVE.md §7): the image's class scores and each node's word vector, propagated over
//! the object graph by three bias-free graph layers to one value per node, mapped to 512 and
//! joined with the baseline's 3136-d embedding as the LSTM's input. The branch ignores the
//! target and the action.

use super::layers::{BiasFree, Dense};
use super::{row_index, LinearPath};
use crate::catalog::ObjectClass;
use crate::encoder::Encoder;
use crate::rng::Rng;
use crate::scene_graph::{node_classes, SceneGraph};
use crate::tape::InputTape;
use crate::words::WordVectors;
use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};
use burn::tensor::TensorData;

/// Width of the class and word embeddings, each (SAVN: 512; the graph layers' input is both).
pub const NODE_EMBED: usize = 512;
/// Width of the graph layers (SAVN: 1024).
pub const GRAPH_WIDTH: usize = 1024;
/// Width of the branch's output, joined with the 3136-d embedding (SAVN: 512).
pub const GRAPH_OUT: usize = 512;

#[derive(Module, Debug)]
pub struct ScenePriorGraph {
    /// Frozen: the encoder's class head (d_v → classes), whose most confident cell per class,
    /// through a sigmoid, is the image's class scores (in place of SAVN's ImageNet scores from
    /// its frozen ResNet's fc). Copied from the run's encoder ([`ScenePriorGraph::inputs_from`]).
    pub class_head: Dense,
    /// Frozen: each node's word vector [nodes, d_w] (SAVN's GloVe table of its 83 classes).
    pub node_words: Param<Tensor<2>>,
    /// Linear(classes → 512) on the class scores (SAVN's `get_class_embed`).
    pub class_embed: Dense,
    /// Linear(d_w → 512) on each node's word vector (SAVN's `get_word_embed`).
    pub word_embed: Dense,
    /// Aᵀ of the trainable adjacency, initialised from the committed graph's
    /// D^{-1/2} A D^{-1/2} (SAVN: `self.A`, a trainable parameter).
    pub adjacency_t: BiasFree,
    /// The three bias-free graph layers 1024 → 1024 → 1024 → 1 (SAVN's W0, W1, W2), each
    /// followed by a ReLU as in SAVN. W2 is drawn from [0, b] instead of SAVN's [−b, b]: its
    /// input is non-negative (ReLU outputs through a non-negative adjacency) and its nodes'
    /// inputs are alike, so a single output column whose weights sum negative set every node
    /// to zero at initialisation, and then no gradient ever reached the branch (it happened to
    /// the first seed tried).
    pub w0: BiasFree,
    pub w1: BiasFree,
    pub w2: BiasFree,
    /// Linear(nodes → 512) (SAVN's `final_mapping`).
    pub final_map: Dense,
}

impl ScenePriorGraph {
    /// A fresh branch: SAVN's initialisation for the linear maps, the committed graph for the
    /// adjacency, and placeholder frozen inputs (random class head, random word vectors) until
    /// [`ScenePriorGraph::inputs_from`] sets the run's.
    pub(super) fn new(rng: &mut Rng, feature_dim: usize, word_dim: usize, device: &Device) -> Self {
        let graph = SceneGraph::committed().unwrap_or_else(|e| panic!("{e}"));
        let n = graph.nodes.len();
        let classes = ObjectClass::count();
        let words: Vec<f32> = (0..n * word_dim).map(|_| rng.range(-1.0, 1.0)).collect();
        ScenePriorGraph {
            class_head: Dense::uniform(rng, feature_dim, classes, device),
            node_words: Param::from_tensor(Tensor::from_data(
                TensorData::new(words, [n, word_dim]),
                device,
            )),
            class_embed: Dense::uniform(rng, classes, NODE_EMBED, device),
            word_embed: Dense::uniform(rng, word_dim, NODE_EMBED, device),
            adjacency_t: BiasFree::from_values(graph.normalised_adjacency(), n, n, device),
            w0: BiasFree::uniform(rng, 2 * NODE_EMBED, GRAPH_WIDTH, device),
            w1: BiasFree::uniform(rng, GRAPH_WIDTH, GRAPH_WIDTH, device),
            w2: BiasFree::uniform_non_negative(rng, GRAPH_WIDTH, 1, device),
            final_map: Dense::uniform(rng, n, GRAPH_OUT, device),
        }
    }

    /// This branch with the run's frozen inputs: `encoder`'s class head (its class outputs,
    /// without the depth channel) and `words`' vector of each node class.
    pub fn inputs_from(mut self, encoder: &Encoder, words: &WordVectors) -> Self {
        let device = self.class_embed.bias.val().device();
        let classes = ObjectClass::count();
        let w = encoder
            .head
            .weight
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 head");
        let [c_out, d_in, _, _] = encoder.head.weight.dims();
        assert!(c_out > classes, "the head holds the classes and depth");
        // Conv weight [out, in, 1, 1] → Dense weight [in, out] over the class outputs.
        let weight: Vec<f32> = (0..d_in)
            .flat_map(|i| (0..classes).map(move |o| (i, o)))
            .map(|(i, o)| w[o * d_in + i])
            .collect();
        let bias: Vec<f32> = match &encoder.head.bias {
            Some(b) => {
                b.val().into_data().try_to_vec::<f32>().expect("f32 bias")[..classes].to_vec()
            }
            None => vec![0.0; classes],
        };
        let nodes = node_classes();
        let vectors: Vec<f32> = nodes
            .iter()
            .flat_map(|&c| words.vector(c).iter().copied())
            .collect();
        // The values replace the placeholders' in place: same ids, same parameter state.
        let set = |param: Param<Tensor<2>>, values: Vec<f32>, shape: [usize; 2]| {
            param.map(|t| {
                assert_eq!(t.dims(), shape, "frozen input of another shape");
                Tensor::from_data(TensorData::new(values, shape), &device)
            })
        };
        self.class_head.weight = set(self.class_head.weight, weight, [d_in, classes]);
        self.class_head.bias = self
            .class_head
            .bias
            .map(|_| Tensor::from_data(TensorData::new(bias, [classes]), &device));
        self.node_words = set(self.node_words, vectors, [nodes.len(), words.dim()]);
        self
    }

    /// The ids of the frozen parameters (no gradient ever reaches them).
    pub fn frozen_ids(&self) -> [burn::module::ParamId; 3] {
        [
            self.class_head.weight.id,
            self.class_head.bias.id,
            self.node_words.id,
        ]
    }

    /// The image's class scores [B, classes] from the cell features [B, 49, d_v]: per class the
    /// most confident cell's logit through a sigmoid, computed with untracked weights.
    pub fn class_scores(&self, features: Tensor<3>) -> Tensor<2> {
        let [b, _, _] = features.dims();
        let logits = burn::tensor::module::linear(
            features,
            self.class_head.weight.val().inner(),
            Some(self.class_head.bias.val().inner()),
        );
        let classes = logits.dims()[2];
        sigmoid(logits.max_dim(1).reshape([b, classes]))
    }

    /// The branch's output [B, 512] (SAVN's `gcn_embed`) for the cell features [B, 49, d_v].
    ///
    /// The branch is a function of the image's class scores alone (and of θ, fixed through a
    /// rollout), and an episode often meets the same scores again: a turn undone, a blocked
    /// move, a look down and back up (in the first 50 test episodes of the shipped ours, at most
    /// 65% of the views were new to their episode, counting every move as a success). So with
    /// a tape and no adapted parameters, a row whose episode has met its scores before reuses
    /// that output ([`InputTape::episode_output`]) and only the other rows go through
    /// [`ScenePriorGraph::branch`], as one batch. The reused output's gradient adds to the
    /// records that made it, all of them the episode's: the same gradients as computing it
    /// again. Adapted parameters change within an episode, so they take the branch every step.
    pub fn embed(&self, features: Tensor<3>, path: &mut LinearPath) -> Tensor<2> {
        let scores = self.class_scores(features);
        if path.tape.is_none() || path.deltas.is_some() {
            return self.branch(scores, path);
        }
        let [b, classes] = scores.dims();
        let bits: Vec<u32> = scores
            .clone()
            .into_data()
            .iter::<f32>()
            .map(f32::to_bits)
            .collect();
        let key = |r: usize| &bits[r * classes..(r + 1) * classes];
        let tape = path.tape.as_deref().expect("a tape");
        let episodes: Vec<usize> = (0..b).map(|r| tape.row_episode(r)).collect();
        let mut rows: Vec<Option<Tensor<2>>> = (0..b)
            .map(|r| tape.episode_output(episodes[r], key(r)))
            .collect();
        // One row per episode in a step, so the new rows' keys are distinct.
        let new: Vec<usize> = (0..b).filter(|&r| rows[r].is_none()).collect();
        if !new.is_empty() {
            let index = row_index(&new, &scores.device());
            let new_episodes: Vec<usize> = new.iter().map(|&r| episodes[r]).collect();
            let out = InputTape::with_rows(&mut path.tape, &new_episodes, |tape| {
                let mut own = LinearPath {
                    tape: tape.as_deref_mut(),
                    deltas: None,
                };
                self.branch(scores.select(0, index), &mut own)
            });
            let tape = path.tape.as_deref_mut().expect("a tape");
            for (i, &r) in new.iter().enumerate() {
                let row = out.clone().narrow(0, i, 1);
                tape.keep_episode_output(episodes[r], key(r).to_vec(), row.clone());
                rows[r] = Some(row);
            }
        }
        Tensor::cat(
            rows.into_iter().map(|t| t.expect("made above")).collect(),
            0,
        )
    }

    /// The branch's output [B, 512] for the class scores [B, classes].
    ///
    /// The first graph layer is computed in factors. Its input is X = [1·cᵀ, E] per batch row:
    /// the class embedding c, the same on every node, beside the node words' embedding E, the
    /// same in every row. So A·X·W0 = r ⊗ (c·W0_c) + (A·E)·W0_w, with r = A·1 the adjacency's
    /// row sums and W0_c, W0_w the rows of W0 that meet c and E: one product row per batch row
    /// plus a node term that depends on θ alone, computed once per step without a tape and once
    /// per episode of a rollout with one ([`InputTape::episode_constant`]). The same sum as
    /// multiplying all 44 node rows of every batch row by W0 (`embed_directly` in the tests).
    fn branch(&self, scores: Tensor<2>, path: &mut LinearPath) -> Tensor<2> {
        let [b, _] = scores.dims();
        let n = self.node_words.dims()[0];
        let class = self.class_embed.forward_taped(scores, path);
        let node_terms = match path.tape.is_some() {
            true => {
                let deltas = path.deltas;
                let per_row: Vec<Tensor<3>> = (0..b)
                    .map(|row| {
                        let e = path.tape.as_deref().expect("a tape").row_episode(row);
                        InputTape::episode_constant(&mut path.tape, e, |tape| {
                            let mut own = LinearPath {
                                tape: tape.as_deref_mut(),
                                deltas,
                            };
                            self.node_terms(&mut own)
                        })
                    })
                    .collect();
                Tensor::cat(per_row, 0)
            }
            false => self.node_terms(path).repeat_dim(0, b),
        };
        let row_sums = node_terms.clone().narrow(2, 0, 1); // [B, nodes, 1]
        let words = node_terms.narrow(2, 1, GRAPH_WIDTH); // [B, nodes, 1024]
        let padded = Tensor::cat(vec![class.clone(), class.zeros_like()], 1);
        let class = self.w0.forward_taped(padded, path).unsqueeze_dim::<3>(1); // [B, 1, 1024]
        let x = relu(row_sums * class.repeat_dim(1, n) + words);
        let x = relu(self.w1.forward_taped(self.propagate(x, path), path));
        let x = relu(self.w2.forward_taped(self.propagate(x, path), path)); // [B, nodes, 1]
        self.final_map.forward_taped(x.reshape([b, n]), path)
    }

    /// The first graph layer's terms that depend on θ alone, [1, nodes, 1 + 1024]: per node the
    /// adjacency's row sum r = A·1, then the word half of the layer, (A·E)·W0_w (the words'
    /// embedding E propagated, through W0's rows that meet it: zeros stand for the class half).
    fn node_terms(&self, path: &mut LinearPath) -> Tensor<3> {
        let [n, _] = self.node_words.dims();
        let device = self.class_embed.bias.val().device();
        let words = self.node_words.val().inner().unsqueeze_dim::<3>(0);
        let words = self.propagate(self.word_embed.forward_taped(words, path), path);
        let padded = Tensor::cat(vec![words.zeros_like(), words], 2); // [1, nodes, 1024]
        let words = self.w0.forward_taped(padded, path);
        let ones = Tensor::<3>::ones([1, n, 1], &device).inner();
        let row_sums = self.propagate(ones, path);
        Tensor::cat(vec![row_sums, words], 2)
    }

    /// A·X per batch row for node features X [B, nodes, width]: the rows of Xᵀ through Aᵀ.
    fn propagate(&self, x: Tensor<3>, path: &mut LinearPath) -> Tensor<3> {
        self.adjacency_t
            .forward_taped(x.swap_dims(1, 2), path)
            .swap_dims(1, 2)
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::encoder::FEATURE_DIM;
    use crate::model::{ModelConfig, ModelKind, Policy};
    use crate::observe::OBS_SIZE;

    /// The branch's frozen inputs are the encoder's: its class scores are the encoder's class
    /// head on the same frame (the most confident cell per class, through a sigmoid), and its
    /// node words are the word table's vectors of the node classes.
    #[test]
    fn the_frozen_inputs_are_the_encoders_head_and_the_word_table() {
        let device = Device::flex();
        let encoder = Encoder::new(&device);
        let words = WordVectors::builtin();
        let config = ModelConfig::new(ModelKind::ScenePrior, FEATURE_DIM, words.dim());
        let policy = Policy::new(config, 2, &device).with_scene_prior_inputs(&encoder, &words);
        let graph = policy.scene_prior.as_ref().unwrap();
        let mut rng = Rng::new(5);
        let n = 3;
        let frames: Vec<f32> = (0..n * 3 * OBS_SIZE * OBS_SIZE)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let x =
            Tensor::<4>::from_data(TensorData::new(frames, [n, 3, OBS_SIZE, OBS_SIZE]), &device);
        let (logits, _) = encoder.predict(x.clone());
        let classes = ObjectClass::count();
        let expected = sigmoid(logits.max_dim(1).reshape([n, classes]));
        let got = graph.class_scores(encoder.features(x));
        let (a, b) = (
            expected.into_data().try_to_vec::<f32>().unwrap(),
            got.into_data().try_to_vec::<f32>().unwrap(),
        );
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "class scores differ by {worst}");
        let table = graph
            .node_words
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        for (k, class) in node_classes().into_iter().enumerate() {
            let d = words.dim();
            assert_eq!(&table[k * d..(k + 1) * d], words.vector(class), "{class:?}");
        }
        // The adjacency starts as the committed graph's normalised one.
        let a0 = graph
            .adjacency_t
            .weight
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(a0, SceneGraph::committed().unwrap().normalised_adjacency());
    }

    /// The branch as SAVN writes it: every node row of every batch row through W0.
    fn embed_directly(graph: &ScenePriorGraph, features: Tensor<3>) -> Tensor<2> {
        let mut path = LinearPath::default();
        let [b, _, _] = features.dims();
        let [n, d_w] = graph.node_words.dims();
        let class = graph
            .class_embed
            .forward(graph.class_scores(features))
            .unsqueeze_dim::<3>(1)
            .repeat_dim(1, n);
        let words = graph
            .node_words
            .val()
            .unsqueeze_dim::<3>(0)
            .expand([b, n, d_w]);
        let x = Tensor::cat(vec![class, graph.word_embed.forward(words)], 2);
        let x = relu(
            graph
                .w0
                .forward_taped(graph.propagate(x, &mut path), &mut path),
        );
        let x = relu(
            graph
                .w1
                .forward_taped(graph.propagate(x, &mut path), &mut path),
        );
        let x = relu(
            graph
                .w2
                .forward_taped(graph.propagate(x, &mut path), &mut path),
        );
        graph.final_map.forward(x.reshape([b, n]))
    }

    /// The first graph layer in factors (row sums times the class row, plus the node term)
    /// gives what multiplying every node row by W0 gives, with an adjacency whose rows sum
    /// differently (as training leaves it).
    #[test]
    fn the_factored_first_layer_equals_every_node_through_w0() {
        let device = Device::flex();
        let words = WordVectors::builtin();
        let config = ModelConfig::new(ModelKind::ScenePrior, FEATURE_DIM, words.dim());
        let mut policy = Policy::new(config, 3, &device);
        let mut rng = Rng::new(9);
        let graph = policy.scene_prior.take().unwrap();
        let n = graph.node_words.dims()[0];
        let a: Vec<f32> = (0..n * n).map(|_| rng.range(0.0, 0.2)).collect();
        let graph = ScenePriorGraph {
            adjacency_t: BiasFree::from_values(a, n, n, &device),
            ..graph
        };
        let b = 3;
        let cells: Vec<f32> = (0..b * 49 * FEATURE_DIM)
            .map(|_| rng.range(-1.0, 1.0))
            .collect();
        let features =
            Tensor::<3>::from_data(TensorData::new(cells, [b, 49, FEATURE_DIM]), &device);
        let factored = graph.embed(features.clone(), &mut LinearPath::default());
        let direct = embed_directly(&graph, features);
        let (x, y) = (
            factored.into_data().try_to_vec::<f32>().unwrap(),
            direct.into_data().try_to_vec::<f32>().unwrap(),
        );
        let scale = y.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(scale > 1e-3, "the branch's output is not all zero");
        let worst = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f32::max);
        assert!(worst <= 1e-5 * scale, "differs by {worst} (scale {scale})");
    }
}
