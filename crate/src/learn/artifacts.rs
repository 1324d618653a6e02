//! Weights on disk and in the page: burnpack bytes plus a JSON manifest that says what they are
//! (model kind and config, word-vector table, generator version, training episodes, best
//! validation Success, SHA-256). Loading refuses anything that does not match, naming why.

use crate::encoder::Encoder;
use crate::generate::GENERATOR_VERSION;
use crate::model::{ModelConfig, ModelKind, Policy};
use crate::quantise::{dequantise_int8, Quantisation};
use burn::prelude::*;
use burn::store::ModuleRecord;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub const FORMAT: &str = "spatial-nav-weights";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArtifactKind {
    Encoder,
    Policy,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
    pub kind: ArtifactKind,
    /// The policy's config (absent for the encoder).
    pub model: Option<ModelConfig>,
    /// Id of the word-vector table the policy was trained with.
    pub word_vectors: Option<String>,
    pub generator_version: u32,
    pub parameters: usize,
    pub training_episodes: u64,
    pub best_val_success: Option<f64>,
    /// Encoder validation figures (target-visibility ROC AUC %, cell depth MAE m) for the encoder
    /// artifact.
    pub encoder_val: Option<(f64, f64)>,
    /// SHA-256 of the burnpack bytes this manifest describes.
    pub sha256: String,
    /// SHA-256 of the encoder the policy reads (policy artifacts).
    pub encoder_sha256: Option<String>,
    /// The encoder has the per-cell visibility head (encoders pretrained before it do not).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub encoder_visibility_head: bool,
    /// How the bytes store the weights (absent: all f32; [`Quantisation`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantisation: Option<Quantisation>,
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

impl Manifest {
    pub fn new(kind: ArtifactKind, bytes: &[u8], parameters: usize) -> Manifest {
        Manifest {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            kind,
            model: None,
            word_vectors: None,
            generator_version: GENERATOR_VERSION,
            parameters,
            training_episodes: 0,
            best_val_success: None,
            encoder_val: None,
            sha256: sha256_hex(bytes),
            encoder_sha256: None,
            encoder_visibility_head: false,
            quantisation: None,
        }
    }

    pub fn from_json(text: &str) -> Result<Manifest, String> {
        let m: Manifest =
            serde_json::from_str(text).map_err(|e| format!("malformed weights manifest: {e}"))?;
        if m.format != FORMAT {
            return Err(format!(
                "not a weights manifest: format is '{}', expected '{FORMAT}'",
                m.format
            ));
        }
        if m.format_version != FORMAT_VERSION {
            return Err(format!(
                "weights format version {} is not supported (expected {FORMAT_VERSION})",
                m.format_version
            ));
        }
        if m.generator_version != GENERATOR_VERSION {
            return Err(format!("weights were trained on scene generator version {}, this build has version {GENERATOR_VERSION}", m.generator_version));
        }
        Ok(m)
    }

    /// The name a policy goes by: its model's (`ours-adaptive`), with the storage's suffix when
    /// quantised (`ours-adaptive-int8`), so both can be listed side by side.
    pub fn policy_name(&self) -> Option<String> {
        let suffix = self.quantisation.map(|q| q.name_suffix()).unwrap_or("");
        Some(format!("{}{suffix}", self.model.as_ref()?.name()))
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("manifest serialises") + "\n"
    }

    /// Checks the bytes are the ones the manifest describes (catches corrupt or truncated files).
    pub fn check_bytes(&self, bytes: &[u8]) -> Result<(), String> {
        let got = sha256_hex(bytes);
        if got != self.sha256 {
            return Err(format!("weights file is corrupt or truncated: SHA-256 {got} does not match the manifest's {} ({} bytes)", self.sha256, bytes.len()));
        }
        Ok(())
    }
}

pub fn module_bytes<M: Module>(m: M) -> Vec<u8> {
    m.into_record()
        .into_bytes()
        .expect("burnpack in memory")
        .to_vec()
}

/// Parses burnpack bytes into a record. The bytes are untrusted: burn's reader checks every
/// size against the buffer before it takes anything, and every tensor must be f32, the dtype
/// of all of spatial-nav's parameters (burn would load another float dtype as it is, and panic
/// on an integer one).
pub fn read_record(bytes: &[u8]) -> Result<ModuleRecord, String> {
    let unreadable = |e: String| format!("weights are not a readable burnpack: {e}");
    let tensors =
        burn_pack::Reader::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.to_vec()))
            .and_then(|r| r.into_tensors())
            .map_err(|e| unreadable(e.to_string()))?;
    if let Some(t) = tensors.iter().find(|t| t.dtype != burn_pack::DType::F32) {
        return Err(unreadable(format!(
            "tensor '{}' is {:?}, where every weight is f32",
            t.name, t.dtype
        )));
    }
    drop(tensors);
    ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| unreadable(e.to_string()))
}

