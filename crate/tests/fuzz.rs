//! Fuzzing of every boundary that reads untrusted bytes: weights manifests, burnpack records
//! (policy, encoder, learned loss), episode files, GloVe text, checkpoint files, the optimiser
//! state, and the page API (`App`, the methods the wasm layer calls).
//!
//! Engine: proptest, the crate's property engine, on stable Rust. A nightly toolchain installs
//! here, but `cargo fuzz` would build burn a second time, under nightly with sanitizer
//! instrumentation, on every CI run; proptest runs inside the release test build the tests
//! already make, and shrinks a failing input to its shortest list of edits. It is not
//! coverage-guided, so the inputs are the real files (the corpus), edited: bit flips, bytes
//! set, inserted, deleted and spliced, tokens and boundary numbers written in, cuts; binary
//! formats bias half their edits to the header and metadata, where the size fields are.
//!
//! Each target fails on a panic or an abort, and the whole binary aborts if the live heap
//! would pass 1 GiB (`engine::Capped`). `cargo test --release --test fuzz` gives each target
//! `SPATIAL_NAV_FUZZ_SECONDS` (default 4); `scripts/fuzz.sh` runs the long budget
//! (`SPATIAL_NAV_FUZZ_INPUTS`, 1,000,000 per target) and prints each target's count and rate.
//! Inputs come from a fixed stream per target, so a failure reproduces with the same budget.
// proptest and the engine's threads are native: under wasm32 (`wasm-pack test`) this is empty.
#![cfg(not(target_arch = "wasm32"))]
#![cfg(not(target_arch = "wasm32"))]

use burn::module::Module;
use burn::prelude::*;
use proptest::prelude::*;
use spatial_nav::amsgrad::Amsgrad;
use spatial_nav::app::App;
use spatial_nav::artifacts::{
    load_encoder, load_policy, module_bytes, read_record, sha256_hex, ArtifactKind, Manifest,
};
use spatial_nav::checkpoint::{parse_files, CheckpointFiles, Progress};
use spatial_nav::encoder::Encoder;
use spatial_nav::episodes::{EpisodeSet, TEST_JSON, VAL_JSON, ZERO_SHOT_JSON};
use spatial_nav::model::{LearnedLoss, Policy};
use spatial_nav::rng::Rng;
use spatial_nav::rules::Pose;
use spatial_nav::scene::SceneId;
use spatial_nav::tape::Gradient;
use spatial_nav::words::WordVectors;
use spatial_nav::world::World;
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

// Not crate/tests/engine.rs: cargo would build that as a test of its own.
#[path = "fuzz/engine.rs"]
mod engine;
use engine::*;

