//! Configuration of [`Cmaes`](super::Cmaes): preset, population, bounds, termination.

use serde::{Deserialize, Serialize};

use super::error::CmaesError;

/// Which strategy-parameter formulas to use (docs/CMAES.md §1.2 and §1.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// pycma 4.6 defaults: c_σ = (μ_eff+2)/(n+μ_eff+3) capped at 1/2, c_1 with min(1, λ/6),
    /// dimension-attenuated d_σ, squared-norm h_σ, log-σ change clipped to ±1, the
    /// `exp(1e-4 i/n)` jitter of the initial covariance diagonal, lazy eigendecomposition
    /// every `1/(c_1+c_μ)/n/10` updates. The parity tests use this preset.
    Pycma,
    /// Hansen's tutorial (arXiv:1604.00772, 2023 revision, Table 1): c_σ = (μ_eff+2)/(n+μ_eff+5),
    /// d_σ = 1 + 2 max(0, √((μ_eff−1)/(n+1)) − 1) + c_σ, h_σ from the path length, C_0 = I,
    /// a fresh eigendecomposition after every update, and no clipping of the σ change.
    Tutorial,
}

/// What to do when the fitness of a generation is flat (docs/CMAES.md §1.6 and §1.8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FlatFitness {
    /// Hansen's rule: when f_{1:λ} == f_{⌈0.7λ⌉:λ}, multiply σ by exp(0.2 + c_σ/d_σ) and
    /// keep going; stop only after more than `tolerated_iterations` consecutive flat
    /// generations.
    WidenSigma {
        /// Consecutive flat generations tolerated before the run stops.
        tolerated_iterations: usize,
    },
    /// pycma's `tolflatfitness`: stop after more than `tolerated_iterations` consecutive
    /// generations with f_{1:λ} == f_{⌊0.75λ⌋+1:λ}; σ is left alone (pycma's default is 1).
    Stop {
        /// Consecutive flat generations tolerated before the run stops.
        tolerated_iterations: usize,
    },
}

/// Box bounds lower ≤ x ≤ upper, handled by pycma's BoundTransform (docs/CMAES.md §1.5).
///
/// Each vector has either one entry (used for every coordinate) or one entry per
/// coordinate. Infinite entries are allowed and leave that side unbounded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxBounds {
    /// Lower bounds, same unit as the decision variables (one entry or one per coordinate).
    pub lower: Vec<f64>,
    /// Upper bounds, same unit as the decision variables (one entry or one per coordinate).
    pub upper: Vec<f64>,
}

impl BoxBounds {
    /// The same interval `[lower, upper]` for every coordinate.
    pub fn uniform(lower: f64, upper: f64) -> BoxBounds {
        BoxBounds {
            lower: vec![lower],
            upper: vec![upper],
        }
    }

    /// Lower and upper bound of coordinate `i` (the last entry is reused, as pycma does).
    pub fn coordinate(&self, i: usize) -> (f64, f64) {
        let lower = self.lower[i.min(self.lower.len() - 1)];
        let upper = self.upper[i.min(self.upper.len() - 1)];
        (lower, upper)
    }

    /// Checks that both vectors are non-empty, of length 1 or `n` (when `n` is given), free
    /// of NaN, and that lower < upper everywhere.
    pub fn validate(&self, n: Option<usize>) -> Result<(), CmaesError> {
        let bad = |msg: String| Err(CmaesError::InvalidConfig(msg));
        if self.lower.is_empty() || self.upper.is_empty() {
            return bad("bounds.lower and bounds.upper must not be empty".into());
        }
        for (name, v) in [("bounds.lower", &self.lower), ("bounds.upper", &self.upper)] {
            if let Some(n) = n
                && v.len() != 1
                && v.len() != n
            {
                return bad(format!(
                    "{name} must have 1 or {n} entries, got {}",
                    v.len()
                ));
            }
            if v.iter().any(|x| x.is_nan()) {
                return bad(format!("{name} must not contain NaN"));
            }
        }
        if self.lower.len() != self.upper.len() && self.lower.len() != 1 && self.upper.len() != 1 {
            return bad(format!(
                "bounds.lower has {} entries but bounds.upper has {}",
                self.lower.len(),
                self.upper.len()
            ));
        }
        let len = self.lower.len().max(self.upper.len()).max(n.unwrap_or(1));
        for i in 0..len {
            let (lo, hi) = self.coordinate(i);
            if lo >= hi {
                return bad(format!(
                    "bounds.lower must be below bounds.upper, coordinate {i} has [{lo}, {hi}]"
                ));
            }
            if lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                return bad(format!("bounds of coordinate {i} are empty: [{lo}, {hi}]"));
            }
        }
        Ok(())
    }
}

