//! SAVN's optimiser, Adam with AMSGrad (β 0.9, 0.999; ε 1e-3), as burn's `AdamConfig` computes
//! it, with its state kept here so that a round's k per-episode steps run as one pass over the
//! parameters. Native only (rayon).
//!
//! Why not burn's `ModuleOptimizer`: its step takes one dense gradient per parameter. A round of
//! the paper's runner takes 12 steps, one per episode, and the 12 per-episode gradients of
//! W_ih (3136 × 2048) materialised would be 12 × 25.7 MB written, read back and normalised: that
//! took 0.8 s of a round. Here a weight's round gradient stays factored, g_e = Xₑᵀ·Gₑ (the tape's
//! rows of episode e), and each row of the parameter computes its 12 gradient rows and takes its
//! 12 steps while it is in cache. The clipping norms come from the Gram form
//! ‖Xₑᵀ·Gₑ‖² = Σ_{r,r'∈e} (x_r·x_r')(g_r·g_r'), without forming the gradient. With many
//! rows per step (an adaptive episode's meta-gradient has about five times a plain episode's),
//! the rows no longer fit in cache and one blocked product per step into a reused buffer is
//! faster ([`DENSE_ROWS_PER_STEP`] picks).

pub use crate::tape::Gradient;
use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::prelude::*;
use burn::tensor::TensorData;
use rayon::prelude::*;
use std::collections::HashMap;

/// One parameter's moments (burn's `AdaptiveMomentumState` with AMSGrad's v_max).
#[derive(Clone, Debug, PartialEq)]
struct Moments {
    time: u64,
    m1: Vec<f32>,
    m2: Vec<f32>,
    max2: Vec<f32>,
}

/// AMSGrad with its state per parameter, in the policy's visiting order.
#[derive(Clone, Debug)]
pub struct Amsgrad {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    /// A factored weight gradient with at least this many rows per step on average is
    /// multiplied out into dense per-step gradients first (one blocked product each); with fewer,
    /// each parameter row forms its own ([`DENSE_ROWS_PER_STEP`]).
    pub dense_rows_per_step: usize,
    states: Vec<Option<Moments>>,
    scratch: Scratch,
}

/// The buffer a multiplied-out round gradient is written into, kept between rounds (hundreds
/// of megabytes for W_ih: allocated afresh each round, its page faults cost a tenth of the
/// round). A clone starts empty.
#[derive(Debug, Default)]
struct Scratch(Vec<f32>);

impl Clone for Scratch {
    fn clone(&self) -> Scratch {
        Scratch::default()
    }
}

/// Rows per step from which multiplying a factored gradient out pays: forming each parameter
/// row from the factors streams all of G once per row, which a blocked product does once.
/// Measured by `bench --optimizer` (ours' W_ih, 12 steps; 2026-12-17, nothing else running):
/// row by row 151 ms at 24 rows per step (a non-adaptive episode) against 176 multiplied out;
/// 672 against 240 at 120 (an adaptive episode's meta-gradient, whose replays at θ_k ± εv,
/// ± 2εv add 4 rows per step of each adapted window).
pub const DENSE_ROWS_PER_STEP: usize = 32;

/// The header of a saved state.
const MAGIC: &[u8; 12] = b"SNAMSGRAD001";

impl Amsgrad {
    /// SAVN's settings: β 0.9 and 0.999, ε 1e-3.
    pub fn savn() -> Amsgrad {
        Amsgrad {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-3,
            dense_rows_per_step: DENSE_ROWS_PER_STEP,
            states: Vec::new(),
            scratch: Scratch::default(),
        }
    }

    /// Steps taken so far by the first parameter (all advance together).
    pub fn time(&self) -> u64 {
        self.states
            .iter()
            .flatten()
            .map(|m| m.time)
            .next()
            .unwrap_or(0)
    }

    /// Applies `grads` (by parameter id) to `policy`: each parameter takes its gradient's steps
    /// in sequence at learning rate `lr`. Parameters without a gradient are left alone.
    pub fn step<M: Module>(&mut self, lr: f64, module: M, grads: &HashMap<ParamId, Gradient>) -> M {
        let mut mapper = Apply {
            optim: self,
            grads,
            lr: lr as f32,
            index: 0,
        };
        module.map(&mut mapper)
    }