/// Loads a policy, checking manifest, checksum, expected kind and word-vector table.
pub fn load_policy(
    manifest: &Manifest,
    bytes: &[u8],
    expect_kind: Option<ModelKind>,
    words_id: &str,
    device: &Device,
) -> Result<Policy, String> {
    if manifest.kind != ArtifactKind::Policy {
        return Err(format!(
            "expected policy weights, got {:?} weights",
            manifest.kind
        ));
    }
    let config = manifest
        .model
        .clone()
        .ok_or("policy manifest lacks its model config")?;
    if let Some(k) = expect_kind {
        if k != config.kind {
            return Err(format!(
                "weights are for model '{}', not '{}'",
                config.kind.name(),
                k.name()
            ));
        }
    }
    if manifest.word_vectors.as_deref() != Some(words_id) {
        return Err(format!(
            "weights were trained with word vectors '{}', but '{words_id}' are loaded",
            manifest.word_vectors.as_deref().unwrap_or("?")
        ));
    }
    config
        .validate()
        .map_err(|e| format!("policy manifest: {e}"))?;
    manifest.check_bytes(bytes)?;
    let record = match manifest.quantisation {
        None => read_record(bytes)?,
        Some(Quantisation::Int8PerColumn) => read_record(&dequantise_int8(bytes)?)?,
    };
    Policy::new(config, 0, device)
        .try_load_record(record)
        .map_err(|e| {
            format!(
                "weights do not fit the '{}' model: {e}",
                manifest
                    .model
                    .as_ref()
                    .map(|c| c.kind.name())
                    .unwrap_or("?")
            )
        })
}

/// A policy's weights stored as int8 ([`Quantisation::Int8PerColumn`]): the new bytes and their
/// manifest, which is the original's with the storage and the checksum changed.
pub fn quantise_policy(manifest: &Manifest, bytes: &[u8]) -> Result<(Manifest, Vec<u8>), String> {
    if manifest.kind != ArtifactKind::Policy {
        return Err(format!(
            "expected policy weights, got {:?} weights",
            manifest.kind
        ));
    }
    if manifest.quantisation.is_some() {
        return Err("these weights are already quantised".into());
    }
    manifest.check_bytes(bytes)?;
    let q = crate::quantise::quantise_int8(bytes)?;
    let mut m = manifest.clone();
    m.quantisation = Some(Quantisation::Int8PerColumn);
    m.sha256 = sha256_hex(&q);
    Ok((m, q))
}

pub fn load_encoder(manifest: &Manifest, bytes: &[u8], device: &Device) -> Result<Encoder, String> {
    if manifest.kind != ArtifactKind::Encoder {
        return Err(format!(
            "expected encoder weights, got {:?} weights",
            manifest.kind
        ));
    }
    manifest.check_bytes(bytes)?;
    Encoder::with_visibility_head(manifest.encoder_visibility_head, device)
        .try_load_record(read_record(bytes)?)
        .map_err(|e| format!("weights do not fit the encoder: {e}"))
}

/// Writes a file atomically: a temporary file beside it, then a rename.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}

/// The list of policies a weights folder offers the page (`index.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightsIndex {
    pub policies: Vec<String>,
}

/// File name of a weights folder's [`WeightsIndex`].
pub const WEIGHTS_INDEX: &str = "index.json";