/// Parameters of a CMA-ES run. Every termination threshold carries pycma's option name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CmaesConfig {
    /// Strategy-parameter preset (default: pycma).
    pub preset: Preset,
    /// Population size λ; `None` means 4 + ⌊3 ln n⌋ (default: None).
    pub population: Option<usize>,
    /// Box bounds handled by the lin-quad BoundTransform; `None` is unbounded (default: None).
    pub bounds: Option<BoxBounds>,
    /// Largest coordinate standard deviation as a fraction of the bound range, pycma's
    /// `maxstd_boundrange`; `inf` disables the limit, only used with bounds (default: 1/3).
    pub max_std_bound_fraction: f64,
    /// Active CMA: negative recombination weights in the covariance update, pycma
    /// `CMA_active` (default: true).
    pub active: bool,
    /// Stop once the best cost is at most this value, pycma `ftarget`, cost units; `None`
    /// has no target (default: None).
    pub ftarget: Option<f64>,
    /// Stop once more than this many evaluations were used, pycma `maxfevals`
    /// (`countevals − 1 ≥ maxfevals`); `None` is unlimited (default: None).
    pub max_evaluations: Option<usize>,
    /// Stop after this many generations, pycma `maxiter`; `None` means
    /// 100 + ⌊150 (n+3)² / √λ⌋ (default: None).
    pub max_iterations: Option<usize>,
    /// Stop when this and the recent best-cost history both span less than this, pycma
    /// `tolfun`, cost units (default: 1e-11).
    pub tolfun: f64,
    /// Stop when the recent best-cost history spans less than this, pycma `tolfunhist`,
    /// cost units (default: 1e-12).
    pub tolfunhist: f64,
    /// Stop when every σ·√C_ii and σ·|p_c,i| is below this, pycma `tolx`, units of x
    /// (default: 1e-11).
    pub tolx: f64,
    /// Stop when a coordinate standard deviation exceeds σ0 times this, pycma `tolfacupx`
    /// (default: 1e3).
    pub tolfacupx: f64,
    /// Stop when σ/σ0/max(D) exceeds this ("creeping"), pycma `tolupsigma` (default: 1e20).
    pub tolupsigma: f64,
    /// Stop when the condition number of C exceeds this, pycma `tolconditioncov`
    /// (default: 1e14).
    pub tolconditioncov: f64,
    /// Stagnation window in generations, pycma `tolstagnation`; `None` means
    /// ⌊100 + 100 n^1.5/λ⌋ (default: None).
    pub tolstagnation: Option<usize>,
    /// Mean-movement threshold of pycma's `tolxstagnation`, units of x; negative disables
    /// (default: 1e-9).
    pub tolxstagnation_delta: f64,
    /// Fixed part of the `tolxstagnation` window, generations (default: 20).
    pub tolxstagnation_iterations: f64,
    /// Part of the `tolxstagnation` window proportional to the generation count (default: 0.1).
    pub tolxstagnation_fraction: f64,
    /// Flat-fitness handling (default: widen σ, stop after more than 10 flat generations
    /// in a row).
    pub flat_fitness: FlatFitness,
}

impl Default for CmaesConfig {
    fn default() -> CmaesConfig {
        CmaesConfig {
            // The parity tests hold this preset to the measured pycma baseline.
            preset: Preset::Pycma,
            population: None,
            bounds: None,
            // pycma `maxstd_boundrange = 1/3`: σ√C_ii ≤ (ub − lb)/3.
            max_std_bound_fraction: 1.0 / 3.0,
            active: true,
            ftarget: None,
            max_evaluations: None,
            max_iterations: None,
            // The thresholds below are pycma 4.6 defaults (docs/CMAES.md §1.6).
            tolfun: 1e-11,
            tolfunhist: 1e-12,
            tolx: 1e-11,
            tolfacupx: 1e3,
            tolupsigma: 1e20,
            tolconditioncov: 1e14,
            tolstagnation: None,
            tolxstagnation_delta: 1e-9,
            tolxstagnation_iterations: 20.0,
            tolxstagnation_fraction: 0.1,
            // The bedding reward is quantised, so flat generations are common (§1.6): widen σ.
            // Ten widenings multiply σ by about exp(10 · 0.52) ≈ 180 at n = 4, far beyond any
            // useful step, so a longer plateau means the objective is flat where we look.
            flat_fitness: FlatFitness::WidenSigma {
                tolerated_iterations: 10,
            },
        }
    }
}

impl CmaesConfig {
    /// Rejects values that cannot work: a population below 3, NaN or negative tolerances,
    /// a non-positive std fraction, zero evaluation or iteration budgets, broken bounds.
    pub fn validate(&self) -> Result<(), CmaesError> {
        let bad = |msg: String| Err(CmaesError::InvalidConfig(msg));
        if let Some(lambda) = self.population
            && lambda < 3
        {
            return bad(format!("population must be at least 3, got {lambda}"));
        }
        if let Some(bounds) = &self.bounds {
            bounds.validate(None)?;
        }
        if self.max_std_bound_fraction.is_nan() || self.max_std_bound_fraction <= 0.0 {
            return bad(format!(
                "max_std_bound_fraction must be positive (inf disables it), got {}",
                self.max_std_bound_fraction
            ));
        }
        if self.ftarget.is_some_and(f64::is_nan) {
            return bad("ftarget must not be NaN".into());
        }
        if self.max_evaluations == Some(0) {
            return bad("max_evaluations must be at least 1".into());
        }
        if self.max_iterations == Some(0) {
            return bad("max_iterations must be at least 1".into());
        }
        if self.tolstagnation == Some(0) {
            return bad("tolstagnation must be at least 1".into());
        }
        for (name, value) in [
            ("tolfun", self.tolfun),
            ("tolfunhist", self.tolfunhist),
            ("tolx", self.tolx),
        ] {
            if value.is_nan() || value < 0.0 {
                return bad(format!("{name} must be non-negative, got {value}"));
            }
        }
        for (name, value) in [
            ("tolfacupx", self.tolfacupx),
            ("tolupsigma", self.tolupsigma),
            ("tolconditioncov", self.tolconditioncov),
        ] {
            if value.is_nan() || value <= 1.0 {
                return bad(format!("{name} must be above 1, got {value}"));
            }
        }
        if self.tolxstagnation_delta.is_nan() {
            return bad("tolxstagnation_delta must not be NaN".into());
        }
        for (name, value) in [
            ("tolxstagnation_iterations", self.tolxstagnation_iterations),
            ("tolxstagnation_fraction", self.tolxstagnation_fraction),
        ] {
            if !value.is_finite() || value < 0.0 {
                return bad(format!(
                    "{name} must be finite and non-negative, got {value}"
                ));
            }
        }
        Ok(())
    }
}