// ---------------------------------------------------------------------------------------------
// The corpora: the repository's real files.

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every file under `dir` (recursively) whose name satisfies `keep`, in name order.
fn files_under(dir: &Path, keep: &dyn Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().and_then(|n| n.to_str()).is_some_and(keep) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn shipped(name: &str) -> (Manifest, Vec<u8>) {
    let dir = root().join("web/weights");
    let m = Manifest::from_json(&text(&read(&dir.join(format!("{name}.json")))))
        .expect("a shipped manifest");
    (m, read(&dir.join(format!("{name}.bpk"))))
}

/// A burnpack's head: its header and metadata, up to where the tensor data starts.
fn burnpack_head(bytes: &[u8]) -> usize {
    let metadata = u32::from_le_bytes(bytes[6..10].try_into().unwrap()) as usize;
    burn_pack_data_start(metadata).min(bytes.len())
}

fn burn_pack_data_start(metadata: usize) -> usize {
    (10 + metadata).div_ceil(256) * 256
}

fn device() -> Device {
    Device::flex()
}

fn adaptive_policy() -> Policy {
    let (m, bytes) = shipped("ours-adaptive");
    load_policy(&m, &bytes, None, WordVectors::builtin().id(), &device())
        .expect("the shipped policy loads")
}

// ---------------------------------------------------------------------------------------------
// The targets.

#[test]
fn fuzz_weights_manifest() {
    let seeds: Vec<Vec<u8>> = files_under(&root().join("web/weights"), &|n| {
        n.ends_with(".json") && n != "index.json"
    })
    .into_iter()
    .chain(files_under(&root().join("docs/results"), &|n| {
        n == "weights.json"
    }))
    .map(|p| read(&p))
    .collect();
    let words = WordVectors::builtin();
    let device = device();
    fuzz_bytes("weights-manifest", Corpus::text(seeds), |b| {
        let Ok(m) = Manifest::from_json(&text(b)) else {
            return false;
        };
        // Every check before the bytes' SHA-256 runs (kind, model, word vectors, adaptation);
        // no bytes match the manifest's hash, so each load then stops there.
        match m.kind {
            ArtifactKind::Policy => {
                assert!(load_policy(&m, &[], None, words.id(), &device).is_err())
            }
            ArtifactKind::Encoder => assert!(load_encoder(&m, &[], &device).is_err()),
        }
        let again = Manifest::from_json(&m.to_json()).expect("a manifest written is read back");
        assert_eq!(again.to_json(), m.to_json());
        true
    });
}

#[test]
fn fuzz_policy_record() {
    // Whole records of a small adaptive ours (d_v 2: W_ih 98 × 2048), which load, and the
    // shipped policies' heads (header, metadata and the first tensors), which do not: a whole
    // 30 MB policy per input would hold the rate to a few hundred per second. Whole shipped
    // files load in the unit tests and in every evaluation.
    let mut config = adaptive_policy().config.clone();
    config.feature_dim = 2;
    let template = Policy::new(config, 3, &device());
    let small = module_bytes(template.clone());
    let mut seeds = vec![(small.clone(), burnpack_head(&small))];
    for name in ["ours-adaptive", "ours", "baseline"] {
        let (_, b) = shipped(name);
        let head = burnpack_head(&b);
        seeds.push((b[..(head + 4096).min(b.len())].to_vec(), head));
    }
    let corpus = Corpus { seeds };
    fuzz_bytes("policy-record", corpus, |b| match read_record(b) {
        Ok(record) => template.clone().try_load_record(record).is_ok(),
        Err(_) => false,
    });
}

#[test]
fn fuzz_encoder_record() {
    let (m, b) = shipped("encoder");
    let head = burnpack_head(&b);
    let seeds = vec![
        (b.clone(), head),
        (b[..(head + 4096).min(b.len())].to_vec(), head),
    ];
    let template = Encoder::with_visibility_head(m.encoder_visibility_head, &device());
    fuzz_bytes("encoder-record", Corpus { seeds }, |b| {
        match read_record(b) {
            Ok(record) => template.clone().try_load_record(record).is_ok(),
            Err(_) => false,
        }
    });
}

fn learned_losses() -> Vec<LearnedLoss> {
    let shipped = adaptive_policy()
        .learned_loss
        .expect("ours-adaptive has a learned loss");
    vec![shipped, LearnedLoss::new(&mut Rng::new(7), &device())]
}

#[test]
fn fuzz_learned_loss_record() {
    let losses = learned_losses();
    let seeds: Vec<(Vec<u8>, usize)> = losses
        .iter()
        .map(|l| {
            let b = module_bytes(l.clone());
            let head = burnpack_head(&b);
            (b, head)
        })
        .collect();
    let template = losses[1].clone();
    fuzz_bytes(
        "learned-loss-record",
        Corpus { seeds },
        |b| match read_record(b) {
            Ok(record) => template.clone().try_load_record(record).is_ok(),
            Err(_) => false,
        },
    );
}

/// The committed episode files, as small files of their own: the first episode of each, the
/// first 4, and 6 spread over the file (whole files are 1000 episodes, each checked by a BFS,
/// which would hold the rate to a few per second).
fn episode_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for json in [VAL_JSON, TEST_JSON, ZERO_SHOT_JSON] {
        let set = EpisodeSet::from_json(json).expect("a committed episode file");
        let spread: Vec<_> = set.episodes.iter().step_by(167).cloned().collect();
        for episodes in [
            set.episodes[..1].to_vec(),
            set.episodes[..4].to_vec(),
            spread,
        ] {
            let part = EpisodeSet {
                split: set.split,
                zero_shot: set.zero_shot,
                seed: set.seed,
                episodes,
            };
            seeds.push(part.to_json().into_bytes());
        }
    }
    seeds
}

