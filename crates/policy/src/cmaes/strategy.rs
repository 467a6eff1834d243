//! The CMA-ES state and one generation of ask/tell (the algorithm the module documentation of `cmaes`
//! describes step by step, Hansen's tutorial equations cited at the lines).

use super::bounds::BoxTransform;
use super::config::{CmaesConfig, FlatFitness};
use super::error::CmaesError;
use super::parameters::{HsigRule, StrategyParameters};
use super::termination::StopReason;
use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::termination::{FitnessHistory, MeanStagnation, range};

/// Summary of one generation, returned by [`Cmaes::tell`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Generation {
    /// Generation number, 1 for the first `tell`.
    pub iteration: usize,
    /// Evaluations told so far.
    pub evaluations: usize,
    /// Lowest cost of this generation.
    pub best_cost: f64,
    /// Median cost of this generation.
    pub median_cost: f64,
    /// Lowest cost seen so far.
    pub best_ever_cost: f64,
    /// Step size σ after the update.
    pub sigma: f64,
    /// Ratio of the longest to the shortest axis of C (from the last decomposition).
    pub axis_ratio: f64,
    /// False when h_σ stalled the rank-one update.
    pub hsig: bool,
    /// True when this generation counted as flat (see [`FlatFitness`]).
    pub flat_fitness: bool,
    /// First termination criterion that holds after this generation, if any.
    pub stop: Option<StopReason>,
}

/// A candidate handed out by `ask`: the genotype the distribution sampled and the
/// phenotype the caller evaluates.
#[derive(Clone, Debug)]
struct Sample {
    genotype: Vec<f64>,
    phenotype: Vec<f64>,
}

/// Best candidate so far (phenotype), its cost, and its 1-based evaluation number.
#[derive(Clone, Debug)]
struct Best {
    phenotype: Vec<f64>,
    cost: f64,
    evaluation: usize,
}

/// A CMA-ES instance; create with [`Cmaes::new`], then alternate [`ask`](Cmaes::ask) and
/// [`tell`](Cmaes::tell) until [`stop`](Cmaes::stop) returns a reason.
#[derive(Clone, Debug)]
pub struct Cmaes {
    config: CmaesConfig,
    params: StrategyParameters,
    transform: Option<BoxTransform>,
    /// Coordinate std cap (pycma `maxstd`), +inf where unbounded.
    max_std: Vec<f64>,
    max_iterations: usize,
    tolstagnation: usize,
    sigma0: f64,
    sigma: f64,
    /// Genotype mean m.
    mean_genotype: Vec<f64>,
    /// T(m), the feasible mean.
    mean_phenotype: Vec<f64>,
    /// Diagonal scaling s (pycma `sigma_vec.scaling`).
    scaling: Vec<f64>,
    covariance: DMatrix<f64>,
    /// Columns are the eigenvectors of C, ordered as `axis`.
    eigenvectors: DMatrix<f64>,
    /// Square roots of the eigenvalues of C, ascending.
    axis: Vec<f64>,
    count_updates: usize,
    updates_at_decomposition: usize,
    path_sigma: Vec<f64>,
    path_c: Vec<f64>,
    iteration: usize,
    evaluations: usize,
    pending: Vec<Sample>,
    best: Option<Best>,
    history: FitnessHistory,
    mean_stagnation: MeanStagnation,
    stop_reasons: Vec<StopReason>,
}

impl Cmaes {
    /// Starts a run at `x0` (a phenotype: inside the bounds, if any) with step size `sigma0`.
    pub fn new(x0: &[f64], sigma0: f64, config: &CmaesConfig) -> Result<Cmaes, CmaesError> {
        let n = x0.len();
        // pycma keeps the unrounded default popsize 4 + 3 ln n for maxiter and tolstagnation.
        let lambda_real = match config.population {
            Some(lambda) => lambda as f64,
            None => 4.0 + 3.0 * (n.max(1) as f64).ln(),
        };
        Cmaes::with_real_population(x0, sigma0, config, lambda_real)
    }

