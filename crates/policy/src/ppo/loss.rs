//! The PPO minibatch loss (Schulman et al. 2017): the clipped surrogate (eq. 7), the adaptive-KL penalty (§4),
//! RLlib's clipped value loss and the entropy bonus (eq. 9), with the hand-derived gradient with respect to the
//! network outputs.

#[cfg(test)]
use candle_core::Tensor;

use super::config::PpoConfig;
use super::gaussian::{HALF_LN_2PI, gaussian_log_prob};
#[cfg(test)]
use super::gaussian::{kl_tensor, log_prob_tensor};
#[cfg(test)]
use super::network::{Actor, Tower};

/// The clipped surrogate per sample, `min(ρ Â, clip(ρ, 1−ε, 1+ε) Â)` (Schulman et al. 2017 eq. 7), on plain
/// numbers.
pub fn clipped_surrogate(ratio: f64, advantage: f64, clip: f64) -> f64 {
    (ratio * advantage).min(ratio.clamp(1.0 - clip, 1.0 + clip) * advantage)
}

/// RLlib's clipped value loss per sample, `max((V − R)², (V_old + clip(V − V_old, ±c) − R)²)`, or `(V − R)²`
/// without a clip.
pub fn value_loss(value: f64, old_value: f64, target: f64, clip: Option<f64>) -> f64 {
    let plain = (value - target).powi(2);
    match clip {
        None => plain,
        Some(c) => plain.max((old_value + (value - old_value).clamp(-c, c) - target).powi(2)),
    }
}

/// The terms of the minibatch loss, as tensors.
#[cfg(test)]
pub(super) struct LossTerms {
    pub(super) total: Tensor,
    pub(super) clipped: Tensor,
    pub(super) value: Tensor,
}

/// One minibatch of stored samples.
#[cfg(test)]
pub(super) struct Minibatch<'a> {
    pub(super) x: &'a Tensor,
    pub(super) u: &'a Tensor,
    pub(super) logp_old: &'a Tensor,
    pub(super) mu_old: &'a Tensor,
    pub(super) ls_old: &'a Tensor,
    pub(super) adv: &'a Tensor,
    pub(super) v_old: &'a Tensor,
    pub(super) target: &'a Tensor,
}

/// The PPO loss of a minibatch written with candle tensors end to end: the reference that the hand-derived
/// [`head_gradients`] is tested against.
#[cfg(test)]
pub(super) fn ppo_loss(
    actor: &Actor,
    critic: &Tower,
    b: &Minibatch<'_>,
    config: &PpoConfig,
    kl_coeff: f64,
) -> candle_core::Result<LossTerms> {
    let (mu, ls) = actor.forward(b.x)?;
    let logp = log_prob_tensor(b.u, &mu, &ls)?;
    let ratio = (logp - b.logp_old)?.exp()?;
    let (lo, hi) = (1.0 - config.clip, 1.0 + config.clip);
    // Schulman et al. 2017 eq. 7: min(ρÂ, clip(ρ, 1−ε, 1+ε)Â).
    let surrogate = (&ratio * b.adv)?.minimum(&(ratio.clamp(lo, hi)? * b.adv)?)?;
    let clipped = ratio
        .affine(1.0, -1.0)?
        .abs()?
        .gt(config.clip)?
        .to_dtype(candle_core::DType::F32)?
        .mean_all()?;
    let mut total = surrogate.mean_all()?.neg()?;
    if kl_coeff > 0.0 {
        total = (total + (kl_tensor(b.mu_old, b.ls_old, &mu, &ls)?.mean_all()? * kl_coeff)?)?;
    }
    let v = critic.forward(b.x)?.squeeze(1)?;
    let plain = (&v - b.target)?.sqr()?;
    let vloss = match config.value_clip {
        None => plain,
        Some(c) => {
            // RLlib: max((V − R)², (V_old + clip(V − V_old, ±c) − R)²).
            let vc = (b.v_old + (&v - b.v_old)?.clamp(-c, c)?)?;
            plain.maximum(&(vc - b.target)?.sqr()?)?
        }
    }
    .mean_all()?;
    if config.value_coeff > 0.0 {
        total = (total + (&vloss * config.value_coeff)?)?;
    }
    if config.entropy_coeff > 0.0 {
        // Schulman et al. 2017 eq. 9: − c_H · mean_i Σ_j (log σ_ij + ½ log 2πe).
        let entropy = ls
            .affine(1.0, 0.5 + HALF_LN_2PI)?
            .sum(candle_core::D::Minus1)?
            .mean_all()?;
        total = (total - (entropy * config.entropy_coeff)?)?;
    }
    Ok(LossTerms {
        total,
        clipped,
        value: vloss,
    })
}

/// What a minibatch sample keeps from sampling time (`u`, `mu_old`, `ls_old`: one number per action component).
#[derive(Clone, Debug)]
pub(super) struct Sample {
    pub(super) u: Vec<f32>,
    pub(super) logp_old: f64,
    pub(super) mu_old: Vec<f32>,
    pub(super) ls_old: Vec<f32>,
    pub(super) adv: f64,
    pub(super) v_old: f64,
    pub(super) target: f64,
}

