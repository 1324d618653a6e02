//! Du et al. 2020's object relation graph (ORG), the detector setting's agent (docs/TRAINING.md,
//! "The detector setting"): per step, a relation matrix predicted from the detections' boxes,
//! confidences and target indicator; the detections' appearance propagated through it once; and
//! each class row mapped to a 7 × 7 map, which joins the image's cells. Each step is one
//! function named for it, as eqs. 2–9 are.

use super::layers::Dense;
use super::{LinearPath, CELLS};
use crate::rng::Rng;
use burn::prelude::*;
use burn::tensor::activation::relu;

/// A detection row's values besides its appearance: box x1, y1, x2, y2 (fractions of the view),
/// confidence, and the target indicator.
pub const DETECTION_INFO: usize = 6;
/// Width of the node MLP's hidden layer (Du et al.: 128).
pub const NODE_HIDDEN: usize = 128;
/// Linear layers C → C after the first relation layer (Du et al.: four).
pub const RELATION_LAYERS: usize = 4;
/// Width of ORG's action embedding, repeated over the cells (Du et al.: 10).
pub const ORG_ACTION: usize = 10;

/// The graph's parameters, for `classes` detector classes with `appearance`-wide features.
#[derive(Module, Debug)]
pub struct OrgGraph {
    /// Linear(6 → C): each class's info to its row of the relation matrix.
    pub relation_in: Dense,
    /// Linear(C → C) × 4, along the transposed matrix's last axis.
    pub relation: Vec<Dense>,
    /// Linear(appearance + 6 → 128) and Linear(128 → 49): each node to its 7 × 7 map.
    pub node_hidden: Dense,
    pub node_map: Dense,
}

impl OrgGraph {
    /// SAVN's (and Du et al.'s) initialisation: uniform ±√(6/(fan_in+fan_out)), zero biases.
    pub fn new(rng: &mut Rng, classes: usize, appearance: usize, device: &Device) -> OrgGraph {
        OrgGraph {
            relation_in: Dense::uniform(rng, DETECTION_INFO, classes, device),
            relation: (0..RELATION_LAYERS)
                .map(|_| Dense::uniform(rng, classes, classes, device))
                .collect(),
            node_hidden: Dense::uniform(rng, appearance + DETECTION_INFO, NODE_HIDDEN, device),
            node_map: Dense::uniform(rng, NODE_HIDDEN, CELLS, device),
        }
    }

    /// The classes' maps [B, 49, C] (cells first, as the join wants them) from the detections'
    /// `appearance` [B, C, d] and `info` [B, C, 6]: steps 1–3 of ORG.
    pub fn class_maps(
        &self,
        appearance: Tensor<3>,
        info: Tensor<3>,
        path: &mut LinearPath,
    ) -> Tensor<3> {
        let relation = org_relation_matrix(info.clone(), &self.relation_in, &self.relation, path);
        let propagated = org_propagate(appearance, relation);
        org_class_maps(propagated, info, &self.node_hidden, &self.node_map, path)
    }
}

/// ORG's own layers beside the graph (Du et al.'s `GraphModel`): the image's 1 × 1 conv
/// (d_v → 64), the previous action's embedding (6 → 10) and the join's 1 × 1 conv
/// (64 + C + 10 → 64), whose 49 × 64 output is the LSTM's input.
#[derive(Module, Debug)]
pub struct OrgJoin {
    pub image: Dense,
    pub action: Dense,
    pub join: Dense,
}

impl OrgJoin {
    /// SAVN's initialisation, for `classes` detector classes over `feature_dim`-wide cells.
    pub fn new(rng: &mut Rng, feature_dim: usize, classes: usize, device: &Device) -> OrgJoin {
        OrgJoin {
            image: Dense::uniform(rng, feature_dim, super::EMBED, device),
            action: Dense::uniform(rng, crate::rules::Action::COUNT, ORG_ACTION, device),
            join: Dense::uniform(
                rng,
                super::EMBED + classes + ORG_ACTION,
                super::EMBED,
                device,
            ),
        }
    }
}

/// ORG step 1, the relation matrix M [B, C, C] (Du et al., `GraphModel.forward`): M =
/// ReLU(Linear(6 → C)(info)), transposed, then four ReLU(Linear(C → C)) along the last axis.
/// Predicted per step from the detections, not a free parameter; not normalised; M ≥ 0.
pub fn org_relation_matrix(
    info: Tensor<3>,
    first: &Dense,
    rest: &[Dense],
    path: &mut LinearPath,
) -> Tensor<3> {
    let mut m = relu(first.forward_taped(info, path)).swap_dims(1, 2);
    for layer in rest {
        m = relu(layer.forward_taped(m, path));
    }
    m
}

/// ORG step 2, one propagation of the appearance through the relations: Mᵀ · appearance
/// [B, C, d] (their `mm(appear.t(), M).t()`).
pub fn org_propagate(appearance: Tensor<3>, relation: Tensor<3>) -> Tensor<3> {
    relation.swap_dims(1, 2).matmul(appearance)
}

