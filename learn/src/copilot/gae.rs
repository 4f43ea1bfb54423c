//! Generalised advantage estimation (Schulman et al.), on one environment's rollout.

/// Advantages and returns of one environment's `rewards` and `values` (length T), where `terminal[t]`
/// says the episode ended at step t, and `last_value` is the value of the state after step T-1.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    terminal: &[bool],
    last_value: f64,
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let t = rewards.len();
    let mut adv = vec![0.0; t];
    let mut next_adv = 0.0;
    let mut next_value = last_value;
    for s in (0..t).rev() {
        let go_on = if terminal[s] { 0.0 } else { 1.0 };
        let delta = rewards[s] + gamma * next_value * go_on - values[s];
        next_adv = delta + gamma * lambda * go_on * next_adv;
        adv[s] = next_adv;
        next_value = values[s];
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_advantage_is_the_td_error_and_terminals_cut_the_bootstrap() {
        let (a, r) = gae(&[1.0], &[0.5], &[false], 2.0, 0.9, 0.95);
        assert!((a[0] - (1.0 + 0.9 * 2.0 - 0.5)).abs() < 1e-12);
        assert!((r[0] - (1.0 + 0.9 * 2.0)).abs() < 1e-12);
        let (a, _) = gae(&[1.0], &[0.5], &[true], 2.0, 0.9, 0.95);
        assert!((a[0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn lambda_one_gives_discounted_returns_minus_values() {
        let rewards = [1.0, 0.0, 2.0];
        let values = [0.3, 0.2, 0.1];
        let (_, r) = gae(&rewards, &values, &[false, false, true], 9.0, 0.5, 1.0);
        assert!(
            (r[0] - (1.0 + 0.5 * 0.0 + 0.25 * 2.0)).abs() < 1e-12,
            "{r:?}"
        );
        assert!((r[2] - 2.0).abs() < 1e-12);
    }
}