#[test]
fn fuzz_episode_file() {
    // Files that parse are checked against their scenes, as `eval --episodes` does; scenes
    // are generated once each (zero-shot sets' with the zero-shot classes tabled, as eval
    // builds them).
    let worlds: RefCell<HashMap<(SceneId, bool), Arc<World>>> = RefCell::new(HashMap::new());
    fuzz_bytes("episode-file", Corpus::text(episode_seeds()), |b| {
        let Ok(set) = EpisodeSet::from_json(&text(b)) else {
            return false;
        };
        let mut worlds = worlds.borrow_mut();
        let _ = set.verify(&mut |id| {
            worlds
                .entry((id, set.zero_shot))
                .or_insert_with(|| {
                    Arc::new(if set.zero_shot {
                        World::generate_zero_shot(id)
                    } else {
                        World::generate(id)
                    })
                })
                .clone()
        });
        let again =
            EpisodeSet::from_json(&set.to_json()).expect("an episode file written is read back");
        assert_eq!(again.episodes, set.episodes);
        true
    });
}

/// GloVe text made from the built-in vectors: every class word with all its values, and the
/// same cut to 4 values per line.
fn glove_seeds() -> Vec<Vec<u8>> {
    let words = WordVectors::builtin();
    let mut full = String::new();
    let mut short = String::new();
    for &c in spatial_nav::catalog::ObjectClass::ALL.iter() {
        let v = words.vector(c);
        for w in c.words().split_whitespace() {
            let values: Vec<String> = v.iter().map(|x| format!("{x:.5}")).collect();
            full += &format!("{} {}\n", w.to_lowercase(), values.join(" "));
            short += &format!("{} {}\n", w, values[..4].join(" "));
        }
    }
    vec![full.into_bytes(), short.into_bytes()]
}

#[test]
fn fuzz_glove_text() {
    fuzz_bytes("glove-text", Corpus::text(glove_seeds()), |b| {
        let Ok(w) = WordVectors::from_glove_text(&text(b), "fuzz") else {
            return false;
        };
        for &c in spatial_nav::catalog::ObjectClass::ALL.iter() {
            assert_eq!(w.vector(c).len(), w.dim());
            assert!(w.vector(c).iter().all(|x| x.is_finite()));
        }
        true
    });
}

/// An optimiser state of the learned loss's parameters after one step (every parameter has
/// moments), and a fresh one (none has).
fn optimizer_seeds(module: &LearnedLoss) -> Vec<Vec<u8>> {
    let fresh = Amsgrad::savn();
    let mut stepped = Amsgrad::savn();
    let shapes = spatial_nav::adapt::parameter_shapes(module);
    let grads: HashMap<_, _> = shapes
        .iter()
        .map(|(id, shape)| {
            let n: usize = shape.iter().product();
            let values = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            (*id, Gradient::Stacked { values, steps: 1 })
        })
        .collect();
    let _ = stepped.step(1e-3, module.clone(), &grads);
    vec![stepped.to_bytes(), fresh.to_bytes()]
}

#[test]
fn fuzz_optimizer_state() {
    let module = learned_losses().remove(1);
    let seeds = optimizer_seeds(&module)
        .into_iter()
        .map(|b| {
            let n = b.len();
            (b, 64.min(n))
        })
        .collect();
    fuzz_bytes("optimizer-state", Corpus { seeds }, |b| {
        Amsgrad::savn().from_bytes(b, &module).is_ok()
    });
}

/// Between the parts of a checkpoint input.
const PART: &[u8] = b"\n--8<--\n";

/// Checkpoints made of the committed runs' progress files, each with a manifest and weights
/// whose SHA-256 it records, and an optimiser state whose SHA-256 the progress records.
fn checkpoint_seeds(module: &LearnedLoss) -> Vec<Vec<u8>> {
    let weights = module_bytes(module.clone());
    let (mut manifest, _) = shipped("ours-adaptive");
    manifest.sha256 = sha256_hex(&weights);
    let optimizer = optimizer_seeds(module).remove(0);
    files_under(&root().join("docs/results"), &|n| n == "progress.json")
        .into_iter()
        .take(6)
        .map(|p| {
            let mut progress: Progress =
                serde_json::from_slice(&read(&p)).expect("a committed progress file");
            progress.optimizer_sha256 = Some(sha256_hex(&optimizer));
            [
                serde_json::to_vec_pretty(&progress).unwrap(),
                manifest.to_json().into_bytes(),
                weights.clone(),
                optimizer.clone(),
            ]
            .join(PART)
        })
        .collect()
}

