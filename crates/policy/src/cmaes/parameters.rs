//! Strategy parameters derived from n, λ and the preset (docs/CMAES.md §1.2 and §1.4).

use serde::{Deserialize, Serialize};

use super::config::Preset;

/// How the stall test h_σ of the rank-one update is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HsigRule {
    /// Tutorial: ‖p_σ‖ / √(1 − (1−c_σ)^{2g}) < (1.4 + 2/(n+1)) E‖N(0,I)‖.
    PathLength,
    /// pycma: ‖p_σ‖² / (1 − (1−c_σ)^{2g}) / n − 1 < 1 + 4/(n+1).
    SquaredLength,
}

/// Every derived constant of one CMA-ES instance. Read-only; built by [`StrategyParameters::new`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrategyParameters {
    /// Dimension n.
    pub dimension: usize,
    /// Population size λ.
    pub lambda: usize,
    /// Number of positive recombination weights μ.
    pub mu: usize,
    /// All λ recombination weights, best first: the first μ are positive and sum to 1, the
    /// rest are the (finalised) negative weights, or zero without active CMA.
    pub weights: Vec<f64>,
    /// Variance-effective selection mass μ_eff = 1 / Σ_{i≤μ} w_i².
    pub mueff: f64,
    /// μ_eff⁻ of the negative weights, (Σ_{i>μ} w_i)² / Σ_{i>μ} w_i².
    pub mueff_minus: f64,
    /// Learning rate of the covariance path, c_c.
    pub cc: f64,
    /// Rank-one learning rate c_1.
    pub c1: f64,
    /// Rank-μ learning rate c_μ.
    pub cmu: f64,
    /// Learning rate of the step-size path, c_σ.
    pub cs: f64,
    /// Step-size damping d_σ.
    pub damps: f64,
    /// E‖N(0, I_n)‖ as used by the σ update.
    pub chi_n: f64,
    /// Covariance updates to wait between eigendecompositions (values ≤ 1 decompose every
    /// generation).
    pub lazy_update_gap: f64,
    /// Form of the h_σ test.
    pub hsig_rule: HsigRule,
    /// Largest |log σ change| per generation (pycma clips at 1; `inf` for the tutorial).
    pub max_log_sigma_change: f64,
    /// ε in the negative-weight rescaling n / (‖C^{-1/2} y‖ + ε)² (pycma 1e-9, tutorial 0).
    pub mahalanobis_epsilon: f64,
    /// Relative jitter of the initial covariance diagonal, C_0 = diag(exp(jitter · i / n))
    /// (pycma 1e-4, a guard against equal eigenvalues; tutorial 0).
    pub initial_variance_jitter: f64,
}

