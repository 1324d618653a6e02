//! spatial-nav: *Visual Navigation with Spatial Attention* (Mayo, Hazan, Tal, CVPR 2021) in Rust.
//!
//! The folders are the layers (ARCHITECTURE.md): [`sim`] the simulator (no burn, no threads, no
//! files, no clocks, so it runs unchanged in wasm), [`learn`] the encoder, the policies and their
//! training (burn), [`page`] what the browser page calls, [`draw`] pictures, plots and tables,
//! and `cli` what the binaries share.
//! Every module is also re-exported at the crate root (`spatial_nav::scene` is
//! `spatial_nav::sim::scene`): the paths the binaries, tests, examples and users call.

#[cfg(all(feature = "cli", not(target_arch = "wasm32")))]
pub mod cli;
pub mod draw;
pub mod learn;
pub mod page;
pub mod sim;

pub use draw::{figures, image, plot, results, topdown};
#[cfg(all(feature = "learn", not(target_arch = "wasm32")))]
pub use learn::{a2c, amsgrad, backend, checkpoint, meta};
#[cfg(feature = "learn")]
pub use learn::{adapt, artifacts, encoder, model, probe, quantise, rollout, tape};
pub use learn::{returns, words};
#[cfg(target_arch = "wasm32")]
pub use page::wasm_abi;
#[cfg(all(feature = "web", target_arch = "wasm32"))]
pub use page::web;
#[cfg(feature = "learn")]
pub use page::{app, live};
pub use sim::{
    agents, catalog, checksum, detect, env, episodes, generate, metrics, observe, render, rng,
    rules, scene, scene_graph, world,
};

/// Worlds shared by tests: built once per process, in parallel.
#[cfg(all(test, not(target_arch = "wasm32")))]
pub(crate) mod testutil {
    use crate::scene::{SceneId, Split};
    use crate::world::World;
    use rayon::prelude::*;
    use std::sync::{Arc, OnceLock};

    /// A committed file, `<folder>/<file>` with `folder` relative to the repository root.
    pub fn committed_file(folder: &str, file: &str) -> Vec<u8> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(folder)
            .join(file);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    /// A shipped weights file, `web/weights/<file>`.
    pub fn shipped_file(file: &str) -> Vec<u8> {
        committed_file("web/weights", file)
    }

    /// A committed artifact: `<folder>/<name>.json` read as its manifest and `<name>.bpk`.
    #[cfg(feature = "learn")]
    pub fn committed(folder: &str, name: &str) -> (crate::artifacts::Manifest, Vec<u8>) {
        let json = committed_file(folder, &format!("{name}.json"));
        let manifest = crate::artifacts::Manifest::from_json(std::str::from_utf8(&json).unwrap())
            .unwrap_or_else(|e| panic!("{folder}/{name}.json: {e}"));
        (manifest, committed_file(folder, &format!("{name}.bpk")))
    }

    /// A shipped artifact, `web/weights/<name>.json` and `<name>.bpk`.
    #[cfg(feature = "learn")]
    pub fn shipped(name: &str) -> (crate::artifacts::Manifest, Vec<u8>) {
        committed("web/weights", name)
    }

    pub fn worlds(split: Split) -> &'static [Arc<World>] {
        static SETS: [OnceLock<Vec<Arc<World>>>; 3] =
            [OnceLock::new(), OnceLock::new(), OnceLock::new()];
        let k = match split {
            Split::Train => 0,
            Split::Val => 1,
            Split::Test => 2,
        };
        SETS[k].get_or_init(|| {
            SceneId::all_in(split)
                .par_iter()
                .map(|&id| Arc::new(World::generate(id)))
                .collect()
        })
    }

    /// The test scenes with the zero-shot targets' visibility tabled.
    pub fn zero_shot_worlds() -> &'static [Arc<World>] {
        static SET: OnceLock<Vec<Arc<World>>> = OnceLock::new();
        SET.get_or_init(|| {
            SceneId::all_in(Split::Test)
                .par_iter()
                .map(|&id| Arc::new(World::generate_zero_shot(id)))
                .collect()
        })
    }
}

/// The layers' rules (ARCHITECTURE.md), checked over the sources, test code left out: the
/// simulator uses no burn, threads, files or clocks and imports no other layer; the drawings
/// use no burn and import neither learning nor the page; learning does not import the page or
/// the drawings.
#[cfg(all(test, not(target_arch = "wasm32")))]
mod layers {
    use std::path::{Path, PathBuf};

    const LEARN: &[&str] = &[
        "learn",
        "returns",
        "words",
        "adapt",
        "artifacts",
        "encoder",
        "model",
        "probe",
        "rollout",
        "tape",
        "quantise",
        "a2c",
        "amsgrad",
        "backend",
        "checkpoint",
        "meta",
    ];
    const PAGE: &[&str] = &["page", "app", "live", "wasm_abi", "web"];
    const DRAW: &[&str] = &["draw", "figures", "image", "plot", "results", "topdown"];
    /// What the simulator must not name: burn, threads, files and clocks.
    const SIM_FORBIDDEN: &[&str] = &[
        "burn::",
        "burn_",
        "rayon",
        "std::thread",
        "std::fs",
        "std::time",
        "Instant",
    ];

    fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                rust_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }

    /// A file's code without comments and without test items (`#[cfg(test)]` or
    /// `#[cfg(all(test, ...))]`; rustfmt closes an item with a `}` at the attribute's own
    /// indentation).
    fn code_outside_tests(text: &str) -> Vec<(usize, String)> {
        let mut kept = Vec::new();
        let mut skipping: Option<String> = None;
        for (i, line) in text.lines().enumerate() {
            let indent: String = line.chars().take_while(|c| *c == ' ').collect();
            if let Some(close) = &skipping {
                if line == format!("{close}}}") {
                    skipping = None;
                }
                continue;
            }
            if line.trim() == "#[cfg(test)]" || line.trim().starts_with("#[cfg(all(test,") {
                skipping = Some(indent);
                continue;
            }
            let code = line.split("//").next().unwrap_or("");
            if !code.trim().is_empty() {
                kept.push((i + 1, code.to_string()));
            }
        }
        kept
    }

    fn names_module(code: &str, module: &str) -> bool {
        let needle = format!("crate::{module}");
        code.match_indices(&needle).any(|(at, _)| {
            !code[at + needle.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_alphanumeric() || c == '_')
        })
    }

    /// Every `(file:line, what)` in `layer` that names one of `forbidden`'s modules or words.
    fn violations(layer: &str, modules: &[&[&str]], words: &[&str]) -> Vec<String> {
        let mut files = Vec::new();
        rust_files(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("src")
                .join(layer),
            &mut files,
        );
        assert!(!files.is_empty(), "no sources under src/{layer}");
        let mut found = Vec::new();
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            for (line, code) in code_outside_tests(&text) {
                let at = format!("{}:{line}", file.display());
                for m in modules.iter().flat_map(|m| m.iter()) {
                    if names_module(&code, m) {
                        found.push(format!("{at} imports crate::{m}"));
                    }
                }
                for w in words.iter().filter(|w| code.contains(**w)) {
                    found.push(format!("{at} uses {w}"));
                }
            }
        }
        found
    }

    #[test]
    fn sim_uses_no_burn_threads_files_or_clocks() {
        let found = violations("sim", &[LEARN, PAGE, DRAW], SIM_FORBIDDEN);
        assert!(found.is_empty(), "{}", found.join("\n"));
    }

    #[test]
    fn draw_uses_no_burn_and_imports_neither_learning_nor_the_page() {
        let found = violations("draw", &[LEARN, PAGE], &["burn::", "burn_"]);
        assert!(found.is_empty(), "{}", found.join("\n"));
    }

    #[test]
    fn learn_imports_neither_the_page_nor_the_drawings() {
        let found = violations("learn", &[PAGE, DRAW], &[]);
        assert!(found.is_empty(), "{}", found.join("\n"));
    }

    #[test]
    fn no_library_module_imports_the_binaries_helpers() {
        let found: Vec<String> = ["sim", "learn", "draw", "page"]
            .into_iter()
            .flat_map(|layer| violations(layer, &[&["cli"]], &[]))
            .collect();
        assert!(found.is_empty(), "{}", found.join("\n"));
    }

    /// The module names of a layer's folder: its files' stems and its subfolders, less `mod`.
    fn modules_in(layer: &str) -> Vec<String> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src")
            .join(layer);
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_dir() || p.extension().is_some_and(|e| e == "rs"))
            .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
            .filter(|n| n != "mod")
            .collect();
        names.sort();
        names
    }

    #[test]
    fn the_checked_lists_name_every_module_of_their_layers() {
        for (layer, list) in [("learn", LEARN), ("page", PAGE), ("draw", DRAW)] {
            let mut listed: Vec<String> = list
                .iter()
                .filter(|m| **m != layer)
                .map(|m| m.to_string())
                .collect();
            listed.sort();
            assert_eq!(listed, modules_in(layer), "the {layer} list");
        }
    }

    #[test]
    fn the_checks_find_what_they_look_for() {
        let code = code_outside_tests(
            "use crate::model::Policy; // crate::page\nuse burn::tensor::Tensor;\n#[cfg(test)]\nmod tests {\n    use crate::app;\n}\nuse crate::models;\n",
        );
        let lines: Vec<&str> = code.iter().map(|(_, c)| c.as_str()).collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(names_module(lines[0], "model"));
        assert!(!names_module(lines[0], "page"), "comments are left out");
        assert!(lines[1].contains("burn::"));
        assert!(
            !names_module(lines[2], "model"),
            "crate::models is another module"
        );
        assert!(
            !lines.iter().any(|l| names_module(l, "app")),
            "test modules are left out"
        );
    }
}
