//! int8 weight storage for the page: a quarter of the f32 bytes to download. Each large matrix
//! is stored as int8 with one f32 scale per output column (symmetric, scale = max |w| / 127),
//! and every loader — native `eval` and the page alike — turns it back into the same f32
//! weights, w = q · scale, one IEEE multiply per weight. So the page still equals `eval` exactly
//! on the quantised policy; the quantised policy is a different policy from the f32 one, and its
//! own test figures say what storage costs.

use burn_pack::{Bytes, DType, Reader, Tensor, Writer};
use serde::{Deserialize, Serialize};

/// How a weights file stores its tensors (the manifest's `quantisation`; absent: all f32).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantisation {
    /// Matrices of at least [`INT8_MIN_ELEMENTS`] weights as int8 with an f32 scale per output
    /// column; everything else f32.
    Int8PerColumn,
}

impl Quantisation {
    /// What a policy stored so is called beside its f32 original (`ours-adaptive-int8`).
    pub fn name_suffix(self) -> &'static str {
        match self {
            Quantisation::Int8PerColumn => "-int8",
        }
    }

    /// The model a policy's name names, whatever its storage (`ours-adaptive-int8` and
    /// `ours-adaptive` both name `ours-adaptive`).
    pub fn model_name(policy_name: &str) -> &str {
        policy_name
            .strip_suffix(Quantisation::Int8PerColumn.name_suffix())
            .unwrap_or(policy_name)
    }
}

/// Matrices smaller than this stay f32: the actor, critic, attention and word maps are a few
/// hundred kB together, while W_ih and W_hh are 99% of a policy's bytes.
pub const INT8_MIN_ELEMENTS: usize = 65_536;

/// The name of the f32 tensor that holds a quantised matrix's column scales.
fn scale_name(name: &str) -> String {
    format!("{name}.int8_scale")
}

fn pack_error(e: impl std::fmt::Display) -> String {
    format!("weights are not a readable burnpack: {e}")
}

fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn f32_bytes(values: &[f32]) -> Bytes {
    Bytes::from_bytes_vec(values.iter().flat_map(|v| v.to_le_bytes()).collect())
}

/// Symmetric per-column int8 of a row-major [rows, cols] matrix: (q, scales), with
/// w ≈ q[r, c] · scales[c]. A column of zeros gets scale 0.
pub fn quantise_columns(w: &[f32], cols: usize) -> (Vec<i8>, Vec<f32>) {
    let mut scales = vec![0.0f32; cols];
    for row in w.chunks_exact(cols) {
        for (s, v) in scales.iter_mut().zip(row) {
            *s = s.max(v.abs());
        }
    }
    for s in &mut scales {
        *s /= 127.0;
    }
    let q = w
        .chunks_exact(cols)
        .flat_map(|row| {
            row.iter().zip(&scales).map(|(v, s)| {
                if *s == 0.0 {
                    0
                } else {
                    (v / s).round().clamp(-127.0, 127.0) as i8
                }
            })
        })
        .collect();
    (q, scales)
}

/// The f32 weights an int8 matrix stands for: q · scale, column by column.
pub fn dequantise_columns(q: &[i8], scales: &[f32]) -> Vec<f32> {
    q.chunks_exact(scales.len())
        .flat_map(|row| row.iter().zip(scales).map(|(q, s)| *q as f32 * s))
        .collect()
}

/// f32 burnpack bytes → the same pack with every large matrix stored as int8.
pub fn quantise_int8(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(pack_error)?;
    let metadata = reader.metadata().clone();
    let mut out = Vec::new();
    for t in reader.into_tensors().map_err(pack_error)? {
        let dims = t.shape.as_slice().to_vec();
        if t.dtype != DType::F32 {
            return Err(format!(
                "tensor '{}' is {:?}; only f32 weights are quantised",
                t.name, t.dtype
            ));
        }
        let (name, dtype, shape, param_id, data) = t.into_parts().map_err(pack_error)?;
        if dims.len() != 2 || dims[0] * dims[1] < INT8_MIN_ELEMENTS {
            out.push(Tensor::new(name, dtype, shape, param_id, data));
            continue;
        }
        let (q, scales) = quantise_columns(&f32s(&data), dims[1]);
        out.push(Tensor::new(
            scale_name(&name),
            DType::F32,
            vec![dims[1]],
            None,
            f32_bytes(&scales),
        ));
        let q_bytes = Bytes::from_bytes_vec(q.iter().map(|v| *v as u8).collect());
        out.push(Tensor::new(name, DType::I8, shape, param_id, q_bytes));
    }
    write(out, &metadata)
}

