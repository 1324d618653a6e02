//! Benchmarks of the simulator, written as named figures to JSON (`--json PATH`).
// A native tool: a wasm32 build of the crate's targets (`wasm-pack test`) compiles it to nothing.
#![cfg_attr(target_arch = "wasm32", no_main)]
#![cfg(not(target_arch = "wasm32"))]

use burn::prelude::*;
use burn::tensor::TensorData;
use clap::Parser;
use spatial_nav::a2c::{a2c_loss, apply_update, synthetic_loss, UpdateRule};
use spatial_nav::adapt::parameter_shapes;
use spatial_nav::agents::OracleAgent;
use spatial_nav::amsgrad::Amsgrad;
use spatial_nav::backend::{backend_device, BACKENDS};
use spatial_nav::checksum::{checksum_poses, checksum_worlds, render_checksum};
use spatial_nav::encoder::{Encoder, FEATURE_DIM};
use spatial_nav::env::{Env, EnvConfig};
use spatial_nav::episodes::fixed_set;
use spatial_nav::episodes::TrainingSampler;
use spatial_nav::meta::{
    adaptive_rollout, meta_gradients, round_gradients as meta_round_gradients, MetaSettings,
    SecondOrder, META_EPSILON,
};
use spatial_nav::model::{ModelConfig, ModelKind, Policy, Recurrent};
use spatial_nav::observe::observation_chw;
use spatial_nav::render::{render, Channels, Frame};
use spatial_nav::rng::Rng;
use spatial_nav::rollout::FeatureCache;
use spatial_nav::rules::{Action, Pose};
use spatial_nav::scene::{SceneId, Split};
use spatial_nav::words::WordVectors;
use spatial_nav::world::World;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(
    about = "Measure render, environment and BFS speed on one thread, then the learning figures (update, training, policy step) on each of --backends"
)]
struct Args {
    /// Write the figures as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Seconds to spend on each figure.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Also measure the learning figures (A2C update, end-to-end training, policy step) on
    /// these backends, comma-separated (flex, ndarray, wgpu, wgpu-cpu); empty to skip.
    #[arg(long, default_value = "flex,ndarray", value_parser = parse_backends)]
    backends: Backends,
    /// Model for the learning figures.
    #[arg(long, default_value = "ours", value_parser = ModelKind::parse)]
    model: ModelKind,
    /// Print only the pixel checksum of COUNT fixed poses at 128² (compared with the wasm build).
    #[arg(long, value_name = "COUNT")]
    checksum: Option<u32>,
    /// Print only the optimiser figures (amsgrad_round_ms_*: W_ih's 12-step round, its gradient
    /// formed row by row or multiplied out) and exit.
    #[arg(long)]
    optimizer: bool,
    /// Print only the adaptive agent's cost ratios (training env step against a rounds one,
    /// evaluation episode against its θ_0's, each pair timed alternately) on the first of
    /// --backends, as JSON, and exit.
    #[arg(long)]
    adaptive: bool,
}

fn render_fps(worlds: &[Arc<World>], poses: &[(usize, Pose)], size: usize, seconds: f64) -> f64 {
    let mut frame = Frame::new(size);
    let start = Instant::now();
    let mut n = 0usize;
    while start.elapsed().as_secs_f64() < seconds {
        for &(w, p) in poses {
            render(
                &worlds[w].scene,
                &p.camera(),
                size,
                Channels::All,
                &mut frame,
            );
        }
        n += poses.len();
    }
    n as f64 / start.elapsed().as_secs_f64()
}

/// GFLOP/s of `[m, k] · [k, n]` on `device` (the median of `reps` products after one warm-up).
fn gemm_gflops(m: usize, k: usize, n: usize, reps: usize, device: &Device) -> f64 {
    let mut rng = Rng::new(1);
    let mut random = |r: usize, c: usize| {
        Tensor::<2>::from_data(
            TensorData::new((0..r * c).map(|_| rng.range(-1.0, 1.0)).collect(), [r, c]),
            device,
        )
    };
    let (a, b) = (random(m, k), random(k, n));
    let _ = a.clone().matmul(b.clone()).into_data();
    let times = (0..reps)
        .map(|_| {
            let t = Instant::now();
            let _ = a.clone().matmul(b.clone()).into_data();
            t.elapsed().as_secs_f64()
        })
        .collect();
    2.0 * (m * k * n) as f64 / median(times) / 1e9
}

