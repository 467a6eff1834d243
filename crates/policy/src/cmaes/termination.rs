//! Termination criteria of pycma's `_CMAStopDict._update` (docs/CMAES.md §1.6).

use serde::{Deserialize, Serialize};

/// Why a run stopped, named after pycma's option. Listed in pycma's checking order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The best cost reached `ftarget`.
    Ftarget,
    /// More than `max_evaluations` evaluations were used.
    MaxEvaluations,
    /// `max_iterations` generations were run.
    MaxIterations,
    /// A coordinate standard deviation grew beyond σ0 · `tolfacupx` (σ0 far too small).
    TolFacUpX,
    /// All coordinate standard deviations and σ·|p_c| are below `tolx`.
    TolX,
    /// The current and recent best costs span less than `tolfun`.
    TolFun,
    /// The recent best costs span less than `tolfunhist`.
    TolFunHist,
    /// Neither the best nor the median cost improved over the stagnation window.
    TolStagnation,
    /// The mean moved less than `tolxstagnation_delta` over the window.
    TolXStagnation,
    /// σ grew much faster than the largest axis of C ("creeping").
    TolUpSigma,
    /// Adding 0.2 σ √C_ii to a coordinate of the mean leaves it unchanged.
    NoEffectCoordinate,
    /// Adding 0.1 σ D_i b_i to the mean leaves it unchanged.
    NoEffectAxis,
    /// The condition number of C exceeds `tolconditioncov`.
    TolConditionCov,
    /// Too many consecutive generations with flat fitness.
    TolFlatFitness,
}

impl StopReason {
    /// pycma's key for this criterion (e.g. `"tolfun"`), used in the parity tables.
    pub fn pycma_name(self) -> &'static str {
        match self {
            StopReason::Ftarget => "ftarget",
            StopReason::MaxEvaluations => "maxfevals",
            StopReason::MaxIterations => "maxiter",
            StopReason::TolFacUpX => "tolfacupx",
            StopReason::TolX => "tolx",
            StopReason::TolFun => "tolfun",
            StopReason::TolFunHist => "tolfunhist",
            StopReason::TolStagnation => "tolstagnation",
            StopReason::TolXStagnation => "tolxstagnation",
            StopReason::TolUpSigma => "tolupsigma",
            StopReason::NoEffectCoordinate => "noeffectcoord",
            StopReason::NoEffectAxis => "noeffectaxis",
            StopReason::TolConditionCov => "tolconditioncov",
            StopReason::TolFlatFitness => "tolflatfitness",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.pycma_name())
    }
}

/// Cost histories kept for tolfun, tolfunhist and tolstagnation (pycma `es.fit`).
#[derive(Clone, Debug, Default)]
pub(crate) struct FitnessHistory {
    /// Best cost of the last 10 + 30n/λ generations, newest first (`fit.hist`).
    pub recent_best: Vec<f64>,
    /// Best cost of every 5th generation, newest first, at most 20 000 (`fit.histbest`).
    pub sparse_best: Vec<f64>,
    /// Median cost of every 5th generation, newest first (`fit.histmedian`).
    pub sparse_median: Vec<f64>,
    /// Consecutive flat generations so far (`fit.flatfit_iterations`).
    pub flat_iterations: usize,
}

impl FitnessHistory {
    /// Records one generation's sorted costs (pycma `tell2`, "fitness histories").
    pub fn record(&mut self, sorted_costs: &[f64], iteration: usize, max_recent: f64) {
        self.recent_best.insert(0, sorted_costs[0]);
        let median = median_of_sorted(sorted_costs);
        if iteration.is_multiple_of(5) {
            self.sparse_best.insert(0, sorted_costs[0]);
            self.sparse_median.insert(0, median);
        }
        if self.sparse_best.len() > 20_000 {
            self.sparse_best.pop();
            self.sparse_median.pop();
        }
        while self.recent_best.len() as f64 > max_recent {
            self.recent_best.pop();
        }
    }
}

/// Median of an ascending slice (the mean of the middle two for even length, as numpy).
pub(crate) fn median_of_sorted(sorted: &[f64]) -> f64 {
    let i = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[i]
    } else {
        (sorted[i - 1] + sorted[i]) / 2.0
    }
}

/// Median of an unsorted slice (numpy `np.median`).
pub(crate) fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    median_of_sorted(&v)
}

/// Range max − min of a slice (0 for an empty one).
pub(crate) fn range(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    if values.is_empty() { 0.0 } else { max - min }
}

/// pycma `_StopTolXStagnation`: stops when the mean stayed within δ·max(1, √(Δt/t*)) of a
/// reference point for more than t* = offset + fraction · count generations.
#[derive(Clone, Debug)]
pub(crate) struct MeanStagnation {
    reference: Vec<f64>,
    count: usize,
    count_at_reference: usize,
}

impl MeanStagnation {
    /// Starts with the initial mean as reference.
    pub fn new(mean: &[f64]) -> MeanStagnation {
        MeanStagnation {
            reference: mean.to_vec(),
            count: 0,
            count_at_reference: 0,
        }
    }

    fn time_threshold(&self, offset: f64, fraction: f64) -> f64 {
        offset + fraction * self.count as f64
    }

    /// Registers the mean after a generation.
    pub fn update(&mut self, mean: &[f64], delta: f64, offset: f64, fraction: f64) {
        self.count += 1;
        let age = (self.count - self.count_at_reference) as f64;
        let delta = delta
            * (age / self.time_threshold(offset, fraction))
                .max(1.0)
                .sqrt();
        let distance = self
            .reference
            .iter()
            .zip(mean)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        if delta < 0.0 || distance > delta {
            self.reference.copy_from_slice(mean);
            self.count_at_reference = self.count;
        }
    }

    /// True once the mean has stagnated for longer than the threshold.
    pub fn stagnated(&self, offset: f64, fraction: f64) -> bool {
        (self.count - self.count_at_reference) as f64 > self.time_threshold(offset, fraction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_and_ranges_follow_numpy() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(range(&[2.0, -1.0, 5.0]), 6.0);
        assert_eq!(range(&[]), 0.0);
    }

    #[test]
    fn recent_history_is_capped_and_sparse_history_every_fifth() {
        let mut h = FitnessHistory::default();
        for it in 1..=40 {
            h.record(&[it as f64, 100.0], it, 25.0);
        }
        assert_eq!(h.recent_best.len(), 25);
        assert_eq!(h.recent_best[0], 40.0);
        assert_eq!(
            h.sparse_best,
            vec![40.0, 35.0, 30.0, 25.0, 20.0, 15.0, 10.0, 5.0]
        );
        assert_eq!(h.sparse_median[0], 70.0);
    }

    #[test]
    fn mean_stagnation_fires_only_for_a_still_mean() {
        let mut s = MeanStagnation::new(&[0.0]);
        for k in 0..100 {
            s.update(&[k as f64 * 1e-3], 1e-9, 20.0, 0.1);
        }
        assert!(!s.stagnated(20.0, 0.1));
        for _ in 0..30 {
            s.update(&[0.5], 1e-9, 20.0, 0.1);
        }
        // 29 still generations < 20 + 0.1 * 130.
        assert!(!s.stagnated(20.0, 0.1));
        for _ in 0..20 {
            s.update(&[0.5], 1e-9, 20.0, 0.1);
        }
        assert!(s.stagnated(20.0, 0.1));
    }
}
