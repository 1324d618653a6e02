//! The compute backends a native run chooses by name (`--backend`): burn's flex and ndarray on
//! the CPU, and burn's wgpu on a GPU (Vulkan, Metal or DX12) or on a software adapter (`wgpu-cpu`:
//! Mesa's lavapipe, so that the GPU path is tested on machines without a GPU). The names, the
//! devices they mean and the adapter check live here; nothing else picks a device.

use burn::prelude::*;

/// Every `--backend` name, in the order help lists them.
pub const BACKENDS: [&str; 4] = ["flex", "ndarray", "wgpu", "wgpu-cpu"];

/// The device `name` means, or why there is none: an unknown name, or a wgpu backend without the
/// adapter it needs (checked here, before burn would panic on the first tensor).
pub fn backend_device(name: &str) -> Result<Device, String> {
    match name {
        "flex" => Ok(Device::flex()),
        #[allow(deprecated)]
        "ndarray" => Ok(Device::ndarray()),
        "wgpu" | "wgpu-cpu" => {
            let software = name == "wgpu-cpu";
            let adapters = wgpu_adapters();
            let fits = |a: &wgpu::AdapterInfo| (a.device_type == wgpu::DeviceType::Cpu) == software;
            if adapters.iter().any(fits) {
                // A default device skips software adapters, so the software one is named.
                Ok(Device::wgpu(if software {
                    DeviceKind::Cpu
                } else {
                    DeviceKind::DefaultDevice
                }))
            } else {
                Err(no_adapter_message(software, &adapters))
            }
        }
        other => Err(format!(
            "unknown backend '{other}' (expected one of {})",
            BACKENDS.join(", ")
        )),
    }
}

/// What `--backend wgpu` or `wgpu-cpu` looked for, and what it found instead.
fn no_adapter_message(software: bool, found: &[wgpu::AdapterInfo]) -> String {
    let (flag, wanted) = if software {
        (
            "wgpu-cpu",
            "no software adapter (Mesa's lavapipe: Debian's mesa-vulkan-drivers)",
        )
    } else {
        (
            "wgpu",
            "no GPU adapter (Vulkan, Metal or DX12; a software one is --backend wgpu-cpu)",
        )
    };
    let seen = if found.is_empty() {
        "none at all".to_string()
    } else {
        found
            .iter()
            .map(|a| format!("{} ({:?} on {:?})", a.name, a.device_type, a.backend))
            .collect::<Vec<_>>()
            .join("; ")
    };
    format!("--backend {flag}: {wanted}; the adapters wgpu sees: {seen}")
}

/// The adapters wgpu sees on the primary graphics APIs (Vulkan, Metal, DX12, WebGPU; not GL,
/// whose probe only adds noise on machines without a display).
fn wgpu_adapters() -> Vec<wgpu::AdapterInfo> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    ready(instance.enumerate_adapters(wgpu::Backends::PRIMARY))
        .iter()
        .map(wgpu::Adapter::get_info)
        .collect()
}

