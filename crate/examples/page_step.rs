//! Diagnostic: the page's agent step (`App::step`, what the wasm page calls, here native) on
//! views seen before, so the features are cached and the step is the policy's alone: each
//! shipped int8 policy plays the first 20 test episodes twice and the second pass is timed.
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use spatial_nav::app::App;
use std::time::Instant;

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/weights");
    let bytes = |f: &str| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    let text = |f: &str| String::from_utf8(bytes(f)).expect("a manifest is text");
    let mut app = App::new();
    app.load_encoder(&text("encoder.json"), &bytes("encoder.bpk"))
        .unwrap();
    for name in ["ours-int8", "ours-adaptive-int8", "baseline-int8"] {
        app.load_policy(
            &text(&format!("{name}.json")),
            &bytes(&format!("{name}.bpk")),
        )
        .unwrap();
        let mut seen = Vec::new();
        for pass in 0..2 {
            for i in 0..20 {
                let run = app.start_fixed(name, "test", i).unwrap();
                loop {
                    let t = Instant::now();
                    let v = app.step(run, None).unwrap();
                    if pass == 1 {
                        assert!(!v.encoded, "the first pass encoded every view");
                        seen.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                    if v.done {
                        break;
                    }
                }
                app.close(run);
            }
        }
        seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mean = seen.iter().sum::<f64>() / seen.len() as f64;
        println!(
            "{name}: step on a seen view, median {:.3} ms, mean {mean:.3} ms ({} steps, inner steps included)",
            seen[seen.len() / 2],
            seen.len()
        );
    }
}