fn parts(b: &[u8]) -> [Vec<u8>; 4] {
    let mut out: [Vec<u8>; 4] = Default::default();
    let mut rest = b;
    for slot in out.iter_mut().take(3) {
        match rest.windows(PART.len()).position(|w| w == PART) {
            Some(i) => {
                *slot = rest[..i].to_vec();
                rest = &rest[i + PART.len()..];
            }
            None => {
                *slot = rest.to_vec();
                rest = &[];
            }
        }
    }
    out[3] = rest.to_vec();
    out
}

#[test]
fn fuzz_checkpoint_files() {
    let module = learned_losses().remove(1);
    let seeds = checkpoint_seeds(&module);
    assert!(
        !seeds.is_empty(),
        "no committed progress.json under docs/results"
    );
    let names = [
        "progress.json",
        "policy.json",
        "policy.bpk",
        "optimizer.state",
    ]
    .map(PathBuf::from);
    fuzz_bytes("checkpoint-files", Corpus::text(seeds), |b| {
        let [progress, manifest, weights, optimizer] = parts(b);
        let files = CheckpointFiles {
            progress: (&names[0], progress),
            manifest: (&names[1], manifest),
            weights: (&names[2], weights),
            optimizer: (&names[3], optimizer),
        };
        match parse_files(files, true) {
            // A checkpoint that passes its hashes goes on to its optimiser state.
            Ok(c) => Amsgrad::savn().from_bytes(&c.optimizer, &module).is_ok(),
            Err(e) => {
                assert!(!e.is_empty());
                false
            }
        }
    });
}

// ---------------------------------------------------------------------------------------------
// The page API.

/// A string argument: one the API knows, one of those edited, or any string.
fn name() -> impl Strategy<Value = String> {
    const KNOWN: &[&str] = &[
        "random",
        "oracle",
        "human",
        "ours",
        "ours-adaptive",
        "baseline",
        "savn",
        "concat",
        "val",
        "test",
        "train",
        "kitchen:29",
        "kitchen:1",
        "living_room:21",
        "bedroom:26",
        "bathroom:30",
        "Toaster",
        "Microwave",
        "Television",
        "Pillow",
        "Towel",
        "MoveAhead",
        "RotateLeft",
        "RotateRight",
        "LookUp",
        "LookDown",
        "Done",
    ];
    prop_oneof![
        6 => proptest::sample::select(KNOWN).prop_map(String::from),
        2 => (proptest::sample::select(KNOWN), any::<u32>(), any::<char>()).prop_map(|(k, at, c)| {
            let mut s: Vec<char> = k.chars().collect();
            let i = at as usize % (s.len() + 1);
            s.insert(i, c);
            s.into_iter().collect()
        }),
        1 => any::<String>(),
    ]
}

/// A run id: one of the last few opened, or any number.
fn run_id() -> impl Strategy<Value = RunId> {
    prop_oneof![
        4 => (0usize..4).prop_map(RunId::Opened),
        1 => any::<u32>().prop_map(RunId::Any),
    ]
}

#[derive(Clone, Debug)]
enum RunId {
    /// The n-th most recently opened run of this input.
    Opened(usize),
    Any(u32),
}

#[derive(Clone, Debug)]
enum Call {
    Episodes(String),
    StartFixed(String, String, usize),
    StartCustom(String, String, String, Option<(i32, i32, u8, u8)>, u64),
    View(RunId),
    Step(RunId, Option<String>),
    Steps(RunId, u8),
    Close(RunId),
    Frame(RunId, usize),
    Map(RunId, Option<RunId>, f32),
    Evaluate(String, String, usize),
    LoadEncoder(String, Vec<u8>),
    LoadPolicy(String, Vec<u8>),
    DescribePolicy(String),
}

fn index() -> impl Strategy<Value = usize> {
    prop_oneof![4 => 0usize..1100, 1 => any::<usize>()]
}

fn small_i32() -> impl Strategy<Value = i32> {
    prop_oneof![4 => -2i32..40, 1 => any::<i32>()]
}