    fn update(&mut self, index: usize, lr: f32, param: &mut [f32], grad: &Gradient) {
        if self.states.len() <= index {
            self.states.resize(index + 1, None);
        }
        let len = param.len();
        let fresh = self.states[index].is_none();
        let state = self.states[index].get_or_insert_with(|| Moments {
            time: 0,
            m1: vec![0.0; len],
            m2: vec![0.0; len],
            max2: vec![0.0; len],
        });
        assert_eq!(state.m1.len(), len, "optimizer state of another parameter");
        let (b1, b2) = (self.beta_1, self.beta_2);
        let steps = grad.steps();
        // Per step: (combined bias correction, ε with its correction), as burn's Adam.
        let corrections: Vec<(f32, f32)> = (1..=steps as u64)
            .map(|k| {
                let t = (state.time + k) as i32;
                let bias_correction2_sqrt = (1.0 - b2.powi(t)).sqrt();
                (
                    bias_correction2_sqrt / (1.0 - b1.powi(t)),
                    self.epsilon * bias_correction2_sqrt,
                )
            })
            .collect();
        let kernel = Kernel {
            b1,
            b2,
            lr,
            fresh,
            corrections: &corrections,
        };
        let Moments { m1, m2, max2, .. } = state;
        let avx2 = has_avx2();
        let scratch = &mut self.scratch.0;
        let dense = multiplied_out(grad, self.dense_rows_per_step, scratch);
        match dense.as_ref().unwrap_or(grad) {
            Gradient::Stacked { values, steps } => {
                assert_eq!(values.len(), steps * len, "gradient of another size");
                const CHUNK: usize = 1 << 12;
                param
                    .par_chunks_mut(CHUNK)
                    .zip(m1.par_chunks_mut(CHUNK))
                    .zip(m2.par_chunks_mut(CHUNK))
                    .zip(max2.par_chunks_mut(CHUNK))
                    .enumerate()
                    .for_each(|(c, (((p, m1), m2), max2))| {
                        let start = c * CHUNK;
                        #[cfg(target_arch = "x86_64")]
                        if avx2 {
                            // SAFETY: the CPU has AVX2 (checked above).
                            unsafe {
                                stacked_steps_avx2(&kernel, (p, m1, m2, max2), values, len, start)
                            };
                            return;
                        }
                        stacked_steps(&kernel, p, m1, m2, max2, values, len, start);
                    });
            }
            Gradient::Factored {
                xt,
                g,
                offsets,
                d_in,
                d_out,
                scale,
            } => {
                assert_eq!(d_in * d_out, len, "gradient of another size");
                let n = offsets[offsets.len() - 1];
                let d_out = *d_out;
                param
                    .par_chunks_mut(d_out)
                    .zip(m1.par_chunks_mut(d_out))
                    .zip(m2.par_chunks_mut(d_out))
                    .zip(max2.par_chunks_mut(d_out))
                    .enumerate()
                    .for_each_init(
                        || vec![0.0f32; d_out],
                        |row, (i, (((p, m1), m2), max2))| {
                            let rows = FactoredRows {
                                x: &xt[i * n..(i + 1) * n],
                                g,
                                offsets,
                                scale,
                                d_out,
                            };
                            #[cfg(target_arch = "x86_64")]
                            if avx2 {
                                // SAFETY: the CPU has AVX2 (checked above).
                                unsafe {
                                    factored_steps_avx2(&rows, &kernel, (p, m1, m2, max2), row)
                                };
                                return;
                            }
                            rows.steps::<false>(&kernel, p, m1, m2, max2, row);
                        },
                    );
            }
        }
        state.time += steps as u64;
        if let Some(Gradient::Stacked { values, .. }) = dense {
            *scratch = values;
        }
    }