/// int8 burnpack bytes (from [`quantise_int8`]) → the f32 pack they stand for. The bytes are
/// untrusted: every int8 tensor must be a matrix with its scales beside it, each scale a
/// finite f32, or the load is refused with the reason.
pub fn dequantise_int8(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(pack_error)?;
    let metadata = reader.metadata().clone();
    let tensors = reader.into_tensors().map_err(pack_error)?;
    let scales: std::collections::HashMap<String, Vec<f32>> = tensors
        .iter()
        .filter(|t| t.name.ends_with(".int8_scale") && t.dtype == DType::F32)
        .map(|t| Ok((t.name.clone(), f32s(&t.to_bytes().map_err(pack_error)?))))
        .collect::<Result<_, String>>()?;
    if !tensors.iter().any(|t| t.dtype == DType::I8) {
        return Err(pack_error(
            "the manifest says int8, but no tensor in the file is int8",
        ));
    }
    let mut out = Vec::new();
    for t in tensors {
        if scales.contains_key(&t.name) {
            continue;
        }
        let dims = t.shape.as_slice().to_vec();
        let (name, dtype, shape, param_id, data) = t.into_parts().map_err(pack_error)?;
        if dtype != DType::I8 {
            out.push(Tensor::new(name, dtype, shape, param_id, data));
            continue;
        }
        let s = scales
            .get(&scale_name(&name))
            .ok_or_else(|| pack_error(format!("int8 tensor '{name}' has no scales beside it")))?;
        if dims.len() != 2 || dims[1] != s.len() || data.len() != dims[0] * dims[1] {
            return Err(pack_error(format!(
                "int8 tensor '{name}' of shape {dims:?} does not fit its {} scales",
                s.len()
            )));
        }
        if let Some(bad) = s.iter().find(|v| !v.is_finite()) {
            return Err(pack_error(format!("int8 tensor '{name}' has scale {bad}")));
        }
        let q: Vec<i8> = data.iter().map(|b| *b as i8).collect();
        let w = dequantise_columns(&q, s);
        out.push(Tensor::new(
            name,
            DType::F32,
            shape,
            param_id,
            f32_bytes(&w),
        ));
    }
    write(out, &metadata)
}