/// A native wgpu future's value: its enumeration answers when first polled.
fn ready<F: std::future::Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    loop {
        if let std::task::Poll::Ready(v) = future.as_mut().poll(&mut cx) {
            return v;
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::a2c::{round_gradients, synthetic_loss, UpdateRule};
    use crate::amsgrad::Amsgrad;
    use crate::encoder::FEATURE_DIM;
    use crate::model::{relative_difference, ModelConfig, ModelKind, Policy, Recurrent, CELLS};
    use crate::rng::Rng;
    use crate::words::WordVectors;
    use burn::module::{Module, ModuleVisitor, Param, ParamId};
    use burn::tensor::TensorData;

    /// A module's parameter ids in visiting order (two policies built alike visit alike).
    pub(crate) fn parameter_ids<M: Module>(module: &M) -> Vec<ParamId> {
        struct Ids(Vec<ParamId>);
        impl ModuleVisitor for Ids {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                self.0.push(p.id);
            }
        }
        let mut ids = Ids(Vec::new());
        module.visit(&mut ids);
        ids.0
    }

    /// Every parameter's values, in visiting order.
    fn parameter_values<M: Module>(module: &M) -> Vec<Vec<f32>> {
        struct Values(Vec<Vec<f32>>);
        impl ModuleVisitor for Values {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                let v = p.val().flatten::<1>(0, D - 1).into_data();
                self.0.push(v.try_to_vec::<f32>().expect("f32 parameter"));
            }
        }
        let mut values = Values(Vec::new());
        module.visit(&mut values);
        values.0
    }

    /// What one policy does on `device`: its initial weights, one step's logits and value on a
    /// fixed input, and a synthetic rounds update of 4 episodes of 8 steps: its loss, its
    /// per-episode gradients, and the parameters after its 4 AMSGrad steps.
    struct Trace {
        initial: Vec<Vec<f32>>,
        step: Vec<f32>,
        loss: f32,
        gradients: Vec<Vec<f32>>,
        updated: Vec<Vec<f32>>,
    }

    fn trace(device: Device) -> Trace {
        let words = WordVectors::builtin();
        let config = ModelConfig::new(ModelKind::Ours, FEATURE_DIM, words.dim());
        let ad = device.clone().autodiff();
        let policy = Policy::new(config, 3, &ad);
        let initial = parameter_values(&policy);
        let mut rng = Rng::new(7);
        let (b, d) = (2, FEATURE_DIM);
        let features: Vec<f32> = (0..b * CELLS * d).map(|_| rng.range(0.0, 1.0)).collect();
        let word: Vec<f32> = (0..b * words.dim()).map(|_| rng.range(-0.1, 0.1)).collect();
        let frozen = policy.valid();
        let out = frozen.step(
            Tensor::<3>::from_data(TensorData::new(features, [b, CELLS, d]), &device),
            Tensor::<2>::from_data(TensorData::new(word, [b, words.dim()]), &device),
            &Recurrent::zeros(b, &device),
            None,
        );
        let step = Tensor::cat(vec![out.logits, out.value], 1)
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 outputs");
        let (loss, tape) = synthetic_loss(&policy, 4, 8, words.dim(), &mut rng, &ad);
        let loss_value = loss.clone().into_data().try_to_vec::<f32>().expect("f32")[0];
        let (grads, _) = round_gradients(UpdateRule::Rounds, loss, tape, 4);
        let gradients = parameter_ids(&policy)
            .iter()
            .map(|id| match grads.get(id) {
                Some(g) => (0..g.steps()).flat_map(|k| g.dense_step(k)).collect(),
                None => Vec::new(),
            })
            .collect();
        let updated = parameter_values(&Amsgrad::savn().step(1e-4, policy, &grads));
        Trace {
            initial,
            step,
            loss: loss_value,
            gradients,
            updated,
        }
    }

    /// On burn's wgpu backend a policy starts, steps and takes the paper's rounds update as on
    /// flex: the same initial weights bit for bit, and its outputs, loss, per-episode gradients
    /// and updated parameters within `WGPU_TOLERANCE` of flex's.
    #[test]
    #[ignore = "needs a wgpu adapter: scripts/test.sh runs it on Mesa's lavapipe (--backend wgpu-cpu)"]
    fn wgpu_steps_and_updates_as_flex() {
        let flex = trace(Device::flex());
        let gpu = trace(backend_device("wgpu-cpu").expect("a software adapter"));
        assert!(flex.initial == gpu.initial, "the initial weights differ");
        let step = relative_difference(&flex.step, &gpu.step);
        let loss = ((flex.loss - gpu.loss) / flex.loss).abs();
        eprintln!("wgpu against flex: step outputs {step:e}, loss {loss:e}");
        assert!(step < WGPU_TOLERANCE, "the step outputs differ by {step}");
        assert!(loss < WGPU_TOLERANCE, "the losses differ by {loss}");
        let mut worst = 0.0f32;
        for (k, (a, b)) in flex.gradients.iter().zip(&gpu.gradients).enumerate() {
            assert_eq!(a.len(), b.len(), "parameter {k}'s gradient");
            if !a.is_empty() {
                let d = relative_difference(a, b);
                assert!(d < WGPU_TOLERANCE, "parameter {k}: gradients differ by {d}");
                worst = worst.max(d);
            }
        }
        eprintln!("wgpu against flex: per-episode gradients {worst:e}");
        // AMSGrad's steps are at most lr = 1e-4 each: the parameters differ by under 1% of one.
        let moved = flex
            .updated
            .iter()
            .zip(&gpu.updated)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0f32, f32::max);
        eprintln!("wgpu against flex: updated parameters {moved:e}");
        assert!(moved < 1e-6, "the updated parameters differ by {moved}");
    }

    /// wgpu's largest difference from flex, relative to the largest value compared: about ten
    /// times the largest measured (2026-12-21 and again 2026-12-25 on Mesa's lavapipe: step
    /// outputs 7.0e-7, loss 2.3e-7, per-episode gradients 1.7e-6; the updated parameters 3.0e-8
    /// apart), so a change that moves wgpu's arithmetic off flex's fails it.
    const WGPU_TOLERANCE: f32 = 2e-5;

    #[test]
    fn unknown_backends_are_refused_by_name() {
        let err = backend_device("cuda").unwrap_err();
        assert!(
            err.contains("unknown backend 'cuda'") && err.contains("wgpu-cpu"),
            "{err}"
        );
    }

    #[test]
    fn a_missing_adapter_is_named_with_what_was_found() {
        let software = no_adapter_message(true, &[]);
        assert_eq!(
            software,
            "--backend wgpu-cpu: no software adapter (Mesa's lavapipe: Debian's \
             mesa-vulkan-drivers); the adapters wgpu sees: none at all"
        );
        let gpu = no_adapter_message(false, &[]);
        assert!(gpu.starts_with("--backend wgpu: no GPU adapter"), "{gpu}");
    }
}