    /// The state as bytes (written atomically with each checkpoint).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend((self.states.len() as u64).to_le_bytes());
        for s in &self.states {
            match s {
                None => out.push(0),
                Some(m) => {
                    out.push(1);
                    out.extend(m.time.to_le_bytes());
                    out.extend((m.m1.len() as u64).to_le_bytes());
                    for v in [&m.m1, &m.m2, &m.max2] {
                        for x in v.iter() {
                            out.extend(x.to_le_bytes());
                        }
                    }
                }
            }
        }
        out
    }

    /// Reads a state written by [`Amsgrad::to_bytes`] for `module`; refuses bytes that are not
    /// one, or whose parameters differ from the module's in number or size (before allocating
    /// anything a size field claims).
    pub fn from_bytes<M: Module>(&self, bytes: &[u8], module: &M) -> Result<Amsgrad, String> {
        let sizes = parameter_sizes(module);
        let mut rest = bytes
            .strip_prefix(MAGIC.as_slice())
            .ok_or("not an optimizer state of this version (bad header)")?;
        let mut take = |n: usize| -> Result<&[u8], String> {
            if rest.len() < n {
                return Err("optimizer state is truncated".into());
            }
            let (head, tail) = rest.split_at(n);
            rest = tail;
            Ok(head)
        };
        let u64_at = |b: &[u8]| u64::from_le_bytes(b.try_into().expect("8 bytes"));
        let count = u64_at(take(8)?);
        if count as usize != sizes.len() {
            return Err(format!(
                "optimizer state has {count} parameters, the policy {}",
                sizes.len()
            ));
        }
        let mut states = Vec::with_capacity(sizes.len());
        for (k, &size) in sizes.iter().enumerate() {
            match take(1)?[0] {
                0 => states.push(None),
                1 => {
                    let time = u64_at(take(8)?);
                    let len = u64_at(take(8)?);
                    if len != size as u64 {
                        return Err(format!(
                            "optimizer state of parameter {k} has {len} values, the policy's {size}"
                        ));
                    }
                    let mut floats = || -> Result<Vec<f32>, String> {
                        Ok(take(4 * size)?
                            .chunks_exact(4)
                            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                            .collect())
                    };
                    let (m1, m2, max2) = (floats()?, floats()?, floats()?);
                    states.push(Some(Moments { time, m1, m2, max2 }));
                }
                other => return Err(format!("bad optimizer state tag {other}")),
            }
        }
        if !rest.is_empty() {
            return Err(format!(
                "optimizer state has {} bytes after its end",
                rest.len()
            ));
        }
        // Only the settings come from `self`: cloning it would copy a state about to be replaced.
        Ok(Amsgrad {
            beta_1: self.beta_1,
            beta_2: self.beta_2,
            epsilon: self.epsilon,
            dense_rows_per_step: self.dense_rows_per_step,
            states,
            scratch: Scratch::default(),
        })
    }
}

/// A factored gradient with at least `min_rows` rows per step, as dense stacked per-step
/// gradients (step k: scale_k · X_kᵀ·G_k, one blocked matrix product each) written into
/// `buffer`'s allocation (taken, to be put back after the steps); `None`, leaving `buffer` as it
/// is, for any other gradient.
fn multiplied_out(grad: &Gradient, min_rows: usize, buffer: &mut Vec<f32>) -> Option<Gradient> {
    let Gradient::Factored {
        xt,
        g,
        offsets,
        d_in,
        d_out,
        scale,
    } = grad
    else {
        return None;
    };
    let (steps, n) = (offsets.len() - 1, offsets[offsets.len() - 1]);
    if n < min_rows.saturating_mul(steps) {
        return None;
    }
    let (d_in, d_out) = (*d_in, *d_out);
    let len = d_in * d_out;
    let mut buffer = std::mem::take(buffer);
    buffer.clear();
    buffer.resize(steps * len, 0.0);
    for ((w, dst), &scale) in offsets.windows(2).zip(buffer.chunks_mut(len)).zip(scale) {
        let rows = w[1] - w[0];
        if rows == 0 {
            continue;
        }
        // SAFETY: dst is d_in × d_out (row stride d_out); the left factor is columns
        // w[0]..w[1] of xt, d_in × n (row stride n); the right is rows w[0]..w[1] of g,
        // n × d_out (row stride d_out): every index the product reads or writes is in bounds.
        unsafe {
            gemm::gemm(
                d_in,
                d_out,
                rows,
                dst.as_mut_ptr(),
                1,
                d_out as isize,
                false,
                xt.as_ptr().add(w[0]),
                1,
                n as isize,
                g.as_ptr().add(w[0] * d_out),
                1,
                d_out as isize,
                0.0,
                scale,
                false,
                false,
                false,
                gemm::Parallelism::Rayon(0),
            );
        }
    }
    Some(Gradient::Stacked {
        values: buffer,
        steps,
    })
}

