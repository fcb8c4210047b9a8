//! The two tests of the paper, written to agree with scipy 1.17 to about 1e-12: the
//! Shapiro-Wilk test of normality and the two-sided Mann-Whitney U test. No I/O.

mod mann_whitney;
mod normal;
mod shapiro;

pub use mann_whitney::{MannWhitney, MwuMethod, mann_whitney_u};
pub use normal::{erfc, normal_cdf, normal_sf};
pub use shapiro::{MAX_SHAPIRO_N, ShapiroWilk, shapiro_wilk};

/// Why a test cannot be computed on the given samples.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StatsError {
    /// The sample is smaller than the test needs.
    #[error("the test needs at least {needed} values, got {got}")]
    TooFewValues {
        /// The minimum sample size.
        needed: usize,
        /// The size given.
        got: usize,
    },
    /// The sample is larger than the approximation is valid for.
    #[error("the test is valid for at most {max} values, got {got}")]
    TooManyValues {
        /// The maximum sample size.
        max: usize,
        /// The size given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("the sample holds a NaN or infinite value")]
    NonFinite,
    /// All values are equal, so W is undefined.
    #[error("all values are equal (zero range)")]
    ZeroRange,
    /// The exact Mann-Whitney distribution assumes no ties.
    #[error("the exact Mann-Whitney distribution needs samples without ties")]
    ExactWithTies,
    /// The exact Mann-Whitney counts would not fit in 128 bits.
    #[error(
        "samples of {n1} and {n2} values are too large for the exact Mann-Whitney distribution"
    )]
    ExactTooLarge {
        /// Size of the first sample.
        n1: usize,
        /// Size of the second sample.
        n2: usize,
    },
}