/// ORG step 3, each node [propagated appearance, info] to a 7 × 7 map: Linear(d + 6 → 128),
/// ReLU, Linear(128 → 49), ReLU; returned cells first, [B, 49, C].
pub fn org_class_maps(
    propagated: Tensor<3>,
    info: Tensor<3>,
    hidden: &Dense,
    map: &Dense,
    path: &mut LinearPath,
) -> Tensor<3> {
    let nodes = Tensor::cat(vec![propagated, info], 2);
    let h = relu(hidden.forward_taped(nodes, path));
    relu(map.forward_taped(h, path)).swap_dims(1, 2)
}

/// ORG step 4, the per-cell join of the image's cells [B, 49, 64], the class maps [B, 49, C]
/// and the action embedding [B, a] (repeated over the cells): [B, 49, 64 + C + a].
pub fn org_joint_cells(image: Tensor<3>, maps: Tensor<3>, action: Tensor<2>) -> Tensor<3> {
    let action = action.unsqueeze_dim::<3>(1).repeat_dim(1, CELLS);
    Tensor::cat(vec![image, maps, action], 2)
}

/// Ours on ORG's per-cell input [v_ij ; o_ij] (docs/TRAINING.md, "Ours on ORG"): the encoder's
/// cells [B, 49, d_v] beside the class maps' values at each cell [B, 49, C], so that eq. 2's
/// s = W_v · [v ; o] carries detection channels the attention can select.
pub fn detection_cells(cells: Tensor<3>, maps: Tensor<3>) -> Tensor<3> {
    Tensor::cat(vec![cells, maps], 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    fn device() -> Device {
        Device::flex()
    }

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap()
    }

    fn tensor3(v: Vec<f32>, shape: [usize; 3], d: &Device) -> Tensor<3> {
        Tensor::from_data(TensorData::new(v, shape), d)
    }

    fn random3(shape: [usize; 3], rng: &mut Rng, d: &Device) -> Tensor<3> {
        let n = shape.iter().product();
        tensor3((0..n).map(|_| rng.range(-1.0, 1.0)).collect(), shape, d)
    }

    /// Step 2 by hand: with M = [[1, 2], [0, 3]] (M[i][j]), node j's propagated appearance is
    /// Σ_i M[i][j] · a_i: node 0 gets a_0, node 1 gets 2·a_0 + 3·a_1.
    #[test]
    fn propagation_is_m_transposed_times_appearance() {
        let d = device();
        let m = tensor3(vec![1.0, 2.0, 0.0, 3.0], [1, 2, 2], &d);
        let a = tensor3(vec![1.0, 10.0, 100.0, 1000.0], [1, 2, 2], &d);
        assert_eq!(
            values(org_propagate(a, m)),
            vec![1.0, 10.0, 2.0 + 300.0, 20.0 + 3000.0]
        );
    }

    /// The relation matrix is C × C and non-negative; the maps come out cells first and
    /// non-negative; the joint cells stack 64 + C + a channels with the action repeated.
    #[test]
    fn shapes_signs_and_the_join() {
        let d = device();
        let mut rng = Rng::new(3);
        let (b, c, dim) = (2, 5, 7);
        let graph = OrgGraph::new(&mut rng, c, dim, &d);
        let info = random3([b, c, DETECTION_INFO], &mut rng, &d);
        let mut path = LinearPath::default();
        let m = org_relation_matrix(info.clone(), &graph.relation_in, &graph.relation, &mut path);
        assert_eq!(m.dims(), [b, c, c]);
        assert!(values(m).iter().all(|&v| v >= 0.0));
        let maps = graph.class_maps(random3([b, c, dim], &mut rng, &d), info, &mut path);
        assert_eq!(maps.dims(), [b, CELLS, c]);
        assert!(values(maps.clone()).iter().all(|&v| v >= 0.0));
        let action = Tensor::<2>::from_data(
            TensorData::new((0..b * 3).map(|v| v as f32).collect::<Vec<f32>>(), [b, 3]),
            &d,
        );
        let joint = org_joint_cells(random3([b, CELLS, 64], &mut rng, &d), maps, action);
        assert_eq!(joint.dims(), [b, CELLS, 64 + c + 3]);
        let v = values(joint);
        let width = 64 + c + 3;
        for cell in [0, 17, CELLS - 1] {
            // Row 1's action (3, 4, 5) at every cell.
            let at = (CELLS + cell) * width + 64 + c;
            assert_eq!(&v[at..at + 3], &[3.0, 4.0, 5.0]);
        }
    }

    /// The target reaches the maps through the indicator alone: moving it to another class's
    /// row changes the maps, with the same detections.
    #[test]
    fn the_indicator_steers_the_maps() {
        let d = device();
        let mut rng = Rng::new(5);
        let (c, dim) = (4, 6);
        let graph = OrgGraph::new(&mut rng, c, dim, &d);
        let appearance = random3([1, c, dim], &mut rng, &d);
        let info_for = |target: usize| {
            let mut v = Vec::new();
            for class in 0..c {
                let k = class as f32 / c as f32;
                v.extend([0.1 + k * 0.2, 0.2, 0.5 + k * 0.1, 0.6, 0.9]);
                v.push(if class == target { 1.0 } else { 0.0 });
            }
            tensor3(v, [1, c, DETECTION_INFO], &d)
        };
        let mut path = LinearPath::default();
        let a = values(graph.class_maps(appearance.clone(), info_for(0), &mut path));
        let b = values(graph.class_maps(appearance, info_for(2), &mut path));
        let moved: f32 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
        assert!(moved > 1e-4, "the maps ignore the target ({moved})");
    }
}