impl StrategyParameters {
    /// Derives all constants for dimension `n ≥ 1`, population `lambda ≥ 2` and a preset.
    /// With `active == false` the negative weights are zero (plain rank-μ update).
    pub fn new(n: usize, lambda: usize, preset: Preset, active: bool) -> StrategyParameters {
        assert!(n >= 1 && lambda >= 2, "need n >= 1 and lambda >= 2");
        let nf = n as f64;
        // Raw weights w'_i = ln((λ+1)/2) − ln i, i = 1..λ (tutorial eq. 49).
        let mut weights: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let mu = weights.iter().filter(|&&w| w > 0.0).count();
        // Positive weights sum to one (eq. 53): pycma divides all weights by Σ⁺.
        let spos: f64 = weights[..mu].iter().sum();
        for w in weights.iter_mut() {
            *w /= spos;
        }
        // μ_eff = 1 / Σ w_i² over the positive weights (eq. 50).
        let mueff = 1.0 / weights[..mu].iter().map(|w| w * w).sum::<f64>();
        // Negative weights first sum to −1 (pycma RecombinationWeights.__init__).
        let sum_neg: f64 = weights[mu..].iter().sum();
        if sum_neg != 0.0 {
            for w in weights[mu..].iter_mut() {
                *w /= -sum_neg;
            }
        }
        let sneg: f64 = weights[mu..].iter().sum();
        let mueff_minus = if sneg == 0.0 {
            0.0
        } else {
            sneg * sneg / weights[mu..].iter().map(|w| w * w).sum::<f64>()
        };

        // c_c = (4 + μ_eff/n) / (n + 4 + 2 μ_eff/n) (eq. 56), both presets.
        let cc = (4.0 + mueff / nf) / (nf + (4.0 + 2.0 * mueff / nf));
        // c_1 = α_cov / ((n+1.3)² + μ_eff) (eq. 57); pycma multiplies by min(1, λ/6).
        let c1_base = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let c1 = match preset {
            Preset::Pycma => (lambda as f64 / 6.0).min(1.0) * c1_base,
            Preset::Tutorial => c1_base,
        };
        // c_μ = min(1 − c_1, α_cov (1/4 + μ_eff − 2 + 1/μ_eff) / ((n+2)² + α_cov μ_eff/2))
        // (eq. 58, 2023 revision, = pycma rankmu_offset 0.25).
        let alpha_cov = 2.0;
        let cmu = (1.0 - c1).min(
            alpha_cov * (0.25 + mueff - 2.0 + 1.0 / mueff)
                / ((nf + 2.0).powi(2) + alpha_cov * mueff / 2.0),
        );

        if active && weights[lambda - 1] < 0.0 {
            // Negative weights (eq. 53 with α_μ⁻, α_μeff⁻, α_posdef⁻), in pycma's order:
            // 1. zero decay, Σ|w⁻| = 1 + c_1/c_μ;
            if cmu > 0.0 {
                set_negative_sum(&mut weights, mu, 1.0 + c1 / cmu);
                // 2. positive definiteness, Σ|w⁻| ≤ (1 − c_1 − c_μ)/(n c_μ);
                limit_negative_sum(&mut weights, mu, (1.0 - c1 - cmu) / cmu / nf);
            }
            // 3. Σ|w⁻| ≤ 1 + 2 μ_eff⁻/(μ_eff + 2).
            limit_negative_sum(&mut weights, mu, 1.0 + 2.0 * mueff_minus / (mueff + 2.0));
        } else {
            for w in weights[mu..].iter_mut() {
                *w = 0.0;
            }
        }

        let (cs, damps) = match preset {
            Preset::Pycma => {
                // c_σ = min(1/2, (μ_eff + 2)/(n + μ_eff + 3)) (pycma CSA.compute_cs).
                let cs = (0.5f64).min((mueff + 2.0) / (nf + (mueff + 3.0)));
                // d_σ = 1 + 2 max(0, f √((μ_eff−1)/(n+1)) − 1) + c_σ with
                // f = max(1, 3 (1 − 0.5^{n/9})) (pycma CSA.compute_damps, no mirrors).
                let f = (3.0 * (1.0 - 0.5f64.powf(nf / 9.0))).max(1.0);
                let damps =
                    0.5 + 0.5 + 2.0 * (f * ((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
                (cs, damps)
            }
            Preset::Tutorial => {
                // c_σ = (μ_eff + 2)/(n + μ_eff + 5), d_σ = 1 + 2 max(0, √((μ_eff−1)/(n+1)) − 1) + c_σ
                // (eqs. 54, 55).
                let cs = (mueff + 2.0) / (nf + mueff + 5.0);
                let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
                (cs, damps)
            }
        };

        let chi_n = match preset {
            Preset::Pycma => pycma_chi_n(n),
            Preset::Tutorial => expected_norm(n),
        };
        let (lazy_update_gap, hsig_rule, max_log_sigma_change, mahalanobis_epsilon, jitter) =
            match preset {
                // pycma GaussFullSampler(lazy_update_gap = 1/(c_1+c_μ+1e-23)/n/10).
                Preset::Pycma => (
                    1.0 / (c1 + cmu + 1e-23) / nf / 10.0,
                    HsigRule::SquaredLength,
                    1.0,
                    1e-9,
                    1e-4,
                ),
                Preset::Tutorial => (0.0, HsigRule::PathLength, f64::INFINITY, 0.0, 0.0),
            };

        StrategyParameters {
            dimension: n,
            lambda,
            mu,
            weights,
            mueff,
            mueff_minus,
            cc,
            c1,
            cmu,
            cs,
            damps,
            chi_n,
            lazy_update_gap,
            hsig_rule,
            max_log_sigma_change,
            mahalanobis_epsilon,
            initial_variance_jitter: jitter,
        }
    }

    /// Weights for a generation of `count` told candidates, pycma `RecombinationWeights.__call__`:
    /// fewer than λ keeps the μ positive weights and the last `count − μ` negative ones, more
    /// than λ inserts zeros between them.
    pub fn weights_for(&self, count: usize) -> Vec<f64> {
        let (w, mu, lambda) = (&self.weights, self.mu, self.lambda);
        if count <= mu {
            w[..count].to_vec()
        } else if count < lambda {
            let mut out = w[..mu].to_vec();
            out.extend_from_slice(&w[lambda - (count - mu)..]);
            out
        } else {
            let mut out = w[..mu].to_vec();
            out.extend(std::iter::repeat_n(0.0, count - lambda));
            out.extend_from_slice(&w[mu..]);
            out
        }
    }
}

/// Scales the negative weights so that they sum to −|value| (pycma `_negative_weights_set_sum`).
fn set_negative_sum(weights: &mut [f64], mu: usize, value: f64) {
    let value = value.abs();
    let sum: f64 = weights[mu..].iter().sum();
    let factor = (value / sum).abs();
    for w in weights[mu..].iter_mut() {
        *w *= factor;
    }
}

/// Shrinks the negative weights so that their sum is at least −|value|
/// (pycma `_negative_weights_limit_sum`).
fn limit_negative_sum(weights: &mut [f64], mu: usize, value: f64) {
    let value = value.abs();
    let sum: f64 = weights[mu..].iter().sum();
    if sum >= -value {
        return;
    }
    let factor = (value / sum).abs();
    if factor < 1.0 {
        for w in weights[mu..].iter_mut() {
            *w *= factor;
        }
    }
}

/// E‖N(0, I_n)‖ = √2 Γ((n+1)/2) / Γ(n/2), from E_1 = √(2/π) and E_{n+1} = n / E_n
/// (since E_n E_{n+1} = 2 Γ(n/2 + 1)/Γ(n/2) = n).
pub fn expected_norm(n: usize) -> f64 {
    let mut e = (2.0 / std::f64::consts::PI).sqrt();
    for k in 1..n {
        e = k as f64 / e;
    }
    e
}

/// pycma's `Mh.chiN`: the exact value for n ≤ 100, √n (1 − 1/(4n) + 1/(32n²)) above.
pub fn pycma_chi_n(n: usize) -> f64 {
    if n <= 100 {
        expected_norm(n)
    } else {
        let nf = n as f64;
        nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (32.0 * nf * nf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn pycma_preset_matches_the_tabulated_values_for_n4_and_n10() {
        let p = StrategyParameters::new(4, 8, Preset::Pycma, true);
        assert_eq!(p.mu, 4);
        assert!(close(p.mueff, 2.600179, 1e-6));
        assert!(close(p.c1, 0.065167, 1e-5));
        assert!(close(p.cmu, 0.063977, 1e-5));
        assert!(close(p.cs, 0.479176, 1e-5));
        assert!(close(p.damps, 1.479176, 1e-5));
        let neg = [-0.150812, -0.411785, -0.632435, -0.82357];
        for (w, e) in p.weights[4..].iter().zip(neg) {
            assert!(close(*w, e, 1e-5), "{w} vs {e}");
        }
        // Zero decay: c_1 + c_μ Σ w = 0 (docs/CMAES.md §1.3 step 6).
        let sum: f64 = p.weights.iter().sum();
        assert!((p.c1 + p.cmu * sum).abs() < 1e-15);
        let p10 = StrategyParameters::new(10, 10, Preset::Pycma, true);
        assert!(close(p10.cs, 0.319614, 1e-5));
        assert!(close(p10.damps, 1.319614, 1e-5));
        assert!(close(p10.cmu, 0.023552, 1e-5));
        assert!(close(p10.cc, 0.294990, 1e-5));
    }

    #[test]
    fn tutorial_preset_matches_table_1() {
        let p = StrategyParameters::new(4, 8, Preset::Tutorial, true);
        assert!(close(p.cs, 0.396561, 1e-5));
        assert!(close(p.damps, 1.396561, 1e-5));
        assert!(close(p.chi_n, 1.879971, 1e-6));
        let p10 = StrategyParameters::new(10, 10, Preset::Tutorial, true);
        assert!(close(p10.cs, 0.284429, 1e-5));
        assert!(close(p10.chi_n, 3.084328, 1e-6));
    }

    #[test]
    fn expected_norm_matches_known_values() {
        assert!(close(expected_norm(1), 0.7978845608028654, 1e-15));
        assert!(close(expected_norm(3), 1.595769121605731, 1e-15));
        assert!(close(expected_norm(100), 9.97503163955105, 1e-13));
    }

    #[test]
    fn inactive_weights_have_no_negative_part_and_reweighting_keeps_the_positive_ones() {
        let p = StrategyParameters::new(4, 8, Preset::Pycma, false);
        assert!(p.weights[4..].iter().all(|&w| w == 0.0));
        let q = StrategyParameters::new(4, 8, Preset::Pycma, true);
        let fewer = q.weights_for(6);
        assert_eq!(&fewer[..4], &q.weights[..4]);
        assert_eq!(&fewer[4..], &q.weights[6..]);
        let more = q.weights_for(10);
        assert_eq!(more.len(), 10);
        assert_eq!(&more[4..6], &[0.0, 0.0]);
        assert_eq!(&more[6..], &q.weights[4..]);
    }
}