/// The arithmetic of one AMSGrad step on a slice, as burn's Adam with amsgrad.
struct Kernel<'a> {
    b1: f32,
    b2: f32,
    lr: f32,
    /// The state is new: v_max starts as the first step's v (burn's first step).
    fresh: bool,
    corrections: &'a [(f32, f32)],
}

/// Whether the CPU has AVX2 (the native build targets plain x86-64, whose SSE2 loops ran a
/// round's steps at under half the speed).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `FactoredRows::steps` compiled for AVX2 (its inlined loops vectorise 8 wide).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn factored_steps_avx2(
    rows: &FactoredRows,
    kernel: &Kernel,
    arrays: (&mut [f32], &mut [f32], &mut [f32], &mut [f32]),
    row: &mut [f32],
) {
    let (p, m1, m2, max2) = arrays;
    rows.steps::<true>(kernel, p, m1, m2, max2, row)
}

/// `Kernel::step` over stacked gradients, compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn stacked_steps_avx2(
    kernel: &Kernel,
    arrays: (&mut [f32], &mut [f32], &mut [f32], &mut [f32]),
    values: &[f32],
    len: usize,
    start: usize,
) {
    let (p, m1, m2, max2) = arrays;
    stacked_steps(kernel, p, m1, m2, max2, values, len, start)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn stacked_steps(
    kernel: &Kernel,
    p: &mut [f32],
    m1: &mut [f32],
    m2: &mut [f32],
    max2: &mut [f32],
    values: &[f32],
    len: usize,
    start: usize,
) {
    kernel.steps(p, m1, m2, max2, values, len, start);
}

/// One parameter row's factored gradients: step k's row is Σ_{r ∈ k} scale_k · x_r · g_r.
struct FactoredRows<'a> {
    /// This row's entry of every input row (a row of Xᵀ).
    x: &'a [f32],
    g: &'a [f32],
    offsets: &'a [usize],
    scale: &'a [f32],
    d_out: usize,
}

impl FactoredRows<'_> {
    /// Forms each step's gradient row in `row` and takes the step on the parameter row
    /// (`FMA`: accumulate with fused multiply-adds, only where the CPU has them).
    #[inline(always)]
    fn steps<const FMA: bool>(
        &self,
        kernel: &Kernel,
        p: &mut [f32],
        m1: &mut [f32],
        m2: &mut [f32],
        max2: &mut [f32],
        row: &mut [f32],
    ) {
        // Step by step, so that the row's four arrays and its gradient stay in L1 (forming all
        // 12 gradient rows first and stepping them in registers measured 2× slower).
        let d = self.d_out;
        for (k, w) in self.offsets.windows(2).enumerate() {
            row.iter_mut().for_each(|v| *v = 0.0);
            for r in w[0]..w[1] {
                let a = self.x[r] * self.scale[k];
                for (v, &q) in row.iter_mut().zip(&self.g[r * d..(r + 1) * d]) {
                    *v = if FMA { a.mul_add(q, *v) } else { *v + a * q };
                }
            }
            kernel.step(k, p, m1, m2, max2, row);
        }
    }
}

/// Lanes the multi-step kernel keeps in registers at once.
const LANES: usize = 8;

