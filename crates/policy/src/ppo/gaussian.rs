//! Diagonal-Gaussian maths of the actor: log-density (plain and tanh-squashed), and KL(old ‖ new) as a tensor.

use candle_core::{D, Tensor};

/// ln(2π)/2, for the Gaussian log-density.
pub(super) const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// A diagonal Gaussian of one observation: means and log-stds (pre-squash, normalised action units), one of each
/// per action component.
pub type Gaussian = (Vec<f32>, Vec<f32>);

/// Diagonal-Gaussian log-density of `u` (summed over the components):
/// `−½ Σ ((u−μ)/σ)² − Σ log σ − (d/2) log 2π`.
pub fn gaussian_log_prob(u: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    u.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((u, m), l)| {
            let z = (u - m) / l.exp();
            -0.5 * z * z - l - HALF_LN_2PI
        })
        .sum()
}

/// `log(1 − tanh(u)²)` in the stable form `2 (log 2 − u − softplus(−2u))` (no cancellation for large |u|).
pub fn log_one_minus_tanh_sq(u: f64) -> f64 {
    let x = -2.0 * u;
    // softplus(x) = max(x, 0) + log1p(exp(−|x|)).
    let softplus = x.max(0.0) + (-x.abs()).exp().ln_1p();
    2.0 * (std::f64::consts::LN_2 - u - softplus)
}

/// Log-density of the action `a = tanh(u)` for the pre-tanh sample `u`:
/// `log N(u; μ, σ) − Σ log(1 − tanh(u)²)` (change of variables, Haarnoja et al. 2018 eq. 21).
pub fn tanh_gaussian_log_prob(u: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    gaussian_log_prob(u, mean, log_std) - u.iter().map(|&u| log_one_minus_tanh_sq(u)).sum::<f64>()
}

/// Gaussian log-density of `u` rows `[n, d]`, as `[n]`.
#[cfg(test)]
pub(super) fn log_prob_tensor(
    u: &Tensor,
    mean: &Tensor,
    log_std: &Tensor,
) -> candle_core::Result<Tensor> {
    let z = ((u - mean)? * log_std.neg()?.exp()?)?;
    let d = mean.dim(D::Minus1)?;
    // −½ z² − log σ − ½ log 2π, summed over the d components.
    ((z.sqr()? * -0.5)? - log_std)?
        .sum(D::Minus1)?
        .affine(1.0, -(d as f64) * HALF_LN_2PI)
}

/// KL(old ‖ new) of diagonal Gaussians, `[n]`:
/// `Σ log(σ_new/σ_old) + (σ_old² + (μ_old − μ_new)²) / (2 σ_new²) − ½`.
pub(super) fn kl_tensor(
    mu_old: &Tensor,
    ls_old: &Tensor,
    mu: &Tensor,
    ls: &Tensor,
) -> candle_core::Result<Tensor> {
    let var_ratio = ((ls_old - ls)? * 2.0)?.exp()?; // σ_old² / σ_new²
    let d = ((mu_old - mu)? * ls.neg()?.exp()?)?; // (μ_old − μ_new) / σ_new
    (((ls - ls_old)? + ((var_ratio + d.sqr()?)? * 0.5)?)?.affine(1.0, -0.5))?.sum(D::Minus1)
}