/// One AMSGrad round of 12 steps on a [d_in × d_out] weight whose gradient is factored with
/// `rows` rows per step (ms, median of 3), formed row by row (`dense` false) or multiplied out.
fn amsgrad_round_ms(d_in: usize, d_out: usize, rows: usize, dense: bool) -> f64 {
    use spatial_nav::amsgrad::Gradient;
    let device = Device::flex();
    let mut rng = Rng::new(5);
    let n = 12 * rows;
    let mut random = |len: usize| -> Vec<f32> { (0..len).map(|_| rng.range(-1.0, 1.0)).collect() };
    let grad = Gradient::Factored {
        xt: random(d_in * n),
        g: random(n * d_out),
        offsets: (0..=12).map(|k| k * rows).collect(),
        d_in,
        d_out,
        scale: vec![1e-3; 12],
    };
    let mut layer = burn::nn::LinearConfig::new(d_in, d_out)
        .with_bias(false)
        .init(&device);
    let grads = [(layer.weight.id, grad)].into_iter().collect();
    let mut optim = Amsgrad::savn();
    optim.dense_rows_per_step = if dense { 0 } else { usize::MAX };
    let times = (0..4)
        .map(|_| {
            let t = Instant::now();
            layer = optim.step(1e-4, layer.clone(), &grads);
            t.elapsed().as_secs_f64() * 1e3
        })
        .skip(1)
        .collect();
    median(times)
}