impl Kernel<'_> {
    /// Every step of `corrections` on the slices, step k's gradient at `grads[k·stride + start
    /// + j]`: each group of `LANES` values loads its moments once, takes all the steps in
    /// registers, and stores them once (the same arithmetic, in the same order, as k calls of
    /// [`Kernel::step`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn steps(
        &self,
        p: &mut [f32],
        m1: &mut [f32],
        m2: &mut [f32],
        max2: &mut [f32],
        grads: &[f32],
        stride: usize,
        start: usize,
    ) {
        let len = p.len();
        let whole = len - len % LANES;
        let (b1, b2, lr) = (self.b1, self.b2, self.lr);
        for j in (0..whole).step_by(LANES) {
            let mut a: [f32; LANES] = m1[j..j + LANES].try_into().expect("lanes");
            let mut b: [f32; LANES] = m2[j..j + LANES].try_into().expect("lanes");
            let mut mx: [f32; LANES] = max2[j..j + LANES].try_into().expect("lanes");
            let mut q: [f32; LANES] = p[j..j + LANES].try_into().expect("lanes");
            for (k, &(combined, eps)) in self.corrections.iter().enumerate() {
                let at = k * stride + start + j;
                let g: &[f32; LANES] = grads[at..at + LANES].try_into().expect("lanes");
                let first = self.fresh && k == 0;
                for l in 0..LANES {
                    a[l] = a[l] * b1 + g[l] * (1.0 - b1);
                    b[l] = b[l] * b2 + g[l] * g[l] * (1.0 - b2);
                    mx[l] = if first { b[l] } else { mx[l].max(b[l]) };
                    q[l] -= a[l] * combined / (mx[l].sqrt() + eps) * lr;
                }
            }
            m1[j..j + LANES].copy_from_slice(&a);
            m2[j..j + LANES].copy_from_slice(&b);
            max2[j..j + LANES].copy_from_slice(&mx);
            p[j..j + LANES].copy_from_slice(&q);
        }
        for k in 0..self.corrections.len() {
            let at = k * stride + start;
            self.step(
                k,
                &mut p[whole..],
                &mut m1[whole..],
                &mut m2[whole..],
                &mut max2[whole..],
                &grads[at + whole..at + len],
            );
        }
    }

    #[inline(always)]
    fn step(
        &self,
        k: usize,
        p: &mut [f32],
        m1: &mut [f32],
        m2: &mut [f32],
        max2: &mut [f32],
        g: &[f32],
    ) {
        let (b1, b2) = (self.b1, self.b2);
        let (combined, eps) = self.corrections[k];
        // Branch-free, bounds-check-free loops, so that they vectorise.
        for ((m1, m2), &g) in m1.iter_mut().zip(m2.iter_mut()).zip(g) {
            *m1 = *m1 * b1 + g * (1.0 - b1);
            *m2 = *m2 * b2 + g * g * (1.0 - b2);
        }
        if self.fresh && k == 0 {
            max2.copy_from_slice(m2);
        } else {
            for (max2, &m2) in max2.iter_mut().zip(m2.iter()) {
                *max2 = max2.max(m2);
            }
        }
        for ((p, &m1), &max2) in p.iter_mut().zip(m1.iter()).zip(max2.iter()) {
            *p -= m1 * combined / (max2.sqrt() + eps) * self.lr;
        }
    }
}

/// Every float parameter's number of values, in visiting order.
pub fn parameter_sizes<M: Module>(module: &M) -> Vec<usize> {
    struct Sizes(Vec<usize>);
    impl ModuleVisitor for Sizes {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            self.0.push(p.val().shape().num_elements());
        }
    }
    let mut s = Sizes(Vec::new());
    module.visit(&mut s);
    s.0
}

struct Apply<'a> {
    optim: &'a mut Amsgrad,
    grads: &'a HashMap<ParamId, Gradient>,
    lr: f32,
    index: usize,
}

