//! The wasm build under Node (`wasm-pack test --node crate`, run by scripts/test.sh): the page's
//! API plays the first 50 fixed test episodes with two shipped trained agents (ours in f32, and
//! ours-adaptive-int8, the page's default, which adapts as it plays and loads from int8) and
//! must choose the native evaluator's action at every step (`tests/fixtures/*_trace50.jsonl`:
//! the first 50 lines of `eval --trace`, which scripts/test.sh checks against a fresh native
//! run); the page's evaluator gives the native report on all 1000 (the committed `eval --json`
//! reports, also checked there); bad bytes, ids and actions come back as errors.
#![cfg(all(target_arch = "wasm32", feature = "web"))]

use spatial_nav::app::App;
use wasm_bindgen_test::*;

const ENCODER_JSON: &str = include_str!("../../web/weights/encoder.json");
const ENCODER_BPK: &[u8] = include_bytes!("../../web/weights/encoder.bpk");
const OURS_JSON: &str = include_str!("../../web/weights/ours.json");
const OURS_BPK: &[u8] = include_bytes!("../../web/weights/ours.bpk");

/// A shipped policy with the native evaluator's trace and report of its 1000 test episodes.
struct Shipped {
    name: &'static str,
    json: &'static str,
    bpk: &'static [u8],
    trace: &'static str,
    /// The native `eval --json` report of the same run.
    report: &'static str,
}

const OURS: Shipped = Shipped {
    name: "ours",
    json: OURS_JSON,
    bpk: OURS_BPK,
    trace: include_str!("fixtures/ours_test_trace50.jsonl"),
    report: include_str!("../../docs/results/shipped/ours_test.json"),
};

const OURS_ADAPTIVE_INT8: Shipped = Shipped {
    name: "ours-adaptive-int8",
    json: include_str!("../../web/weights/ours-adaptive-int8.json"),
    bpk: include_bytes!("../../web/weights/ours-adaptive-int8.bpk"),
    trace: include_str!("fixtures/ours-adaptive-int8_test_trace50.jsonl"),
    report: include_str!("../../docs/results/shipped/ours-adaptive-int8_test.json"),
};

fn loaded(policy: &Shipped) -> App {
    console_error_panic_hook::set_once();
    let mut app = App::new();
    app.load_encoder(ENCODER_JSON, ENCODER_BPK)
        .expect("encoder loads");
    let info = app
        .load_policy(policy.json, policy.bpk)
        .expect("policy loads");
    assert_eq!(info.name, policy.name);
    app
}