fn call() -> impl Strategy<Value = Call> {
    let manifests: Vec<String> = ["encoder", "ours-adaptive", "ours", "baseline"]
        .iter()
        .map(|n| text(&read(&root().join(format!("web/weights/{n}.json")))))
        .collect();
    let manifest = prop_oneof![
        3 => proptest::sample::select(manifests.clone()),
        2 => (proptest::sample::select(manifests), any::<u32>(), proptest::sample::select(TOKENS)).prop_map(|(m, at, t)| {
            let mut b = m.into_bytes();
            let i = at as usize % (b.len() + 1);
            b.splice(i..i, t.bytes());
            text(&b)
        }),
        1 => any::<String>(),
    ];
    let bytes = prop_oneof![
        Just(Vec::new()),
        proptest::collection::vec(any::<u8>(), 0..64)
    ];
    prop_oneof![
        1 => name().prop_map(Call::Episodes),
        4 => (name(), name(), index()).prop_map(|(a, s, i)| Call::StartFixed(a, s, i)),
        3 => (name(), name(), name(), proptest::option::of((small_i32(), small_i32(), any::<u8>(), any::<u8>())), any::<u64>())
            .prop_map(|(a, s, t, p, seed)| Call::StartCustom(a, s, t, p, seed)),
        2 => run_id().prop_map(Call::View),
        4 => (run_id(), proptest::option::of(name())).prop_map(|(r, a)| Call::Step(r, a)),
        2 => (run_id(), 0u8..40).prop_map(|(r, n)| Call::Steps(r, n)),
        1 => run_id().prop_map(Call::Close),
        2 => (run_id(), prop_oneof![4 => 0usize..160, 1 => any::<usize>()]).prop_map(|(r, s)| Call::Frame(r, s)),
        2 => (run_id(), proptest::option::of(run_id()), any::<f32>()).prop_map(|(r, o, px)| Call::Map(r, o, px)),
        1 => (name(), name(), 0usize..3).prop_map(|(a, s, n)| Call::Evaluate(a, s, n)),
        1 => (manifest.clone(), bytes.clone()).prop_map(|(m, b)| Call::LoadEncoder(m, b)),
        1 => (manifest.clone(), bytes).prop_map(|(m, b)| Call::LoadPolicy(m, b)),
        1 => manifest.prop_map(Call::DescribePolicy),
    ]
}

#[test]
fn fuzz_page_api() {
    // One App with the shipped encoder and ours-adaptive, as the page loads them; each input
    // is a few calls, and the runs it opened are closed after it. `evaluate` is given at most
    // 2 episodes (its count is clamped to the split's, so a larger one only takes longer).
    let mut app = App::new();
    let (em, eb) = shipped("encoder");
    app.load_encoder(&em.to_json(), &eb)
        .expect("the shipped encoder loads");
    let (pm, pb) = shipped("ours-adaptive");
    app.load_policy(&pm.to_json(), &pb)
        .expect("the shipped policy loads");
    let app = RefCell::new(app);
    drive(
        "page-api",
        proptest::collection::vec(call(), 1..5),
        |calls| format!("{calls:#?}"),
        |calls| {
            let mut app = app.borrow_mut();
            let mut opened: Vec<u32> = Vec::new();
            let id = |r: &RunId, opened: &[u32]| match r {
                RunId::Opened(n) => opened.iter().rev().nth(*n).copied().unwrap_or(0),
                RunId::Any(x) => *x,
            };
            let mut ok = 0;
            for c in calls {
                let result: Result<(), String> = match c {
                    Call::Episodes(s) => app.episodes(s).map(|_| ()),
                    Call::StartFixed(a, s, i) => app.start_fixed(a, s, *i).map(|r| opened.push(r)),
                    Call::StartCustom(a, s, t, p, seed) => {
                        let start = p.map(|(col, row, heading, horizon)| Pose {
                            col,
                            row,
                            heading,
                            horizon,
                        });
                        app.start_custom(a, s, t, start, *seed)
                            .map(|r| opened.push(r))
                    }
                    Call::View(r) => app.view(id(r, &opened)).map(|_| ()),
                    Call::Step(r, a) => app.step(id(r, &opened), a.as_deref()).map(|_| ()),
                    Call::Steps(r, n) => {
                        (0..*n).try_for_each(|_| app.step(id(r, &opened), None).map(|_| ()))
                    }
                    Call::Close(r) => {
                        app.close(id(r, &opened));
                        Ok(())
                    }
                    Call::Frame(r, s) => app.frame(id(r, &opened), *s).map(|_| ()),
                    Call::Map(r, o, px) => {
                        let other = o.as_ref().map(|o| id(o, &opened));
                        app.map(id(r, &opened), other, *px).map(|_| ())
                    }
                    Call::Evaluate(a, s, n) => app.evaluate(a, s, Some(*n), |_, _| {}).map(|_| ()),
                    Call::LoadEncoder(m, b) => app.load_encoder(m, b).map(|_| ()),
                    Call::LoadPolicy(m, b) => app.load_policy(m, b).map(|_| ()),
                    Call::DescribePolicy(m) => app.describe_policy(m).map(|_| ()),
                };
                match result {
                    Ok(()) => ok += 1,
                    Err(e) => assert!(!e.is_empty(), "an empty error message"),
                }
            }
            for r in opened {
                app.close(r);
            }
            ok == calls.len()
        },
    );
}