impl ModuleMapper for Apply<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let index = self.index;
        self.index += 1;
        let Some(grad) = self.grads.get(&param.id) else {
            return param;
        };
        let (optim, lr) = (&mut *self.optim, self.lr);
        param.map(|t| {
            let device = t.device();
            let shape = t.shape();
            let tracked = t.is_require_grad();
            let mut values = t
                .inner()
                .into_data()
                .try_into_vec::<f32>()
                .expect("f32 parameter");
            optim.update(index, lr, &mut values, grad);
            let t = Tensor::<D>::from_data(TensorData::new(values, shape), &device);
            if tracked {
                t.require_grad()
            } else {
                t
            }
        })
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};

    /// A [3 → 11] linear map: its rows span one 8-lane group and a remainder of 3.
    const D_IN: usize = 3;
    const D_OUT: usize = 11;

    fn device() -> Device {
        Device::flex().autodiff()
    }

    fn params(net: &Linear) -> Vec<f32> {
        let mut v: Vec<f32> = net.weight.val().into_data().try_into_vec().unwrap();
        v.extend(
            net.bias
                .as_ref()
                .unwrap()
                .val()
                .into_data()
                .try_into_vec::<f32>()
                .unwrap(),
        );
        v
    }

    fn burns() -> ModuleOptimizer {
        AdamConfig::new()
            .with_epsilon(1e-3)
            .with_amsgrad(true)
            .init()
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-6 * (1.0 + y.abs()),
                "{what} [{i}]: {x} vs {y}"
            );
        }
    }

    /// One step of burn's Adam with the dense gradients (w [D_IN × D_OUT], b [D_OUT]).
    fn burn_step(net: Linear, optim: &mut ModuleOptimizer, w: &[f32], b: &[f32]) -> Linear {
        let d = device();
        let mut g = GradientsParams::new();
        g.register(
            net.weight.id,
            Tensor::<2>::from_data(TensorData::new(w.to_vec(), [D_IN, D_OUT]), &d).inner(),
        );
        g.register(
            net.bias.as_ref().unwrap().id,
            Tensor::<1>::from_data(TensorData::new(b.to_vec(), [D_OUT]), &d).inner(),
        );
        optim.step(1e-2, net, g)
    }

    /// A round of `k` episodes on the [D_IN → D_OUT] linear map: the factored weight gradient (rows
    /// `x`, `g` grouped by `offsets`), the stacked bias gradients, and the dense per-step
    /// weight gradients they stand for.
    #[allow(clippy::type_complexity)]
    fn round(
        rng: &mut Rng,
        counts: &[usize],
        scale: f32,
    ) -> (Vec<f32>, Vec<f32>, Vec<usize>, Vec<Vec<f32>>, Vec<Vec<f32>>) {
        let n: usize = counts.iter().sum();
        let x: Vec<f32> = (0..n * D_IN).map(|_| rng.range(-1.0, 1.0)).collect();
        let g: Vec<f32> = (0..n * D_OUT)
            .map(|_| scale * rng.range(-1.0, 1.0))
            .collect();
        let mut offsets = vec![0];
        for c in counts {
            offsets.push(offsets.last().unwrap() + c);
        }
        let mut dense_w = Vec::new();
        let mut dense_b = Vec::new();
        for w in offsets.windows(2) {
            let mut dw = vec![0.0f32; D_IN * D_OUT];
            let mut db = vec![0.0f32; D_OUT];
            for r in w[0]..w[1] {
                for i in 0..D_IN {
                    for j in 0..D_OUT {
                        dw[i * D_OUT + j] += x[r * D_IN + i] * g[r * D_OUT + j];
                    }
                }
                for j in 0..D_OUT {
                    db[j] += g[r * D_OUT + j];
                }
            }
            dense_w.push(dw);
            dense_b.push(db);
        }
        let mut xt = vec![0.0f32; D_IN * n];
        for r in 0..n {
            for i in 0..D_IN {
                xt[i * n + r] = x[r * D_IN + i];
            }
        }
        (xt, g, offsets, dense_w, dense_b)
    }

    /// k fused sequential steps (a round: factored weight gradient, stacked bias gradients)
    /// equal k separate AMSGrad steps of burn's Adam, one per episode, over two rounds, with the
    /// factored gradient formed row by row and multiplied out; the clipping norms of the
    /// factored form equal the dense gradients' norms.
    #[test]
    fn twelve_fused_sequential_steps_equal_twelve_separate_amsgrad_steps() {
        for dense_rows_per_step in [usize::MAX, 0] {
            fused_steps_equal_separate_steps(dense_rows_per_step);
        }
    }

    fn fused_steps_equal_separate_steps(dense_rows_per_step: usize) {
        let d = device();
        let start = LinearConfig::new(D_IN, D_OUT).init(&d);
        let mut rng = Rng::new(11);
        let (mut ours, mut reference) = (Amsgrad::savn(), burns());
        ours.dense_rows_per_step = dense_rows_per_step;
        let (mut a, mut b) = (start.clone(), start.clone());
        for round_index in 0..2 {
            // Episodes of 1 to 4 rows and one with none; a larger scale in the second round, so
            // that v_max differs from v.
            let counts = [2, 1, 4, 3, 0, 1, 2, 4, 1, 3, 2, 1];
            let scale = if round_index == 0 { 0.3 } else { 4.0 };
            let (xt, g, offsets, dense_w, dense_b) = round(&mut rng, &counts, scale);
            let factored = Gradient::Factored {
                xt,
                g,
                offsets,
                d_in: D_IN,
                d_out: D_OUT,
                scale: vec![1.0; 12],
            };
            let norms = factored.squared_norms();
            for (n, w) in norms.iter().zip(&dense_w) {
                let dense: f64 = w.iter().map(|&v| v as f64 * v as f64).sum();
                assert!((n - dense).abs() <= 1e-9 + 1e-6 * dense, "{n} vs {dense}");
            }
            let grads: HashMap<ParamId, Gradient> = [
                (a.weight.id, factored),
                (
                    a.bias.as_ref().unwrap().id,
                    Gradient::Stacked {
                        values: dense_b.concat(),
                        steps: 12,
                    },
                ),
            ]
            .into_iter()
            .collect();
            a = ours.step(1e-2, a, &grads);
            for (w, bias) in dense_w.iter().zip(&dense_b) {
                b = burn_step(b, &mut reference, w, bias);
            }
        }
        assert_ne!(params(&a), params(&start), "the steps moved the parameters");
        close(&params(&a), &params(&b), "fused vs burn's Adam");
        assert_eq!(ours.time(), 24);
    }

    /// The state survives bytes: saved, loaded and continued, it gives what an uninterrupted
    /// run gives; bytes of another shape or cut short are refused with a message.
    #[test]
    fn a_saved_state_continues_exactly_and_bad_bytes_are_refused() {
        let d = device();
        let start = LinearConfig::new(D_IN, D_OUT).init(&d);
        let mut rng = Rng::new(5);
        let steps: Vec<HashMap<ParamId, Gradient>> = (0..4)
            .map(|_| {
                [
                    (
                        start.weight.id,
                        Gradient::Stacked {
                            values: (0..D_IN * D_OUT).map(|_| rng.range(-1.0, 1.0)).collect(),
                            steps: 1,
                        },
                    ),
                    (
                        start.bias.as_ref().unwrap().id,
                        Gradient::Stacked {
                            values: (0..D_OUT).map(|_| rng.range(-1.0, 1.0)).collect(),
                            steps: 1,
                        },
                    ),
                ]
                .into_iter()
                .collect()
            })
            .collect();
        let mut straight = Amsgrad::savn();
        let mut a = start.clone();
        for g in &steps {
            a = straight.step(1e-2, a, g);
        }
        let mut first = Amsgrad::savn();
        let mut b = start.clone();
        for g in &steps[..2] {
            b = first.step(1e-2, b, g);
        }
        let bytes = first.to_bytes();
        let mut second = Amsgrad::savn()
            .from_bytes(&bytes, &b)
            .expect("its own bytes load");
        for g in &steps[2..] {
            b = second.step(1e-2, b, g);
        }
        assert_eq!(params(&a), params(&b), "resumed bit for bit");
        // Each refusal names its own reason.
        let refuse = |bytes: &[u8], module: &Linear, reason: &str| {
            let err = Amsgrad::savn().from_bytes(bytes, module).expect_err(reason);
            assert!(err.contains(reason), "expected '{reason}' in: {err}");
        };
        refuse(&bytes[..bytes.len() - 3], &b, "truncated");
        refuse(b"not a state", &b, "bad header");
        refuse(
            &bytes,
            &LinearConfig::new(4, D_OUT).init(&d),
            "values, the policy's",
        );
        // A length field claiming 10^12 values is refused before anything is allocated.
        let mut huge = bytes.clone();
        let len_at = MAGIC.len() + 8 + 1 + 8;
        huge[len_at..len_at + 8].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
        refuse(&huge, &b, "has 1000000000000 values");
    }
}