    /// As [`Cmaes::new`], with pycma's real-valued population size (λ = ⌊λ_real⌋; λ_real
    /// enters the default `max_iterations` and `tolstagnation`). Used by IPOP restarts.
    pub(crate) fn with_real_population(
        x0: &[f64],
        sigma0: f64,
        config: &CmaesConfig,
        lambda_real: f64,
    ) -> Result<Cmaes, CmaesError> {
        config.validate()?;
        let n = x0.len();
        if n == 0 {
            return Err(CmaesError::EmptyStart);
        }
        if !(sigma0.is_finite() && sigma0 > 0.0) {
            return Err(CmaesError::InvalidSigma0(sigma0));
        }
        if let Some((index, &value)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CmaesError::NonFiniteStart { index, value });
        }
        let lambda = lambda_real.floor() as usize;
        if lambda < 3 {
            return Err(CmaesError::InvalidConfig(format!(
                "population must be at least 3, got {lambda}"
            )));
        }
        let transform = match &config.bounds {
            Some(bounds) => {
                bounds.validate(Some(n))?;
                Some(BoxTransform::new(bounds, n))
            }
            None => None,
        };
        let mut mean = x0.to_vec();
        let mut max_std = vec![f64::INFINITY; n];
        if let Some(t) = &transform {
            // The genotype mean is T⁻¹(x0) (pycma `gp.geno(x0, from_bounds=inverse)`).
            if let Err(index) = t.inverse(x0, &mut mean) {
                return Err(CmaesError::StartOutOfBounds {
                    index,
                    value: x0[index],
                    lower: t.lower()[index],
                    upper: t.upper()[index],
                });
            }
            for i in 0..n {
                // pycma maxstd = (ub − lb) · maxstd_boundrange.
                max_std[i] = (t.upper()[i] - t.lower()[i]) * config.max_std_bound_fraction;
            }
        }
        let params = StrategyParameters::new(n, lambda, config.preset, config.active);
        // C_0 = diag(exp(jitter · i / n)): pycma's guard against equal eigenvalues.
        let mut covariance = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            covariance[(i, i)] = ((params.initial_variance_jitter / n as f64) * i as f64).exp();
        }
        // B = I and D = √diag(C_0), sorted ascending (already ascending).
        let eigenvectors = DMatrix::<f64>::identity(n, n);
        let axis: Vec<f64> = (0..n).map(|i| covariance[(i, i)].sqrt()).collect();
        let nf = n as f64;
        // pycma maxiter = 100 + 150 (n+3)² // √popsize.
        let max_iterations = config.max_iterations.unwrap_or_else(|| {
            100 + (150.0 * (nf + 3.0).powi(2) / lambda_real.sqrt()).floor() as usize
        });
        // pycma tolstagnation = int(100 + 100 n^1.5 / popsize).
        let tolstagnation = config
            .tolstagnation
            .unwrap_or_else(|| (100.0 + 100.0 * nf.powf(1.5) / lambda_real) as usize);
        let mut mean_phenotype = mean.clone();
        if let Some(t) = &transform {
            t.transform(&mean, &mut mean_phenotype);
        }
        let mut es = Cmaes {
            config: config.clone(),
            params,
            transform,
            max_std,
            max_iterations,
            tolstagnation,
            sigma0,
            sigma: sigma0,
            mean_stagnation: MeanStagnation::new(&mean),
            mean_genotype: mean,
            mean_phenotype,
            scaling: vec![1.0; n],
            covariance,
            eigenvectors,
            axis,
            count_updates: 0,
            updates_at_decomposition: 0,
            path_sigma: vec![0.0; n],
            path_c: vec![0.0; n],
            iteration: 0,
            evaluations: 0,
            pending: Vec::new(),
            best: None,
            history: FitnessHistory::default(),
            stop_reasons: Vec::new(),
        };
        es.limit_coordinate_stds();
        Ok(es)
    }

    /// Dimension n of the search space.
    pub fn dimension(&self) -> usize {
        self.mean_genotype.len()
    }

    /// Population size λ.
    pub fn population(&self) -> usize {
        self.params.lambda
    }

    /// The derived strategy parameters (weights, learning rates, damping).
    pub fn parameters(&self) -> &StrategyParameters {
        &self.params
    }

    /// The configuration this run was built with.
    pub fn config(&self) -> &CmaesConfig {
        &self.config
    }

    /// Distribution mean as a feasible point, T(m) (equal to the genotype mean without bounds).
    pub fn mean(&self) -> &[f64] {
        &self.mean_phenotype
    }

    /// Distribution mean m in the unbounded genotype space.
    pub fn mean_genotype(&self) -> &[f64] {
        &self.mean_genotype
    }

    /// Step size σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Covariance matrix C (without σ² and the diagonal scaling).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }

    /// Eigenvectors B of the last decomposition of C, one per column, ordered as
    /// [`axis_lengths`](Cmaes::axis_lengths).
    pub fn eigenvectors(&self) -> &DMatrix<f64> {
        &self.eigenvectors
    }

    /// Axis lengths D (square roots of the eigenvalues of C), ascending, from the last
    /// decomposition.
    pub fn axis_lengths(&self) -> &[f64] {
        &self.axis
    }

    /// Step-size evolution path p_σ.
    pub fn path_sigma(&self) -> &[f64] {
        &self.path_sigma
    }

    /// Covariance evolution path p_c.
    pub fn path_c(&self) -> &[f64] {
        &self.path_c
    }

    /// Diagonal scaling s of the sampled steps (pycma `sigma_vec`; ones unless the
    /// bound-range std cap shrank a coordinate).
    pub fn coordinate_scaling(&self) -> &[f64] {
        &self.scaling
    }

    /// Coordinate standard deviations σ s_i √C_ii, in units of x.
    pub fn coordinate_stds(&self) -> Vec<f64> {
        (0..self.dimension())
            .map(|i| self.sigma * self.scaling[i] * self.covariance[(i, i)].sqrt())
            .collect()
    }

    /// Best candidate told so far (a phenotype) and its cost.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        self.best.as_ref().map(|b| (b.phenotype.as_slice(), b.cost))
    }

    /// 1-based number of the evaluation that produced [`best`](Cmaes::best).
    pub fn best_evaluation(&self) -> Option<usize> {
        self.best.as_ref().map(|b| b.evaluation)
    }

    /// Number of costs told so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Number of completed generations (calls of `tell`).
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// The first termination criterion that held after the last `tell`, in pycma's order.
    pub fn stop(&self) -> Option<StopReason> {
        self.stop_reasons.first().copied()
    }

    /// Every termination criterion that held after the last `tell`.
    pub fn stop_reasons(&self) -> &[StopReason] {
        &self.stop_reasons
    }

    /// Brings B and D up to date with C if enough updates accumulated (pycma's lazy
    /// `update_now`); `ask` calls this before sampling.
    pub fn ensure_decomposed(&mut self) {
        let gap = self.params.lazy_update_gap;
        let since = self.count_updates - self.updates_at_decomposition;
        if (self.count_updates as f64) < self.updates_at_decomposition as f64 + gap
            || (gap == 0.0 && since == 0)
        {
            return;
        }
        self.decompose();
        self.updates_at_decomposition = self.count_updates;
    }

    /// Symmetrises C and decomposes it into B D² Bᵀ with ascending D (pycma `_decompose_C`).
    fn decompose(&mut self) {
        let n = self.dimension();
        for i in 0..n {
            for j in 0..i {
                let v = (self.covariance[(i, j)] + self.covariance[(j, i)]) / 2.0;
                self.covariance[(i, j)] = v;
                self.covariance[(j, i)] = v;
            }
        }
        let mut axis_old = self.axis.clone();
        // pycma retries after adding min(D_old)² to the diagonal when C is not positive
        // definite; a bounded number of retries guards against NaN entries.
        for _ in 0..32 {
            let eig = SymmetricEigen::new(self.covariance.clone());
            if eig.eigenvalues.iter().all(|&v| v > 0.0 && v.is_finite()) {
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
                for (k, &src) in order.iter().enumerate() {
                    self.axis[k] = eig.eigenvalues[src].sqrt();
                    self.eigenvectors
                        .set_column(k, &eig.eigenvectors.column(src));
                }
                return;
            }
            let min_d2 = axis_old
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min)
                .powi(2);
            for i in 0..n {
                self.covariance[(i, i)] += min_d2;
            }
            for d in axis_old.iter_mut() {
                *d = (*d * *d + min_d2).sqrt();
            }
        }
    }

    /// Samples λ candidates (step 1) with standard normal draws from `rng` and returns their
    /// phenotypes, feasible when bounds are set. The draws are taken candidate by candidate,
    /// coordinate by coordinate (the layout of pycma's `randn(λ, n)`).
    pub fn ask<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Vec<Vec<f64>> {
        let (lambda, n) = (self.params.lambda, self.dimension());
        let draws: Vec<Vec<f64>> = (0..lambda)
            .map(|_| (0..n).map(|_| rng.sample(StandardNormal)).collect())
            .collect();
        self.sample_from_draws(&draws)
    }

    /// Like [`ask`](Cmaes::ask), with the standard normal draws z_k given (one row per
    /// candidate, any number of rows). Makes a generation reproducible against pycma.
    pub fn ask_from_draws(&mut self, draws: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CmaesError> {
        let n = self.dimension();
        if let Some(row) = draws.iter().find(|z| z.len() != n) {
            return Err(CmaesError::DimensionMismatch {
                what: "a row of draws",
                expected: n,
                got: row.len(),
            });
        }
        Ok(self.sample_from_draws(draws))
    }

    fn sample_from_draws(&mut self, draws: &[Vec<f64>]) -> Vec<Vec<f64>> {
        self.ensure_decomposed();
        let n = self.dimension();
        self.pending.clear();
        let mut out = Vec::with_capacity(draws.len());
        let mut dz = vec![0.0; n];
        for z in draws {
            for i in 0..n {
                dz[i] = self.axis[i] * z[i];
            }
            let mut genotype = vec![0.0; n];
            for j in 0..n {
                // y = s ⊙ B (D z), x = m + σ y (eqs. 38–40).
                let mut bdz = 0.0;
                for i in 0..n {
                    bdz += self.eigenvectors[(j, i)] * dz[i];
                }
                genotype[j] = self.mean_genotype[j] + self.sigma * (self.scaling[j] * bdz);
            }
            let mut phenotype = genotype.clone();
            if let Some(t) = &self.transform {
                t.transform(&genotype, &mut phenotype);
            }
            out.push(phenotype.clone());
            self.pending.push(Sample {
                genotype,
                phenotype,
            });
        }
        out
    }

    /// ‖C^{−1/2} v‖ with the last decomposition: √Σ_i ((Bᵀ v)_i / D_i)² (pycma `sm.norm`).
    fn mahalanobis(&self, v: &[f64]) -> f64 {
        let n = self.dimension();
        let mut sum = 0.0;
        for i in 0..n {
            let mut btv = 0.0;
            for j in 0..n {
                btv += self.eigenvectors[(j, i)] * v[j];
            }
            let q = btv / self.axis[i];
            sum += q * q;
        }
        sum.sqrt()
    }

    /// Genotype of a told candidate: the stored one if it was asked for, else the inverse
    /// transform clipped to Mahalanobis length √n + 2n/(n+2) (pycma `repair_genotype`).
    fn genotype_of(
        &self,
        index: usize,
        candidate: &[f64],
        used: &mut [bool],
    ) -> Result<Vec<f64>, CmaesError> {
        let found = self.pending.iter().enumerate().position(|(k, s)| {
            !used[k]
                && s.phenotype
                    .iter()
                    .zip(candidate)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        });
        if let Some(k) = found {
            used[k] = true;
            return Ok(self.pending[k].genotype.clone());
        }
        let n = self.dimension();
        let mut x = candidate.to_vec();
        if let Some(t) = &self.transform
            && let Err(coordinate) = t.inverse(candidate, &mut x)
        {
            return Err(CmaesError::CandidateOutOfBounds {
                candidate: index,
                coordinate,
                value: candidate[coordinate],
            });
        }
        let dx: Vec<f64> = (0..n)
            .map(|i| (x[i] - self.mean_genotype[i]) / self.scaling[i])
            .collect();
        let upper = (n as f64).sqrt() + 2.0 * n as f64 / (n as f64 + 2.0);
        let fac = self.mahalanobis(&dx) / self.sigma / upper;
        if fac > 1.0 {
            for i in 0..n {
                x[i] = (x[i] - self.mean_genotype[i]) / fac + self.mean_genotype[i];
            }
        }
        Ok(x)
    }

    /// Updates the distribution from the costs of `candidates` (lower is better) and returns
    /// a summary. Candidates are usually those of the last `ask`, in any order; NaN costs
    /// are replaced by the median of the others (as pycma does).
    pub fn tell(
        &mut self,
        candidates: &[Vec<f64>],
        costs: &[f64],
    ) -> Result<Generation, CmaesError> {
        let n = self.dimension();
        let lam = candidates.len();
        if costs.len() != lam {
            return Err(CmaesError::DimensionMismatch {
                what: "costs",
                expected: lam,
                got: costs.len(),
            });
        }
        let needed = self.params.mu.max(3);
        if lam < needed {
            return Err(CmaesError::TooFewCandidates { needed, got: lam });
        }
        if let Some(c) = candidates.iter().find(|c| c.len() != n) {
            return Err(CmaesError::DimensionMismatch {
                what: "a candidate",
                expected: n,
                got: c.len(),
            });
        }
        let mut costs = costs.to_vec();
        if costs.iter().any(|c| c.is_nan()) {
            let finite: Vec<f64> = costs.iter().copied().filter(|c| !c.is_nan()).collect();
            if finite.is_empty() {
                return Err(CmaesError::AllCostsNan);
            }
            let m = super::termination::median(&finite);
            for c in costs.iter_mut().filter(|c| c.is_nan()) {
                *c = m;
            }
        }
        let mut used = vec![false; self.pending.len()];
        let mut genotypes = Vec::with_capacity(lam);
        for (k, c) in candidates.iter().enumerate() {
            genotypes.push(self.genotype_of(k, c, &mut used)?);
        }

        // Bookkeeping: counters, best, ranking, histories.
        self.iteration += 1;
        self.evaluations += lam;
        let g = self.iteration;
        let mut min_idx = 0;
        for k in 1..lam {
            if costs[k] < costs[min_idx] {
                min_idx = k;
            }
        }
        if self.best.as_ref().is_none_or(|b| costs[min_idx] < b.cost) {
            self.best = Some(Best {
                phenotype: candidates[min_idx].clone(),
                cost: costs[min_idx],
                evaluation: self.evaluations - lam + min_idx + 1,
            });
        }
        let mut order: Vec<usize> = (0..lam).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b])); // stable: ties keep order
        let sorted: Vec<f64> = order.iter().map(|&k| costs[k]).collect();
        let lambda = self.params.lambda as f64;
        self.history
            .record(&sorted, g, 10.0 + 30.0 * n as f64 / lambda);
        let flat = match self.config.flat_fitness {
            // Hansen: f_{1:λ} == f_{⌈0.7λ⌉:λ}.
            FlatFitness::WidenSigma { .. } => {
                sorted[0] == sorted[((0.7 * lam as f64).ceil() as usize).clamp(1, lam) - 1]
            }
            // pycma: not f_{1:λ} < f_{⌊0.75λ⌋+1:λ} (costs are ascending and NaN-free here).
            FlatFitness::Stop { .. } => sorted[0] >= sorted[(0.75 * lam as f64) as usize],
        };
        if flat {
            self.history.flat_iterations += 1;
        } else {
            self.history.flat_iterations = 0;
        }

        let p = &self.params;
        let (cs, cc, mueff) = (p.cs, p.cc, p.mueff);
        let mean_old = self.mean_genotype.clone();
        // Step 3, mean (eq. 41): m' = Σ_{i≤μ} w_i x_{i:λ}.
        for j in 0..n {
            let mut m = 0.0;
            for i in 0..p.mu {
                m += p.weights[i] * genotypes[order[i]][j];
            }
            self.mean_genotype[j] = m;
        }
        // Δ = (m' − m)/s, the mean shift in the coordinates of C.
        let shift: Vec<f64> = (0..n)
            .map(|j| (self.mean_genotype[j] - mean_old[j]) / self.scaling[j])
            .collect();
        // Step 4, p_σ (eq. 43): C^{−1/2} Δ = B ((Bᵀ Δ) / D), times √μ_eff / σ.
        let mut inv_sqrt = vec![0.0; n];
        for i in 0..n {
            let mut btd = 0.0;
            for j in 0..n {
                btd += self.eigenvectors[(j, i)] * shift[j];
            }
            let q = btd / self.axis[i];
            for j in 0..n {
                inv_sqrt[j] += self.eigenvectors[(j, i)] * q;
            }
        }
        let ps_in = (cs * (2.0 - cs)).sqrt();
        let shift_scale = mueff.sqrt() / self.sigma;
        for j in 0..n {
            self.path_sigma[j] =
                (1.0 - cs) * self.path_sigma[j] + ps_in * (inv_sqrt[j] * shift_scale);
        }
        // Step 5, h_σ with g counted after the increment.
        let ps_sq: f64 = self.path_sigma.iter().map(|v| v * v).sum();
        let correction = 1.0 - (1.0 - cs).powf(2.0 * g as f64);
        let nf = n as f64;
        let hsig = match p.hsig_rule {
            HsigRule::SquaredLength => ps_sq / correction / nf - 1.0 < 1.0 + 4.0 / (nf + 1.0),
            HsigRule::PathLength => {
                ps_sq.sqrt() / correction.sqrt() < (1.4 + 2.0 / (nf + 1.0)) * p.chi_n
            }
        };
        let h = if hsig { 1.0 } else { 0.0 };
        // c_1a = c_1 (1 − (1 − h_σ²) c_c (2 − c_c)), the variance loss of a stalled p_c.
        let c1 = p.c1;
        let cmu = p.cmu;
        let c1a = c1 * (1.0 - (1.0 - h * h) * cc * (2.0 - cc));
        // Step 6, p_c (eq. 45).
        let pc_in = h * ((cc * (2.0 - cc) * mueff).sqrt() / self.sigma);
        for j in 0..n {
            self.path_c[j] = (1.0 - cc) * self.path_c[j] + pc_in * shift[j];
        }
        // Step 7, covariance (eqs. 46–47), as pycma's `sampler.update`: vectors
        // [√(c_1/c_1a) p_c, y_{1:λ}, …] with weights [c_1a, c_μ w_1, …, c_μ w_λ].
        if c1a + cmu > 0.0 {
            let w = p.weights_for(lam);
            let mut vectors: Vec<Vec<f64>> = Vec::with_capacity(lam + 1);
            let mut coef: Vec<f64> = Vec::with_capacity(lam + 1);
            let f = (c1 / (c1a + 1e-23)).sqrt();
            vectors.push(self.path_c.iter().map(|v| f * v).collect());
            coef.push(c1a);
            for (i, &k) in order.iter().enumerate() {
                vectors.push(
                    (0..n)
                        .map(|j| (genotypes[k][j] - mean_old[j]) / (self.sigma * self.scaling[j]))
                        .collect(),
                );
                coef.push(cmu * w[i]);
            }
            // Decay 1 − c_1a − c_μ Σ w_j (zero with the default weights while h_σ = 1).
            let decay = 1.0 - coef.iter().sum::<f64>();
            // Negative weights: w° = w n / (‖C^{−1/2} y‖ + ε)² (eq. 46).
            let eps = p.mahalanobis_epsilon;
            for k in 0..coef.len() {
                if coef[k] < 0.0 {
                    let norm = self.mahalanobis(&vectors[k]);
                    coef[k] *= nf / (norm + eps).powi(2);
                }
            }
            for a in 0..n {
                for b in 0..n {
                    let mut acc = 0.0;
                    for k in 0..coef.len() {
                        acc += coef[k] * vectors[k][a] * vectors[k][b];
                    }
                    self.covariance[(a, b)] = self.covariance[(a, b)] * decay + acc;
                }
            }
            self.count_updates += 1;
        }
        // Step 8, σ (eq. 44): σ ← σ exp(clip((c_σ/d_σ)(‖p_σ‖/E‖N‖ − 1))).
        let log_change = ((ps_sq.sqrt() / p.chi_n - 1.0) * cs / p.damps)
            .clamp(-p.max_log_sigma_change, p.max_log_sigma_change);
        self.sigma *= log_change.exp();
        // Step 9, flat fitness: σ ← σ exp(0.2 + c_σ/d_σ) (Hansen's plateau rule).
        if flat && matches!(self.config.flat_fitness, FlatFitness::WidenSigma { .. }) {
            self.sigma *= (0.2 + cs / p.damps).exp();
        }
        // Step 10, coordinate std cap.
        self.limit_coordinate_stds();
        self.mean_stagnation.update(
            &self.mean_genotype,
            self.config.tolxstagnation_delta,
            self.config.tolxstagnation_iterations,
            self.config.tolxstagnation_fraction,
        );
        match &self.transform {
            Some(t) => t.transform(&self.mean_genotype, &mut self.mean_phenotype),
            None => self.mean_phenotype.copy_from_slice(&self.mean_genotype),
        }
        self.pending.clear();
        self.update_stop_reasons(&sorted);

        let axis_ratio = self.axis[n - 1] / self.axis[0];
        Ok(Generation {
            iteration: g,
            evaluations: self.evaluations,
            best_cost: sorted[0],
            median_cost: super::termination::median_of_sorted(&sorted),
            best_ever_cost: self.best.as_ref().map_or(f64::INFINITY, |b| b.cost),
            sigma: self.sigma,
            axis_ratio,
            hsig,
            flat_fitness: flat,
            stop: self.stop(),
        })
    }

    /// Shrinks s_i where σ s_i √C_ii exceeds the cap (pycma `_stds_into_limits`; in the first
    /// two generations the cap is relaxed by exp(jitter) for the jittered C_0).
    fn limit_coordinate_stds(&mut self) {
        let relax = if self.iteration <= 2 {
            self.params.initial_variance_jitter.exp()
        } else {
            1.0
        };
        for i in 0..self.dimension() {
            let cap = self.max_std[i];
            if !cap.is_finite() {
                continue;
            }
            let std = self.sigma * (self.scaling[i] * self.covariance[(i, i)].sqrt());
            if std > cap * relax && std.is_finite() && std > 0.0 {
                self.scaling[i] *= cap / std;
            }
        }
    }

    /// Evaluates the termination criteria of docs/CMAES.md §1.6 in pycma's order.
    fn update_stop_reasons(&mut self, sorted_costs: &[f64]) {
        let n = self.dimension();
        let cfg = &self.config;
        let mut reasons = Vec::new();
        let stds = self.coordinate_stds();
        let best_cost = self.best.as_ref().map_or(f64::INFINITY, |b| b.cost);
        if cfg.ftarget.is_some_and(|target| best_cost <= target) {
            reasons.push(StopReason::Ftarget);
        }
        // pycma: countevals − 1 ≥ maxfevals.
        if let Some(max) = cfg.max_evaluations
            && self.evaluations > max
        {
            reasons.push(StopReason::MaxEvaluations);
        }
        if self.iteration >= self.max_iterations {
            reasons.push(StopReason::MaxIterations);
        }
        if stds.iter().any(|&s| s > self.sigma0 * cfg.tolfacupx) {
            reasons.push(StopReason::TolFacUpX);
        }
        if stds.iter().all(|&s| s < cfg.tolx)
            && (0..n).all(|i| self.sigma * (self.scaling[i] * self.path_c[i]).abs() < cfg.tolx)
        {
            reasons.push(StopReason::TolX);
        }
        let recent = &self.history.recent_best;
        if range(sorted_costs) < cfg.tolfun && range(recent) < cfg.tolfun {
            reasons.push(StopReason::TolFun);
        }
        if recent.len() > 9 && range(recent) < cfg.tolfunhist {
            reasons.push(StopReason::TolFunHist);
        }
        if self.stagnated() {
            reasons.push(StopReason::TolStagnation);
        }
        if self
            .mean_stagnation
            .stagnated(cfg.tolxstagnation_iterations, cfg.tolxstagnation_fraction)
        {
            reasons.push(StopReason::TolXStagnation);
        }
        let max_axis = self.axis[n - 1];
        if self.sigma / self.sigma0 / max_axis > cfg.tolupsigma {
            reasons.push(StopReason::TolUpSigma);
        }
        // pycma tests `any(idx)` of the indices, which misses coordinate 0; we test them all.
        if (0..n).any(|i| self.mean_genotype[i] == self.mean_genotype[i] + 0.2 * stds[i]) {
            reasons.push(StopReason::NoEffectCoordinate);
        }
        let axis_index = self.iteration % n;
        if (0..n).all(|j| {
            self.mean_genotype[j]
                == self.mean_genotype[j]
                    + 0.1
                        * self.sigma
                        * self.axis[axis_index]
                        * self.scaling[j]
                        * self.eigenvectors[(j, axis_index)]
        }) {
            reasons.push(StopReason::NoEffectAxis);
        }
        if self.axis[n - 1] > cfg.tolconditioncov.sqrt() * self.axis[0] {
            reasons.push(StopReason::TolConditionCov);
        }
        let tolerated = match cfg.flat_fitness {
            FlatFitness::WidenSigma {
                tolerated_iterations,
            }
            | FlatFitness::Stop {
                tolerated_iterations,
            } => tolerated_iterations,
        };
        if self.history.flat_iterations > tolerated {
            reasons.push(StopReason::TolFlatFitness);
        }
        self.stop_reasons = reasons;
    }

    /// pycma's `tolstagnation`: no improvement of the best and median costs over the window.
    fn stagnated(&self) -> bool {
        let h = &self.history;
        let nf = self.dimension() as f64;
        let lambda = self.params.lambda as f64;
        let window = self.tolstagnation as f64;
        let l = (window / 5.0 / 2.0).max(h.sparse_best.len() as f64 / 10.0);
        if l > self.iteration as f64 {
            return false;
        }
        let l = l as usize;
        let best_evaluation = self.best.as_ref().map_or(0, |b| b.evaluation);
        self.iteration as f64 > nf * (5.0 + 100.0 / lambda)
            && (self.evaluations - best_evaluation) as f64 / lambda > window / 2.0
            && h.sparse_best.len() > 100
            && 2 * l < h.sparse_best.len()
            && super::termination::median(&h.sparse_median[..l])
                >= super::termination::median(&h.sparse_median[l..2 * l])
            && super::termination::median(&h.sparse_best[..l])
                >= super::termination::median(&h.sparse_best[l..2 * l])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmaes::{BoxBounds, Preset};
    use rand::SeedableRng;

    fn bounded(n: usize) -> Cmaes {
        let config = CmaesConfig {
            bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
            ..CmaesConfig::default()
        };
        Cmaes::new(&vec![0.9; n], 0.5, &config).unwrap()
    }

    #[test]
    fn told_candidates_reuse_the_asked_genotypes_in_any_order() {
        let mut es = bounded(3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut cands = es.ask(&mut rng);
        let genotypes: Vec<Vec<f64>> = es.pending.iter().map(|s| s.genotype.clone()).collect();
        cands.reverse();
        let mut used = vec![false; cands.len()];
        for (k, c) in cands.iter().enumerate() {
            let g = es.genotype_of(k, c, &mut used).unwrap();
            assert_eq!(g, genotypes[cands.len() - 1 - k]);
        }
    }

    #[test]
    fn foreign_candidates_are_inverted_and_clipped_to_the_sampling_ellipsoid() {
        let mut es = bounded(2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let _ = es.ask(&mut rng);
        let mut used = vec![false; es.pending.len()];
        // Inside the identity region and close to the mean: the inverse is the identity.
        let near = es.genotype_of(0, &[0.85, 0.8], &mut used).unwrap();
        assert_eq!(near, vec![0.85, 0.8]);
        // Far away (in σ units): clipped to Mahalanobis length √n + 2n/(n+2) = √2 + 1.
        let far = es.genotype_of(0, &[-1.0, -1.0], &mut used).unwrap();
        let d: Vec<f64> = far
            .iter()
            .zip(es.mean_genotype())
            .map(|(a, b)| a - b)
            .collect();
        let length = es.mahalanobis(&d) / es.sigma();
        assert!((length - (2f64.sqrt() + 1.0)).abs() < 1e-12, "{length}");
        let outside = es.genotype_of(0, &[1.5, 0.0], &mut used);
        assert!(matches!(
            outside,
            Err(CmaesError::CandidateOutOfBounds { coordinate: 0, .. })
        ));
    }

    #[test]
    fn decomposition_is_lazy_for_the_pycma_preset_and_eager_for_the_tutorial() {
        // n = 300: pycma's gap 1/(c_1+c_μ)/n/10 is about 2 updates.
        let mut es = Cmaes::new(&[0.0; 300], 1.0, &CmaesConfig::default()).unwrap();
        assert!(es.parameters().lazy_update_gap > 1.0);
        es.count_updates = 1;
        es.ensure_decomposed();
        assert_eq!(es.updates_at_decomposition, 0);
        es.count_updates = es.parameters().lazy_update_gap.ceil() as usize;
        es.ensure_decomposed();
        assert_eq!(es.updates_at_decomposition, es.count_updates);
        let tutorial = CmaesConfig {
            preset: Preset::Tutorial,
            ..CmaesConfig::default()
        };
        let mut es = Cmaes::new(&[0.0; 40], 1.0, &tutorial).unwrap();
        es.ensure_decomposed();
        assert_eq!(
            es.updates_at_decomposition, 0,
            "nothing to do before an update"
        );
        es.count_updates = 1;
        es.ensure_decomposed();
        assert_eq!(es.updates_at_decomposition, 1);
    }
}