/// W_ih's round of 12 steps at a non-adaptive episode's rows per step and an adaptive one's.
fn optimizer_figures(kind: ModelKind) -> Vec<(String, f64)> {
    [
        (6, false),
        (24, false),
        (24, true),
        (120, false),
        (120, true),
    ]
    .map(|(rows, dense)| {
        let form = if dense { "dense" } else { "factored" };
        (
            format!("amsgrad_round_ms_{rows}_rows_{form}"),
            amsgrad_round_ms(kind.lstm_input(), 2048, rows, dense),
        )
    })
    .into()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// A2C update time (12 envs x 30 steps), end-to-end training steps/s on 8 training scenes, and
/// one inference policy step (render + encoder + model, batch 1), on one backend.
fn learning_figures(
    backend: &str,
    kind: ModelKind,
    test_worlds: &[Arc<World>],
    test_ids: &[SceneId],
) -> Vec<(String, f64)> {
    let device = device_or_exit(backend);
    let words = WordVectors::builtin();
    let ad = device.clone().autodiff();
    let config = ModelConfig::new(kind, FEATURE_DIM, words.dim());
    let mut policy = Policy::new(config, 1, &ad);
    let mut optim = Amsgrad::savn();
    let mut rng = Rng::new(3);
    // A synthetic full-length update (12 × 30) under each rule.
    let mut update_ms = Vec::new();
    for rule in [UpdateRule::Mean, UpdateRule::Rounds] {
        let mut times = Vec::new();
        for k in 0..6 {
            let t = Instant::now();
            let (loss, tape) = synthetic_loss(&policy, 12, 30, words.dim(), &mut rng, &ad);
            policy = apply_update(policy, &mut optim, rule, loss, tape, 12, 1e-4).0;
            if k > 0 {
                times.push(t.elapsed().as_secs_f64() * 1000.0);
            }
        }
        update_ms.push(median(times));
    }
    // End to end: real episodes on 8 training scenes with a fresh encoder (features cached).
    let train_worlds = bench_training_worlds();
    let fresh_encoder = Encoder::new(&device);
    // The mean rule from an empty feature cache, 5 rounds of warm-up, then 15 timed ones; the
    // rounds rule is timed beside the adaptive rounds (`adaptive_figures`).
    let mean_steps_per_s = {
        let mut sampler = TrainingSampler::new(train_worlds.clone(), 5);
        let mut cache = FeatureCache::new(fresh_encoder.clone(), device.clone());
        let mut rng = Rng::new(4);
        let mut optim = Amsgrad::savn();
        let mut p = policy.clone();
        for _ in 0..5 {
            let (loss, tape, _) = a2c_loss(&p, &mut cache, &mut sampler, &words, &mut rng, 12, &ad);
            p = apply_update(p, &mut optim, UpdateRule::Mean, loss, tape, 12, 1e-4).0;
        }
        let t = Instant::now();
        let mut steps = 0;
        for _ in 0..15 {
            let (loss, tape, stats) =
                a2c_loss(&p, &mut cache, &mut sampler, &words, &mut rng, 12, &ad);
            p = apply_update(p, &mut optim, UpdateRule::Mean, loss, tape, 12, 1e-4).0;
            steps += stats.steps;
        }
        steps as f64 / t.elapsed().as_secs_f64()
    };
    let adaptive = adaptive_figures(&policy, &fresh_encoder, &train_worlds, &device);
    // The same end to end with A3C: 2 asynchronous workers of 6 episodes each (one per core).
    let a3c_steps_per_s = {
        use spatial_nav::a2c::{a3c_worker, A3cRecipe, A3cShared, A3cWorker};
        use std::sync::atomic::{AtomicBool, Ordering};
        let shared = std::sync::Mutex::new(A3cShared {
            policy: Some(policy.clone()),
            optim: Amsgrad::savn(),
            episodes: 0,
        });
        let stop = AtomicBool::new(false);
        let (sender, updates) = std::sync::mpsc::channel();
        std::thread::scope(|scope| {
            for w in 0..2u64 {
                let worker = A3cWorker {
                    cache: FeatureCache::new(fresh_encoder.clone(), device.clone()),
                    sampler: TrainingSampler::new(train_worlds.clone(), 7 + w),
                    rng: Rng::new(11 + w),
                    envs: 6,
                };
                let (sender, shared, stop, ad, words) =
                    (sender.clone(), &shared, &stop, &ad, &words);
                let recipe = A3cRecipe {
                    rule: UpdateRule::Mean,
                    lr: 1e-4,
                    curriculum_until: 0,
                    meta: SecondOrder::All,
                };
                scope.spawn(move || a3c_worker(worker, shared, stop, sender, words, &recipe, ad));
            }
            drop(sender);
            // Warm-up (each worker fills its own feature cache), then 30 timed updates.
            for _ in 0..10 {
                updates.recv().expect("an A3C update");
            }
            let t = Instant::now();
            let steps: usize = (0..30)
                .map(|_| updates.recv().expect("an A3C update").stats.steps)
                .sum();
            stop.store(true, Ordering::Relaxed);
            steps as f64 / t.elapsed().as_secs_f64()
        })
    };
    // Inference step: render 112x112, encode, one policy step, batch 1.
    let frozen = policy.valid();
    let encoder = Encoder::new(&device);
    let w = &test_worlds[0];
    let _ = test_ids;
    let mut frame = Frame::default();
    let mut recurrent = Recurrent::zeros(1, &device);
    let word = Tensor::<2>::from_data(
        TensorData::new(
            words
                .vector(spatial_nav::catalog::ObjectClass::Toaster)
                .to_vec(),
            [1, words.dim()],
        ),
        &device,
    );
    let cells = w.start_cells();
    // The whole step's time and each part's, so the page's step can be read:
    // [whole, render, encode, policy].
    let mut times: [Vec<f64>; 4] = Default::default();
    for k in 0..40 {
        let (col, row) = cells[k % cells.len()];
        let t = Instant::now();
        let x = observation_chw(
            &w.scene,
            Pose {
                col,
                row,
                heading: (k % 8) as u8,
                horizon: 0,
            },
            &mut frame,
        );
        let rendered = t.elapsed();
        let feats = encoder.features_of(&x, 1, &device);
        let encoded = t.elapsed();
        let f = Tensor::<3>::from_data(TensorData::new(feats, [1, 49, FEATURE_DIM]), &device);
        let out = frozen.step(f, word.clone(), &recurrent, None);
        let _ = out.logits.clone().into_data();
        recurrent = out.state;
        if k >= 5 {
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1000.0;
            let whole = t.elapsed();
            times[0].push(ms(whole));
            times[1].push(ms(rendered));
            times[2].push(ms(encoded - rendered));
            times[3].push(ms(whole - encoded));
        }
    }
    // The machine's matmul rate, and the training rate it would allow if every LSTM FLOP ran
    // at it: an upper bound, since it counts only the LSTM and no other work.
    let gemm_big = gemm_gflops(2048, 2048, 2048, 5, &device);
    let gemm_step = gemm_gflops(12, kind.lstm_input(), 2048, 21, &device);
    // The LSTM's per-step product [m × d_in]·[d_in × 2048] at 1, 12 and 72 rows: its time is
    // nearly flat in m while W_ih streams from memory (the machine's memory floor).
    let lstm_ms = |m: usize| {
        let gflops = gemm_gflops(m, kind.lstm_input(), 2048, 21, &device);
        2.0 * (m * kind.lstm_input() * 2048) as f64 / (gflops * 1e9) * 1e3
    };
    let lstm_products: Vec<(usize, f64)> = [1, 12, 72].map(|m| (m, lstm_ms(m))).into();
    let rounds = optimizer_figures(kind);
    let ceiling = gemm_big * 1e9 / kind.lstm_training_flops_per_step();
    let p = |s: &str| format!("{s}_{backend}");
    let mut figures = vec![
        (p("gemm_gflops_2048"), gemm_big),
        (p("gemm_gflops_12_rows"), gemm_step),
        (p("train_env_steps_per_s_ceiling"), ceiling),
        (p("a2c_update_ms"), update_ms[0]),
        (p("a2c_update_ms_rounds"), update_ms[1]),
        (p("train_env_steps_per_s"), mean_steps_per_s),
        (p("train_env_steps_per_s_a3c_2x6"), a3c_steps_per_s),
        (p("policy_step_ms"), median(times[0].clone())),
        (p("policy_step_render_ms"), median(times[1].clone())),
        (p("policy_step_encode_ms"), median(times[2].clone())),
        (p("policy_step_policy_ms"), median(times[3].clone())),
    ];
    figures.extend(adaptive.into_iter().map(|(name, v)| (p(name), v)));
    for (m, ms) in lstm_products {
        figures.push((p(&format!("lstm_product_ms_m{m}")), ms));
    }
    for (name, ms) in rounds {
        figures.push((p(&name), ms));
    }
    figures
}

/// The end-to-end figures' 8 training scenes: each room's scenes 1 and 2.
fn bench_training_worlds() -> Vec<Arc<World>> {
    SceneId::all_in(Split::Train)
        .into_iter()
        .filter(|id| id.index <= 2)
        .map(|id| Arc::new(World::generate(id)))
        .collect()
}

/// The adaptive agent's costs beside the non-adaptive ones they are held to (an adaptive
/// training env step at most 2.5× a rounds one; test-time adaptation adding at most 50% to an
/// evaluation episode), each pair timed alternately so that both sides of a ratio see the same
/// machine: measured minutes apart, a neighbour's load had moved the rounds figure by ±25%.
fn adaptive_figures(
    policy: &Policy,
    encoder: &Encoder,
    train_worlds: &[Arc<World>],
    device: &Device,
) -> Vec<(&'static str, f64)> {
    let words = WordVectors::builtin();
    let ad = device.clone().autodiff();
    // Training: rounds updates and adaptive rounds (docs/ADAPTIVE.md: episodes adapting as
    // they play, each one's meta-gradient through its inner steps, 12 steps per round), each
    // from `policy` with its own copy of one episode stream and its own feature cache.
    let mut rounds_update = {
        let mut p = Some(policy.clone());
        let mut sampler = TrainingSampler::new(train_worlds.to_vec(), 5);
        let mut cache = FeatureCache::new(encoder.clone(), device.clone());
        let (mut rng, mut optim) = (Rng::new(4), Amsgrad::savn());
        let (words, ad) = (&words, &ad);
        move || {
            let t = Instant::now();
            let q = p.take().expect("policy between updates");
            let (loss, tape, stats) =
                a2c_loss(&q, &mut cache, &mut sampler, words, &mut rng, 12, ad);
            p = Some(apply_update(q, &mut optim, UpdateRule::Rounds, loss, tape, 12, 1e-4).0);
            (stats.steps, t.elapsed().as_secs_f64())
        }
    };
    let mut adaptive_round = {
        let adaptation = spatial_nav::model::Adaptation::for_kind(policy.config.kind);
        let mut p = Some(policy.clone().with_adaptation(adaptation, 1));
        let mut sampler = TrainingSampler::new(train_worlds.to_vec(), 5);
        let mut cache = FeatureCache::new(encoder.clone(), device.clone());
        let (mut rng, mut optim) = (Rng::new(4), Amsgrad::savn());
        let settings = MetaSettings {
            alpha: adaptation.alpha,
            epsilon: META_EPSILON,
            second_order: SecondOrder::All,
        };
        let (words, ad) = (&words, &ad);
        move || {
            let t = Instant::now();
            let q = p.take().expect("policy between rounds");
            let frozen = q.valid();
            let (played, stats) = adaptive_rollout(
                &frozen,
                &mut cache,
                &mut sampler,
                words,
                &mut rng,
                12,
                device,
            );
            let metas = meta_gradients(&frozen, &played, settings, ad);
            let grads = meta_round_gradients(&metas, &parameter_shapes(&frozen));
            p = Some(optim.step(1e-4, q, &grads));
            (stats.steps, t.elapsed().as_secs_f64())
        }
    };
    // Warm-up (the feature caches fill), then 8 turns of two rounds updates and one adaptive
    // round (about equal time).
    for _ in 0..5 {
        rounds_update();
    }
    for _ in 0..2 {
        adaptive_round();
    }
    let (mut plain, mut adapted) = ((0usize, 0.0f64), (0usize, 0.0f64));
    let mut turn_ratios = Vec::new();
    for _ in 0..8 {
        let (s1, t1) = rounds_update();
        let (s2, t2) = rounds_update();
        let (sa, ta) = adaptive_round();
        turn_ratios.push((ta / sa as f64) / ((t1 + t2) / (s1 + s2) as f64));
        plain = (plain.0 + s1 + s2, plain.1 + t1 + t2);
        adapted = (adapted.0 + sa, adapted.1 + ta);
    }
    let rate = |(steps, secs): (usize, f64)| steps as f64 / secs;
    // Evaluation with and without test-time adaptation: the shipped encoder and ours-adaptive
    // (adapting, and at its θ_0), on the first 100 test episodes in batches of 25, features
    // cached by a first adapting pass; then 3 turns of θ_0 and adapting.
    use spatial_nav::artifacts::{load_encoder, load_policy, Manifest};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/weights");
    let read = |name: &str| {
        let m = Manifest::from_json(
            &std::fs::read_to_string(dir.join(format!("{name}.json")))
                .unwrap_or_else(|e| panic!("{name}.json: {e}")),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let b = std::fs::read(dir.join(format!("{name}.bpk")))
            .unwrap_or_else(|e| panic!("{name}.bpk: {e}"));
        (m, b)
    };
    let (em, eb) = read("encoder");
    let (pm, pb) = read("ours-adaptive");
    let shipped = load_policy(&pm, &pb, None, words.id(), device).unwrap_or_else(|e| panic!("{e}"));
    let set = fixed_set(Split::Test).unwrap_or_else(|e| panic!("{e}"));
    let episodes: Vec<_> = set.episodes.iter().take(100).cloned().collect();
    let worlds: std::collections::HashMap<SceneId, Arc<World>> = episodes
        .iter()
        .map(|e| (e.scene, Arc::new(World::generate(e.scene))))
        .collect();
    let mut cache = FeatureCache::new(
        load_encoder(&em, &eb, device).unwrap_or_else(|e| panic!("{e}")),
        device.clone(),
    );
    // One pass: (seconds, env steps).
    let mut run = |adapt: bool| {
        let t = Instant::now();
        let played = spatial_nav::rollout::run_policy_episodes(
            &shipped,
            adapt,
            &mut cache,
            &words,
            &worlds,
            &episodes,
            0,
            0,
            25,
            device,
            |_| {},
        );
        let steps: usize = played.iter().map(|(_, actions)| actions.len()).sum();
        (t.elapsed().as_secs_f64(), steps)
    };
    run(true);
    let (mut theta0, mut adapting) = ((0.0f64, 0usize), (0.0f64, 0usize));
    for _ in 0..3 {
        let (t0, s0) = run(false);
        let (ta, sa) = run(true);
        theta0 = (theta0.0 + t0, theta0.1 + s0);
        adapting = (adapting.0 + ta, adapting.1 + sa);
    }
    let per_episode = |secs: f64| secs * 1000.0 / (3 * episodes.len()) as f64;
    let per_episode_steps = |steps: usize| steps as f64 / (3 * episodes.len()) as f64;
    vec![
        ("train_env_steps_per_s_rounds", rate(plain)),
        ("adaptive_train_env_steps_per_s", rate(adapted)),
        (
            "adaptive_train_step_cost_ratio",
            rate(plain) / rate(adapted),
        ),
        (
            "adaptive_train_step_cost_ratio_min",
            turn_ratios.iter().copied().fold(f64::INFINITY, f64::min),
        ),
        (
            "adaptive_train_step_cost_ratio_max",
            turn_ratios.iter().copied().fold(0.0, f64::max),
        ),
        ("eval_ms_per_episode", per_episode(theta0.0)),
        ("adaptive_eval_ms_per_episode", per_episode(adapting.0)),
        ("adaptive_eval_episode_cost_ratio", adapting.0 / theta0.0),
        ("eval_steps_per_episode", per_episode_steps(theta0.1)),
        (
            "adaptive_eval_steps_per_episode",
            per_episode_steps(adapting.1),
        ),
    ]
}

/// `--backends`: the comma-separated backends, each one of `BACKENDS` (none: skip).
#[derive(Clone, Debug)]
struct Backends(Vec<String>);

fn parse_backends(s: &str) -> Result<Backends, String> {
    let names: Vec<String> = s
        .split(',')
        .filter(|b| !b.is_empty())
        .map(String::from)
        .collect();
    match names.iter().find(|b| !BACKENDS.contains(&b.as_str())) {
        Some(bad) => Err(format!(
            "unknown backend '{bad}' (expected one of {})",
            BACKENDS.join(", ")
        )),
        None => Ok(Backends(names)),
    }
}

fn main() {
    let args = Args::parse();
    if let Some(count) = args.checksum {
        let worlds = checksum_worlds();
        println!(
            "{}",
            render_checksum(&worlds, &checksum_poses(&worlds, count as usize), 128)
        );
        return;
    }
    if args.optimizer {
        for (name, ms) in optimizer_figures(args.model) {
            println!("{name} {ms:.1}");
        }
        return;
    }
    if args.adaptive {
        let backend = args.backends.0.first().map_or("flex", String::as_str);
        let device = device_or_exit(backend);
        let words = WordVectors::builtin();
        let config = ModelConfig::new(args.model, FEATURE_DIM, words.dim());
        let policy = Policy::new(config, 1, &device.clone().autodiff());
        let figures: BTreeMap<String, f64> = adaptive_figures(
            &policy,
            &Encoder::new(&device),
            &bench_training_worlds(),
            &device,
        )
        .into_iter()
        .map(|(name, v)| (format!("{name}_{backend}"), v))
        .collect();
        print_figures(&figures, args.json.as_deref());
        return;
    }
    let ids = SceneId::all_in(Split::Test);
    eprintln!("building {} test scenes...", ids.len());
    let worlds: Vec<Arc<World>> = ids
        .iter()
        .map(|&id| Arc::new(World::generate(id)))
        .collect();
    let poses = checksum_poses(&worlds, 2000);
    let mut figures: BTreeMap<&str, f64> = BTreeMap::new();
    figures.insert(
        "render_fps_128",
        render_fps(&worlds, &poses, 128, args.seconds),
    );
    eprintln!("render_fps_128 {:.0}", figures["render_fps_128"]);
    figures.insert(
        "render_fps_300",
        render_fps(&worlds, &poses, 300, args.seconds),
    );
    eprintln!("render_fps_300 {:.0}", figures["render_fps_300"]);

    // Environment steps with random actions, rendering 128² RGB observations.
    let set = fixed_set(Split::Test).expect("committed test set");
    let mut rng = Rng::new(5);
    let start = Instant::now();
    let mut steps = 0usize;
    let mut k = 0usize;
    while start.elapsed().as_secs_f64() < args.seconds {
        let ep = &set.episodes[k % set.episodes.len()];
        k += 1;
        let w = &worlds[ids.iter().position(|&i| i == ep.scene).expect("test scene")];
        let mut env = Env::new(
            w.clone(),
            EnvConfig {
                frame_size: 128,
                training: true,
            },
        );
        env.reset(ep).expect("valid episode");
        loop {
            // Done is excluded so episodes run to the cap: this measures stepping, not resets.
            let a = Action::ALL[rng.below(5)];
            steps += 1;
            let s = env.step(a).expect("step");
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    figures.insert(
        "env_steps_per_s",
        steps as f64 / start.elapsed().as_secs_f64(),
    );
    eprintln!("env_steps_per_s {:.0}", figures["env_steps_per_s"]);

    // BFS: distance field of one episode's target over its scene's pose graph.
    let start = Instant::now();
    let mut n = 0usize;
    let mut oracle = OracleAgent::default();
    while start.elapsed().as_secs_f64() < args.seconds {
        let ep = &set.episodes[n % set.episodes.len()];
        let w = &worlds[ids.iter().position(|&i| i == ep.scene).expect("test scene")];
        spatial_nav::agents::Agent::begin(&mut oracle, w, ep, 0);
        n += 1;
    }
    figures.insert(
        "bfs_ms_per_episode",
        1000.0 * start.elapsed().as_secs_f64() / n as f64,
    );
    eprintln!("bfs_ms_per_episode {:.3}", figures["bfs_ms_per_episode"]);

    // Whole-scene build (generation + pose graph + visibility renders), for reference.
    let start = Instant::now();
    for &id in ids.iter().take(8) {
        let _ = World::generate(id);
    }
    figures.insert(
        "world_build_ms",
        1000.0 * start.elapsed().as_secs_f64() / 8.0,
    );
    eprintln!("world_build_ms {:.1}", figures["world_build_ms"]);

    let mut figures: BTreeMap<String, f64> = figures
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    for backend in &args.backends.0 {
        for (name, value) in learning_figures(backend, args.model, &worlds, &ids) {
            eprintln!("{name} {value:.2}");
            figures.insert(name, value);
        }
    }
    print_figures(&figures, args.json.as_deref());
}

/// The device of `backend`, or its error on stderr and exit status 2 (a missing adapter).
fn device_or_exit(backend: &str) -> Device {
    backend_device(backend).unwrap_or_else(|e| {
        eprintln!("bench: {e}");
        std::process::exit(2)
    })
}

/// The figures as JSON on stdout, and into `json` when given.
fn print_figures(figures: &BTreeMap<String, f64>, json: Option<&std::path::Path>) {
    let text = serde_json::to_string_pretty(figures).expect("figures serialise");
    println!("{text}");
    if let Some(path) = json {
        std::fs::write(path, text + "\n")
            .unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    }
}