// ---------------------------------------------------------------------------------------------
// Size claims.

/// A burnpack whose one tensor claims 10^6 × 10^6 f32 elements (4 TB), and an optimiser state
/// whose counts claim 10^12: each is refused, and the heap does not grow by more than a few
/// kilobytes while it is read.
#[test]
fn claims_of_a_trillion_elements_are_refused_before_anything_is_allocated() {
    // A real record of one small tensor, its shape's CBOR rewritten.
    let module = learned_losses().remove(1);
    let bytes = module_bytes(module.clone());
    let metadata_len = u32::from_le_bytes(bytes[6..10].try_into().unwrap()) as usize;
    let metadata = &bytes[10..10 + metadata_len];
    // L_φ's first convolution's weight is [8, 6, 1, 1]... any array of small dims is a shape:
    // find the first CBOR array of 2 to 4 small unsigned integers and make its first 10^6 and
    // its second 10^6.
    let at = (0..metadata.len() - 3)
        .find(|&i| {
            let n = metadata[i];
            (0x82..=0x84).contains(&n)
                && (1..=(n - 0x80) as usize).all(|k| metadata.get(i + k).is_some_and(|&d| d < 24))
        })
        .expect("a shape in the metadata");
    let dims = (metadata[at] - 0x80) as usize;
    let mut claim = vec![metadata[at]];
    for k in 0..dims {
        if k < 2 {
            claim.push(0x1a); // a 4-byte unsigned integer follows
            claim.extend(1_000_000u32.to_be_bytes());
        } else {
            claim.push(metadata[at + 1 + k]);
        }
    }
    let mut new_metadata = metadata[..at].to_vec();
    new_metadata.extend(&claim);
    new_metadata.extend(&metadata[at + 1 + dims..]);
    let mut forged = bytes[..6].to_vec();
    forged.extend((new_metadata.len() as u32).to_le_bytes());
    forged.extend(&new_metadata);
    forged.resize(burn_pack_data_start(new_metadata.len()), 0);
    forged.extend(&bytes[burn_pack_data_start(metadata_len)..]);
    let (result, growth) =
        heap_growth(|| read_record(&forged).map(|r| module.clone().try_load_record(r)));
    let refused = match result {
        Err(e) => e,
        Ok(Err(e)) => e.to_string(),
        Ok(Ok(_)) => panic!("a record claiming 10^12 elements loaded"),
    };
    println!("10^12-element burnpack: refused ({refused}); heap +{growth} bytes");
    // Refused for the claim itself, not for some other damage the patch did.
    assert!(
        refused.contains("[1000000, 1000000") && refused.contains("need"),
        "refused for another reason: {refused}"
    );
    assert!(
        growth < 4 * bytes.len() + (1 << 16),
        "the heap grew by {growth} bytes"
    );

    // The optimiser state: its parameter count, then one parameter's value count.
    let state = optimizer_seeds(&module).remove(0);
    // After the 12-byte magic: the count (8 bytes), then the first parameter's tag (1), its
    // step count (8) and its value count (8).
    let mut count = state.clone();
    count[12..20].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
    let mut values = state.clone();
    assert_eq!(values[20], 1, "the first parameter has moments");
    values[29..37].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
    for forged in [count, values] {
        let (result, growth) =
            heap_growth(|| Amsgrad::savn().from_bytes(&forged, &module).map(|_| ()));
        let refused = result.expect_err("a state claiming 10^12 values loaded");
        println!("10^12-value optimiser state: refused ({refused}); heap +{growth} bytes");
        assert!(
            refused.contains("has 1000000000000"),
            "refused for another reason: {refused}"
        );
        assert!(growth < 1 << 16, "the heap grew by {growth} bytes");
    }
}