/// The minibatch loss and its gradient with respect to the network outputs.
#[derive(Clone, Debug)]
pub(super) struct HeadGradients {
    pub(super) loss: f64,
    pub(super) clip_fraction: f64,
    pub(super) value_loss: f64,
    pub(super) g_mu: Vec<f32>,
    pub(super) g_log_std: Vec<f32>,
    pub(super) g_value: Vec<f32>,
}

/// The PPO loss of a minibatch (docs/NETWORKS.md §3.4) from the network outputs, with its gradient:
/// `L = (1/B) Σ_i [−min(ρ_i Â_i, clip(ρ_i, 1±ε) Â_i) + β KL_i + c_v ℓ_i − c_H H_i]`,
/// `ρ = exp(log π(u) − log π_old(u))`, `H_i = Σ_j (log σ_ij + ½ log 2πe)`.
pub(super) fn head_gradients(
    mu: &[Vec<f32>],
    ls: &[Vec<f32>],
    v: &[f32],
    batch: &[&Sample],
    cfg: &PpoConfig,
    kl_coeff: f64,
) -> HeadGradients {
    let b = batch.len() as f64;
    let (mut loss, mut clipped, mut vloss) = (0.0, 0.0, 0.0);
    let d = batch.first().map_or(0, |s| s.u.len());
    let mut g_mu = Vec::with_capacity(batch.len() * d);
    let mut g_ls = Vec::with_capacity(batch.len() * d);
    let mut g_v = Vec::with_capacity(batch.len());
    for (i, s) in batch.iter().enumerate() {
        let m: Vec<f64> = mu[i].iter().map(|&x| f64::from(x)).collect();
        let l: Vec<f64> = ls[i].iter().map(|&x| f64::from(x)).collect();
        let u: Vec<f64> = s.u.iter().map(|&x| f64::from(x)).collect();
        let ratio = (gaussian_log_prob(&u, &m, &l) - s.logp_old).exp();
        let (lo, hi) = (1.0 - cfg.clip, 1.0 + cfg.clip);
        let surrogate = clipped_surrogate(ratio, s.adv, cfg.clip);
        if (ratio - 1.0).abs() > cfg.clip {
            clipped += 1.0;
        }
        // d/dρ of min(ρÂ, clip(ρ)Â): Â where the unclipped term is the minimum or ρ is inside the clip range.
        let d_ratio = if ratio * s.adv <= ratio.clamp(lo, hi) * s.adv || (lo < ratio && ratio < hi)
        {
            s.adv
        } else {
            0.0
        };
        // dL/dlog π = −(1/B) · dsurr/dρ · ρ.
        let d_logp = -d_ratio * ratio / b;
        let (mut kl, mut entropy) = (0.0, 0.0);
        for j in 0..u.len() {
            let inv_s = (-l[j]).exp();
            let z = (u[j] - m[j]) * inv_s;
            // ∂log N/∂μ = z/σ, ∂log N/∂log σ = z² − 1.
            let (mut gm, mut gl) = (d_logp * z * inv_s, d_logp * (z * z - 1.0));
            if kl_coeff > 0.0 {
                let (mo, lo_) = (s.mu_old[j] as f64, s.ls_old[j] as f64);
                let var_ratio = (2.0 * (lo_ - l[j])).exp();
                let d = (mo - m[j]) * inv_s;
                // KL_j = log σ − log σ_old + (σ_old² + (μ_old − μ)²)/(2σ²) − ½.
                kl += l[j] - lo_ + 0.5 * (var_ratio + d * d) - 0.5;
                // ∂KL_j/∂μ = (μ − μ_old)/σ², ∂KL_j/∂log σ = 1 − σ_old²/σ² − (μ_old − μ)²/σ².
                gm += kl_coeff / b * (m[j] - mo) * inv_s * inv_s;
                gl += kl_coeff / b * (1.0 - var_ratio - d * d);
            }
            if cfg.entropy_coeff > 0.0 {
                // H_j = log σ_j + ½ log 2πe (Schulman et al. 2017 eq. 9), so ∂(−c_H H_j / B)/∂log σ_j = −c_H / B.
                entropy += l[j] + 0.5 + HALF_LN_2PI;
                gl -= cfg.entropy_coeff / b;
            }
            g_mu.push(gm as f32);
            g_ls.push(gl as f32);
        }
        // RLlib's value loss: max((V − R)², (V_old + clip(V − V_old, ±c) − R)²).
        let value = v[i] as f64;
        let plain = (value - s.target).powi(2);
        let (vl, dv) = match cfg.value_clip {
            Some(c) => {
                let vc = s.v_old + (value - s.v_old).clamp(-c, c);
                let cl = (vc - s.target).powi(2);
                if plain >= cl {
                    (plain, 2.0 * (value - s.target))
                } else {
                    // The clipped branch moves with V only inside the clip range.
                    (
                        cl,
                        if (value - s.v_old).abs() < c {
                            2.0 * (vc - s.target)
                        } else {
                            0.0
                        },
                    )
                }
            }
            None => (plain, 2.0 * (value - s.target)),
        };
        vloss += vl / b;
        g_v.push((cfg.value_coeff * dv / b) as f32);
        loss +=
            (-surrogate + kl_coeff * kl + cfg.value_coeff * vl - cfg.entropy_coeff * entropy) / b;
    }
    HeadGradients {
        loss,
        clip_fraction: clipped / b,
        value_loss: vloss,
        g_mu,
        g_log_std: g_ls,
        g_value: g_v,
    }
}