/// The page's live runs choose the native evaluator's action at every step of the first 50
/// test episodes (an adaptive policy adapting as it plays, as the evaluator does).
fn chooses_the_native_actions_on_50_test_episodes(policy: &Shipped) {
    let mut app = loaded(policy);
    let mut compared_steps = 0;
    let mut episodes = 0;
    for line in policy.trace.lines().take(50) {
        let native: serde_json::Value = serde_json::from_str(line).expect("trace line is JSON");
        let index = native["episode"].as_u64().unwrap() as usize;
        let want: Vec<String> = native["actions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap().to_string())
            .collect();
        let run = app.start_fixed(policy.name, "test", index).unwrap();
        let mut got = Vec::new();
        loop {
            let v = app.step(run, None).unwrap();
            got.push(v.action.to_string());
            if v.done {
                assert_eq!(
                    v.success,
                    native["success"].as_bool().unwrap(),
                    "{} episode {index}",
                    policy.name
                );
                break;
            }
        }
        assert_eq!(
            got, want,
            "{} episode {index}: wasm and native actions differ",
            policy.name
        );
        compared_steps += got.len();
        episodes += 1;
        app.close(run);
    }
    assert_eq!(episodes, 50, "the native trace has fewer than 50 episodes");
    assert!(compared_steps >= 50);
}

/// The page's evaluator gives the native `eval --json` report, to the last digit.
fn reproduces_the_native_report_on_1000_test_episodes(policy: &Shipped) {
    let mut app = loaded(policy);
    let mut calls = 0;
    let report = app
        .evaluate(policy.name, "test", None, |done, total| {
            calls += 1;
            assert!(done <= total && total == 1000);
        })
        .unwrap();
    assert!(calls >= 40, "progress was reported {calls} times");
    // Compared as the JSON text `eval --json` writes (parsing would round the last digit).
    let text = serde_json::to_string_pretty(&report).unwrap() + "\n";
    assert_eq!(
        text, policy.report,
        "{}: wasm and native reports differ",
        policy.name
    );
}

#[wasm_bindgen_test]
fn wasm_chooses_the_native_actions_on_50_test_episodes() {
    chooses_the_native_actions_on_50_test_episodes(&OURS);
}

#[wasm_bindgen_test]
fn adaptive_int8_wasm_chooses_the_native_actions_on_50_test_episodes() {
    chooses_the_native_actions_on_50_test_episodes(&OURS_ADAPTIVE_INT8);
}

#[wasm_bindgen_test]
fn the_wasm_evaluator_reproduces_the_native_report_on_1000_test_episodes() {
    reproduces_the_native_report_on_1000_test_episodes(&OURS);
}

#[wasm_bindgen_test]
fn the_adaptive_int8_wasm_evaluator_reproduces_the_native_report_on_1000_test_episodes() {
    reproduces_the_native_report_on_1000_test_episodes(&OURS_ADAPTIVE_INT8);
}

#[wasm_bindgen_test]
fn bad_inputs_are_errors_not_panics() {
    let mut app = App::new();
    assert!(app.load_encoder("{not json", ENCODER_BPK).is_err());
    assert!(app
        .load_encoder(ENCODER_JSON, &ENCODER_BPK[..1000])
        .unwrap_err()
        .contains("corrupt or truncated"));
    assert!(app
        .load_policy(OURS_JSON, OURS_BPK)
        .unwrap_err()
        .contains("encoder before"));
    app.load_encoder(ENCODER_JSON, ENCODER_BPK).unwrap();
    assert!(app.load_policy(ENCODER_JSON, ENCODER_BPK).is_err());
    assert!(app
        .load_policy(OURS_JSON, &OURS_BPK[..OURS_BPK.len() / 2])
        .is_err());
    assert!(app
        .start_fixed("ours", "test", 0)
        .unwrap_err()
        .contains("no weights"));
    assert!(app
        .start_fixed("random", "test", 1000)
        .unwrap_err()
        .contains("does not exist"));
    assert!(app.start_fixed("random", "train", 0).is_err());
    assert!(app
        .start_fixed("robot", "test", 0)
        .unwrap_err()
        .contains("unknown agent"));
    assert!(app
        .start_custom("random", "kitchen:99", "Toaster", None, 1)
        .is_err());
    assert!(app
        .start_custom("random", "kitchen:1", "Pillow", None, 1)
        .unwrap_err()
        .contains("not a target"));
    assert!(app
        .start_custom("random", "kitchen:1", "Toast", None, 1)
        .unwrap_err()
        .contains("unknown target"));
    let human = app
        .start_custom("human", "kitchen:26", "Toaster", None, 7)
        .unwrap();
    assert!(app
        .step(human, Some("Jump"))
        .unwrap_err()
        .contains("unknown action"));
    assert!(app
        .step(human, None)
        .unwrap_err()
        .contains("needs an action"));
    assert!(app.step(999, None).unwrap_err().contains("no episode 999"));
    assert!(app.frame(human, 5000).is_err());
    assert!(app.map(human, Some(12345), 40.0).is_err());
    let v = app.step(human, Some("RotateLeft")).unwrap();
    assert_eq!(v.step, 1);
    assert_eq!(app.frame(human, 64).unwrap().rgb.len(), 64 * 64 * 3);
}
