//! Discounted returns and generalised advantage estimates for A2C (SPEC §5), in plain Rust so
//! they are computed once per update outside the autodiff graph, as SAVN detaches them.

/// SAVN's discount and GAE parameter.
pub const GAMMA: f32 = 0.99;
pub const TAU: f32 = 1.0;

/// For one episode's rewards and (detached) values, with `bootstrap` the value after the last
/// step (0 when the episode ended with Done): returns R_t and GAE advantages, as SAVN's
/// `a3c_loss` computes them backwards.
pub fn returns_and_advantages(
    rewards: &[f32],
    values: &[f32],
    bootstrap: f32,
    gamma: f32,
    tau: f32,
) -> (Vec<f32>, Vec<f32>) {
    assert_eq!(rewards.len(), values.len());
    let n = rewards.len();
    let mut returns = vec![0.0; n];
    let mut gaes = vec![0.0; n];
    let mut r = bootstrap;
    let mut gae = 0.0;
    for t in (0..n).rev() {
        r = gamma * r + rewards[t];
        returns[t] = r;
        let next_value = if t + 1 < n { values[t + 1] } else { bootstrap };
        let delta = rewards[t] + gamma * next_value - values[t];
        gae = gae * gamma * tau + delta;
        gaes[t] = gae;
    }
    (returns, gaes)
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn by_hand() {
        let (r, a) = returns_and_advantages(&[-0.01, 5.0], &[1.0, 2.0], 0.0, 0.5, 1.0);
        assert!((r[1] - 5.0).abs() < 1e-6);
        assert!((r[0] - (-0.01 + 0.5 * 5.0)).abs() < 1e-6);
        // delta1 = 5 - 2 = 3; delta0 = -0.01 + 0.5*2 - 1 = -0.01; gae0 = -0.01 + 0.5*3
        assert!((a[1] - 3.0).abs() < 1e-6);
        assert!((a[0] - 1.49).abs() < 1e-6);
    }

    #[test]
    fn tau_one_gae_equals_return_minus_value() {
        let rewards = [-0.01, -0.01, -0.01, 5.0];
        let values = [0.3, -0.2, 1.0, 2.5];
        let (r, a) = returns_and_advantages(&rewards, &values, 0.7, GAMMA, 1.0);
        for t in 0..4 {
            assert!((a[t] - (r[t] - values[t])).abs() < 1e-5);
        }
    }
}
