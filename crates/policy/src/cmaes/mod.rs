//! CMA-ES (covariance matrix adaptation evolution strategy) with an ask/tell interface.
//!
//! The algorithm is Hansen's tutorial (N. Hansen, "The CMA Evolution Strategy: A Tutorial",
//! arXiv:1604.00772, 2016/2023; "eq." below refers to its numbering), with two parameter
//! presets ([`Preset`]): `Pycma` reproduces pycma 4.6.0 (the default, and the preset the
//! parity tests hold to pycma's measured baseline), `Tutorial` uses Table 1 of the tutorial.
//! Everything is `f64`; the covariance is decomposed with nalgebra's `SymmetricEigen`.
//!
//! # One generation g → g+1 (docs/CMAES.md §1.3)
//!
//! State: mean m, step size σ, covariance C = B D² Bᵀ (B orthonormal, D = diag of axis
//! lengths, eigenvalues ascending), paths p_σ, p_c, a diagonal scaling s (pycma's
//! `sigma_vec`, all ones unless the bound-range std limit below shrank a coordinate).
//!
//! 1. Sample (eqs. 38–40): z_k ~ N(0, I), y_k = s ⊙ B D z_k, x_k = m + σ y_k, k = 1..λ.
//!    With bounds the caller receives the phenotype T(x_k) ∈ box ([`BoxTransform`]).
//! 2. Rank by cost (stable sort: ties keep evaluation order).
//! 3. Mean (eq. 41, c_m = 1): m' = Σ_{i≤μ} w_i x_{i:λ}.
//! 4. Step-size path (eq. 43): p_σ ← (1−c_σ) p_σ + √(c_σ(2−c_σ) μ_eff) C^{−1/2} (m'−m)/(σ s),
//!    with C^{−1/2} = B D⁻¹ Bᵀ.
//! 5. h_σ: pycma ‖p_σ‖²/(1−(1−c_σ)^{2g})/n − 1 < 1 + 4/(n+1); tutorial
//!    ‖p_σ‖/√(1−(1−c_σ)^{2g}) < (1.4 + 2/(n+1)) E‖N(0,I)‖, g counted after the increment.
//! 6. Covariance path (eq. 45): p_c ← (1−c_c) p_c + h_σ √(c_c(2−c_c) μ_eff) (m'−m)/(σ s).
//! 7. Covariance (eqs. 46–47, active CMA): with y_{i:λ} = (x_{i:λ} − m)/(σ s),
//!    w°_i = w_i for w_i ≥ 0 and w_i n / (‖C^{−1/2} y_{i:λ}‖ + ε)² otherwise,
//!    c_1a = c_1 (1 − (1−h_σ²) c_c (2−c_c)):
//!    C ← (1 − c_1a − c_μ Σ_j w_j) C + c_1 p_c p_cᵀ + c_μ Σ_i w°_i y_{i:λ} y_{i:λ}ᵀ.
//! 8. Step size (eq. 44): σ ← σ exp(clip((c_σ/d_σ)(‖p_σ‖/E‖N(0,I)‖ − 1), ±1)) (pycma clips,
//!    the tutorial does not).
//! 9. Flat fitness (docs/CMAES.md §1.6): with [`FlatFitness::WidenSigma`], σ ← σ exp(0.2 + c_σ/d_σ)
//!    when f_{1:λ} = f_{⌈0.7λ⌉:λ}.
//! 10. With bounds, each coordinate std σ s_i √C_ii is capped at `max_std_bound_fraction`
//!     (ub_i − lb_i) by shrinking s_i (pycma `_stds_into_limits`).
//!
//! All of steps 3–7 use the old m and σ; the eigendecomposition used in steps 4 and 7 is
//! the one that sampled the generation (pycma decomposes lazily, in `ask`, once at least
//! `1/(c_1+c_μ)/n/10` updates have accumulated, i.e. every generation for n ≤ 10).
//!
//! # Bounds
//!
//! The distribution lives in the unbounded genotype space. `ask` stores each genotype next
//! to the phenotype it hands out; `tell` looks every candidate up by exact (bitwise)
//! equality and uses the stored genotype, as pycma's `sent_solutions` archive does. A
//! candidate that was not asked for (for example an injected warm start) is mapped back
//! with the inverse of T onto [lb − a_l, ub + a_u] and then clipped to the Mahalanobis
//! length √n + 2n/(n+2) around the mean (pycma `repair_genotype`).
//!
//! # Example
//!
//! ```
//! use policy::cmaes::{Cmaes, CmaesConfig};
//! use rand::SeedableRng;
//!
//! let config = CmaesConfig { ftarget: Some(1e-10), ..CmaesConfig::default() };
//! let mut es = Cmaes::new(&[0.5, -0.3, 0.8], 0.3, &config).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! while es.stop().is_none() {
//!     let candidates = es.ask(&mut rng);
//!     let costs: Vec<f64> = candidates.iter().map(|x| x.iter().map(|v| v * v).sum()).collect();
//!     es.tell(&candidates, &costs).unwrap();
//! }
//! assert!(es.best().unwrap().1 <= 1e-10);
//! ```

mod bounds;
mod config;
mod error;
mod parameters;
mod restarts;
mod strategy;
mod termination;

pub use bounds::BoxTransform;
pub use config::{BoxBounds, CmaesConfig, FlatFitness, Preset};
pub use error::CmaesError;
pub use parameters::{HsigRule, StrategyParameters, expected_norm, pycma_chi_n};
pub use restarts::{RestartResult, Restarts, RunSummary, minimize_with_restarts};
pub use strategy::{Cmaes, Generation};
pub use termination::StopReason;
