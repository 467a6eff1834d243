//! The error type of CMA-ES construction and of `tell`.

/// Errors of CMA-ES construction and of `tell`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CmaesError {
    /// A configuration value is out of range; the message names the field.
    #[error("invalid cmaes config: {0}")]
    InvalidConfig(String),
    /// The start point has no coordinates.
    #[error("x0 must have at least one coordinate")]
    EmptyStart,
    /// σ0 is not a finite positive number.
    #[error("sigma0 must be finite and positive, got {0}")]
    InvalidSigma0(f64),
    /// A coordinate of x0 is NaN or infinite.
    #[error("x0[{index}] must be finite, got {value}")]
    NonFiniteStart {
        /// Coordinate index.
        index: usize,
        /// Offending value.
        value: f64,
    },
    /// x0 lies outside the box bounds.
    #[error("x0[{index}] = {value} lies outside the bounds [{lower}, {upper}]")]
    StartOutOfBounds {
        /// Coordinate index.
        index: usize,
        /// Offending value.
        value: f64,
        /// Lower bound of that coordinate.
        lower: f64,
        /// Upper bound of that coordinate.
        upper: f64,
    },
    /// A vector has the wrong length.
    #[error("{what} has {got} entries, expected {expected}")]
    DimensionMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// `tell` got fewer candidates than μ (or than 3).
    #[error("tell needs at least {needed} candidates, got {got}")]
    TooFewCandidates {
        /// Minimum number.
        needed: usize,
        /// Number received.
        got: usize,
    },
    /// Every cost passed to `tell` was NaN.
    #[error("every cost passed to tell is NaN")]
    AllCostsNan,
    /// A candidate that was not asked for lies outside the bounds, so it has no genotype.
    #[error("candidate {candidate} has coordinate {coordinate} = {value} outside the bounds")]
    CandidateOutOfBounds {
        /// Candidate index in the `tell` call.
        candidate: usize,
        /// Coordinate index.
        coordinate: usize,
        /// Offending value.
        value: f64,
    },
}