fn write(
    tensors: Vec<Tensor>,
    metadata: &std::collections::BTreeMap<String, String>,
) -> Result<Vec<u8>, String> {
    let mut writer = Writer::new(tensors);
    for (k, v) in metadata {
        writer = writer.with_metadata(k, v);
    }
    Ok(writer.into_bytes().map_err(pack_error)?.to_vec())
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    fn pack(tensors: Vec<(&str, Vec<usize>, Vec<f32>)>) -> Vec<u8> {
        let t = tensors
            .into_iter()
            .map(|(n, shape, v)| Tensor::new(n.into(), DType::F32, shape, Some(7), f32_bytes(&v)))
            .collect();
        write(t, &Default::default()).unwrap()
    }

    fn tensors(bytes: &[u8]) -> Vec<(String, DType, Vec<usize>, Vec<u8>)> {
        Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
            .unwrap()
            .into_tensors()
            .unwrap()
            .into_iter()
            .map(|t| {
                let dims = t.shape.as_slice().to_vec();
                let (n, d, _, _, b) = t.into_parts().unwrap();
                (n, d, dims, b.to_vec())
            })
            .collect()
    }

    #[test]
    fn a_policy_name_names_its_model_whatever_the_storage() {
        assert_eq!(
            Quantisation::model_name("ours-adaptive-int8"),
            "ours-adaptive"
        );
        assert_eq!(Quantisation::model_name("ours-adaptive"), "ours-adaptive");
        assert_eq!(Quantisation::model_name("int8"), "int8");
    }

    #[test]
    fn each_weight_is_within_half_a_step_of_its_column_scale() {
        let (rows, cols) = (300, 7);
        let mut rng = crate::rng::Rng::new(3);
        let w: Vec<f32> = (0..rows * cols)
            .map(|i| rng.range(-1.0, 1.0) * (1 + i % cols) as f32)
            .collect();
        let (q, s) = quantise_columns(&w, cols);
        for c in 0..cols {
            let max = (0..rows).map(|r| w[r * cols + c].abs()).fold(0.0, f32::max);
            assert_eq!(s[c], max / 127.0);
        }
        let back = dequantise_columns(&q, &s);
        for (i, (a, b)) in w.iter().zip(&back).enumerate() {
            assert!(
                (a - b).abs() <= 0.5 * s[i % cols] * 1.0001,
                "{i}: {a} vs {b}"
            );
        }
        // The extremes are represented exactly as ±127 steps.
        assert!(q.iter().any(|v| *v == 127 || *v == -127));
    }

    #[test]
    fn large_matrices_become_int8_and_load_back_as_their_dequantised_values() {
        let big: Vec<f32> = (0..512 * 128)
            .map(|i| ((i % 97) as f32 - 48.0) / 7.0)
            .collect();
        let small: Vec<f32> = (0..12).map(|i| i as f32 * 0.1).collect();
        let bias: Vec<f32> = vec![0.5; 128];
        let f32_pack = pack(vec![
            ("lstm.w_ih", vec![512, 128], big.clone()),
            ("actor.weight", vec![2, 6], small.clone()),
            ("lstm.bias", vec![128], bias.clone()),
        ]);
        let q = quantise_int8(&f32_pack).unwrap();
        assert!(
            q.len() < f32_pack.len() / 3,
            "{} vs {}",
            q.len(),
            f32_pack.len()
        );
        let stored = tensors(&q);
        let dtype = |n: &str| stored.iter().find(|t| t.0 == n).unwrap().1;
        assert_eq!(dtype("lstm.w_ih"), DType::I8);
        assert_eq!(dtype("lstm.w_ih.int8_scale"), DType::F32);
        assert_eq!(dtype("actor.weight"), DType::F32);
        let back = tensors(&dequantise_int8(&q).unwrap());
        assert_eq!(back.len(), 3, "the scales are gone after loading");
        let values = |n: &str| f32s(&back.iter().find(|t| t.0 == n).unwrap().3);
        let (qw, s) = quantise_columns(&big, 128);
        assert_eq!(values("lstm.w_ih"), dequantise_columns(&qw, &s));
        assert_eq!(
            values("actor.weight"),
            small,
            "small tensors stay as they were"
        );
        assert_eq!(values("lstm.bias"), bias);
        assert!(back.iter().all(|t| t.1 == DType::F32));
    }

    #[test]
    fn bad_int8_packs_are_refused_with_the_reason() {
        let f32_pack = pack(vec![("w", vec![512, 128], vec![1.0; 512 * 128])]);
        let err = dequantise_int8(&f32_pack).unwrap_err();
        assert!(err.contains("no tensor in the file is int8"), "{err}");
        // int8 data without its scales.
        let lone = write(
            vec![Tensor::new(
                "w".into(),
                DType::I8,
                vec![2, 2],
                None,
                Bytes::from_bytes_vec(vec![1, 2, 3, 4]),
            )],
            &Default::default(),
        )
        .unwrap();
        let err = dequantise_int8(&lone).unwrap_err();
        assert!(err.contains("has no scales"), "{err}");
        // Scales that do not fit the matrix, and a scale that is not a number.
        for (scales, reason) in [
            (vec![1.0f32; 3], "does not fit"),
            (vec![1.0, f32::NAN], "scale NaN"),
        ] {
            let t = vec![
                Tensor::new(
                    "w".into(),
                    DType::I8,
                    vec![2, 2],
                    None,
                    Bytes::from_bytes_vec(vec![1, 2, 3, 4]),
                ),
                Tensor::new(
                    "w.int8_scale".into(),
                    DType::F32,
                    vec![scales.len()],
                    None,
                    f32_bytes(&scales),
                ),
            ];
            let err = dequantise_int8(&write(t, &Default::default()).unwrap()).unwrap_err();
            assert!(err.contains(reason), "expected '{reason}' in: {err}");
        }
        assert!(dequantise_int8(b"not a pack").is_err());
        assert!(quantise_int8(b"not a pack").is_err());
    }
}