/// Adds `name` to `dir/index.json` (created when missing), so the page offers the policy just
/// exported there. An unreadable index is an error, not overwritten.
#[cfg(not(target_arch = "wasm32"))]
pub fn add_to_weights_index(dir: &std::path::Path, name: &str) -> Result<(), String> {
    let path = dir.join(WEIGHTS_INDEX);
    let mut index = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str::<WeightsIndex>(&text).map_err(|e| {
            format!(
                "{}: {e} (expected {{\"policies\": [\"ours\", ...]}})",
                path.display()
            )
        })?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => WeightsIndex::default(),
        Err(e) => return Err(format!("cannot read {}: {e}", path.display())),
    };
    if index.policies.iter().any(|p| p == name) {
        return Ok(());
    }
    index.policies.push(name.to_string());
    let text = serde_json::to_string(&index).expect("an index serialises") + "\n";
    write_atomic(&path, text.as_bytes())
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod weights_index_tests {
    use super::*;

    #[test]
    fn exported_policies_are_listed_once_and_bad_indexes_are_kept() {
        let dir = std::env::temp_dir().join(format!("spatial-nav-index-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        add_to_weights_index(&dir, "ours").unwrap();
        add_to_weights_index(&dir, "baseline").unwrap();
        add_to_weights_index(&dir, "ours").unwrap();
        let text = std::fs::read_to_string(dir.join(WEIGHTS_INDEX)).unwrap();
        let index: WeightsIndex = serde_json::from_str(&text).unwrap();
        assert_eq!(index.policies, ["ours", "baseline"]);
        std::fs::write(dir.join(WEIGHTS_INDEX), "{\"agents\": []}").unwrap();
        let err = add_to_weights_index(&dir, "mha").unwrap_err();
        assert!(err.contains("index.json"), "{err}");
        let kept = std::fs::read_to_string(dir.join(WEIGHTS_INDEX)).unwrap();
        assert_eq!(kept, "{\"agents\": []}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod adaptive_manifest_tests {
    use super::*;
    use crate::model::{Adaptation, Detector, LearnedLoss};
    use burn::module::Param;

    const WORDS: &str = "test-words";

    fn manifest_of(config: &ModelConfig, bytes: &[u8]) -> Manifest {
        let mut m = Manifest::new(ArtifactKind::Policy, bytes, 0);
        m.model = Some(config.clone());
        m.word_vectors = Some(WORDS.into());
        m
    }

    fn adaptive_config() -> ModelConfig {
        let mut config = ModelConfig::new(ModelKind::Ours, 8, 5);
        config.adaptation = Some(Adaptation::for_kind(ModelKind::Ours));
        config
    }

    #[test]
    fn an_adaptive_policy_round_trips_with_its_learned_loss() {
        let device = Device::flex();
        let config = adaptive_config();
        let policy = Policy::new(config.clone(), 9, &device);
        let phi_values = |p: &Policy| {
            p.learned_loss
                .as_ref()
                .unwrap()
                .conv1_weight
                .val()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap()
        };
        let want = phi_values(&policy);
        let bytes = module_bytes(policy);
        let manifest = Manifest::from_json(&manifest_of(&config, &bytes).to_json()).unwrap();
        assert_eq!(
            manifest.model.as_ref().unwrap().adaptation,
            config.adaptation
        );
        let loaded = load_policy(&manifest, &bytes, None, WORDS, &device).unwrap();
        assert_eq!(phi_values(&loaded), want);
        assert_eq!(
            loaded.adaptation().unwrap().0,
            Adaptation::for_kind(ModelKind::Ours)
        );
    }

    #[test]
    fn an_int8_policy_loads_as_its_dequantised_weights_under_its_own_name() {
        use crate::quantise::{dequantise_columns, quantise_columns};
        let device = Device::flex();
        let config = adaptive_config();
        let policy = Policy::new(config.clone(), 9, &device);
        let values = |t: Tensor<2>| t.into_data().try_to_vec::<f32>().unwrap();
        let w_ih = values(policy.lstm.w_ih.val());
        let w_hh = values(policy.lstm.w_hh.val());
        let actor = values(policy.actor.weight.val());
        let bytes = module_bytes(policy);
        let manifest = manifest_of(&config, &bytes);
        let (qm, qb) = quantise_policy(&manifest, &bytes).unwrap();
        assert!(
            qb.len() * 3 < bytes.len(),
            "{} vs {}",
            qb.len(),
            bytes.len()
        );
        let qm = Manifest::from_json(&qm.to_json()).unwrap();
        assert_eq!(qm.policy_name().unwrap(), "ours-adaptive-int8");
        assert_eq!(manifest.policy_name().unwrap(), "ours-adaptive");
        let loaded = load_policy(&qm, &qb, None, WORDS, &device).unwrap();
        let expect = |w: &[f32]| {
            let (q, s) = quantise_columns(w, 4 * crate::model::HIDDEN);
            dequantise_columns(&q, &s)
        };
        assert_eq!(values(loaded.lstm.w_ih.val()), expect(&w_ih));
        assert_eq!(values(loaded.lstm.w_hh.val()), expect(&w_hh));
        assert_ne!(
            values(loaded.lstm.w_ih.val()),
            w_ih,
            "W_ih is stored as int8"
        );
        assert_eq!(
            values(loaded.actor.weight.val()),
            actor,
            "small maps stay f32"
        );
        // The int8 bytes under the f32 manifest (checksum aside) are refused, not misread.
        let mut as_f32 = qm.clone();
        as_f32.quantisation = None;
        let err = load_policy(&as_f32, &qb, None, WORDS, &device).unwrap_err();
        assert!(err.contains("I8") && err.contains("f32"), "{err}");
        let err = quantise_policy(&qm, &qb).unwrap_err();
        assert!(err.contains("already quantised"), "{err}");
    }

    #[test]
    fn bad_adaptation_settings_and_learned_losses_are_refused_with_a_message() {
        let device = Device::flex();
        let config = adaptive_config();
        let bytes = module_bytes(Policy::new(config.clone(), 9, &device));
        for (field, value, says) in [
            ("alpha", serde_json::json!(-1.0), "alpha"),
            ("window", serde_json::json!(5), "window"),
            ("steps", serde_json::json!(9), "steps"),
        ] {
            let mut json: serde_json::Value =
                serde_json::from_str(&manifest_of(&config, &bytes).to_json()).unwrap();
            json["model"]["adaptation"][field] = value;
            let manifest = Manifest::from_json(&json.to_string()).unwrap();
            let err = load_policy(&manifest, &bytes, None, WORDS, &device).unwrap_err();
            assert!(err.contains(says), "{field}: {err}");
        }
        // A non-adaptive policy's bytes under an adaptive manifest: no learned loss.
        let plain = ModelConfig::new(ModelKind::Ours, 8, 5);
        let plain_bytes = module_bytes(Policy::new(plain, 9, &device));
        let err = load_policy(
            &manifest_of(&config, &plain_bytes),
            &plain_bytes,
            None,
            WORDS,
            &device,
        )
        .unwrap_err();
        assert!(
            err.contains("do not fit") && err.contains("learned_loss"),
            "{err}"
        );
        // A learned loss of the wrong shape.
        let mut wrong = Policy::new(config.clone(), 9, &device);
        let mut phi: LearnedLoss = wrong.learned_loss.take().unwrap();
        phi.conv1_weight = Param::from_tensor(Tensor::zeros([10, 5, 2], &device));
        wrong.learned_loss = Some(phi);
        let wrong_bytes = module_bytes(wrong);
        let err = load_policy(
            &manifest_of(&config, &wrong_bytes),
            &wrong_bytes,
            None,
            WORDS,
            &device,
        )
        .unwrap_err();
        assert!(err.contains("do not fit"), "{err}");
    }

    /// A detector-setting manifest without its detector, with an unknown one or adapting, and a
    /// detector on a policy that reads none, are refused by name; a good one loads.
    #[test]
    fn detector_settings_are_refused_with_a_message() {
        let device = Device::flex();
        let config = ModelConfig::new(ModelKind::OursOrg, 8, 5);
        assert_eq!(config.detector, Some(Detector::Degraded));
        let bytes = module_bytes(Policy::new(config.clone(), 9, &device));
        let good = manifest_of(&config, &bytes);
        assert!(load_policy(&good, &bytes, None, WORDS, &device).is_ok());
        let edited = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut json: serde_json::Value = serde_json::from_str(&good.to_json()).unwrap();
            edit(&mut json);
            Manifest::from_json(&json.to_string())
        };
        let missing = edited(&|j| {
            j["model"].as_object_mut().unwrap().remove("detector");
        })
        .unwrap();
        let err = load_policy(&missing, &bytes, None, WORDS, &device).unwrap_err();
        assert!(err.contains("needs a detector"), "{err}");
        let unknown = edited(&|j| j["model"]["detector"] = "blurry".into());
        assert!(format!("{:?}", unknown.unwrap_err()).contains("blurry"));
        let adapting = edited(&|j| {
            j["model"]["adaptation"] =
                serde_json::to_value(Adaptation::for_kind(ModelKind::Ours)).unwrap()
        })
        .unwrap();
        let err = load_policy(&adapting, &bytes, None, WORDS, &device).unwrap_err();
        assert!(err.contains("does not adapt"), "{err}");
        let plain = ModelConfig::new(ModelKind::Ours, 8, 5);
        let plain_bytes = module_bytes(Policy::new(plain.clone(), 9, &device));
        let stray = manifest_of(
            &ModelConfig {
                detector: Some(Detector::Perfect),
                ..plain
            },
            &plain_bytes,
        );
        let err = load_policy(&stray, &plain_bytes, None, WORDS, &device).unwrap_err();
        assert!(err.contains("reads no detections"), "{err}");
    }
}
