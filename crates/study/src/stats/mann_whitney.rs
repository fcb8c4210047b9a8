//! Two-sided Mann-Whitney U test, as scipy's `stats.mannwhitneyu(alternative="two-sided",
//! use_continuity=True)`.
//!
//! U is the statistic of the first sample, `R1 - n1 (n1 + 1) / 2` with average ranks for
//! ties. The p-value comes from the exact null distribution of U, or from the normal
//! approximation with tie correction and continuity correction; [`MwuMethod::Auto`] picks
//! between them with scipy's rule: exact when one sample has at most 8 values and there are
//! no ties, asymptotic otherwise.

use super::{StatsError, normal::normal_sf};

/// Which null distribution gives the p-value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwuMethod {
    /// scipy's `method="auto"`: exact if `min(n1, n2) <= 8` and no ties, else asymptotic.
    Auto,
    /// The exact permutation distribution of U (no ties allowed).
    Exact,
    /// The normal approximation with tie and continuity corrections.
    Asymptotic,
}

impl MwuMethod {
    /// The name scipy uses for this method.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Exact => "exact",
            Self::Asymptotic => "asymptotic",
        }
    }
}

/// The result of a Mann-Whitney U test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MannWhitney {
    /// U of the first sample.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// The method actually used (never [`MwuMethod::Auto`]).
    pub method: MwuMethod,
}

/// Samples of at most this size (with no ties) get the exact p-value under `Auto`.
const AUTO_EXACT_MAX: usize = 8;

/// Two-sided Mann-Whitney U test of `x` against `y`.
///
/// # Errors
/// [`StatsError::TooFewValues`] for an empty sample, [`StatsError::NonFinite`],
/// [`StatsError::ExactWithTies`] when `Exact` is asked for tied data, and
/// [`StatsError::ExactTooLarge`] when the exact distribution would overflow 128-bit counts.
pub fn mann_whitney_u(x: &[f64], y: &[f64], method: MwuMethod) -> Result<MannWhitney, StatsError> {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return Err(StatsError::TooFewValues { needed: 1, got: 0 });
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(StatsError::NonFinite);
    }
    let (ranks, tie_sizes) = average_ranks(x.iter().chain(y).copied());
    let r1: f64 = ranks[..n1].iter().sum();
    let (n1f, n2f) = (n1 as f64, n2 as f64);
    let u1 = r1 - n1f * (n1f + 1.0) / 2.0;
    let u2 = n1f * n2f - u1;
    let has_ties = tie_sizes.iter().any(|&t| t > 1);

    let method = match method {
        MwuMethod::Auto if n1.min(n2) <= AUTO_EXACT_MAX && !has_ties => {
            // Beyond 128-bit counts scipy would still go exact in floating point; the normal
            // approximation is excellent there, so fall back to it rather than fail.
            if exact_is_representable(n1, n2) {
                MwuMethod::Exact
            } else {
                MwuMethod::Asymptotic
            }
        }
        MwuMethod::Auto => MwuMethod::Asymptotic,
        other => other,
    };
    // The two-sided p-value is twice the upper tail of the larger of U1 and U2.
    let u = u1.max(u2);
    let p = match method {
        MwuMethod::Exact => {
            if has_ties {
                return Err(StatsError::ExactWithTies);
            }
            // Without ties U is an integer; the rounding only removes floating-point noise.
            2.0 * exact_upper_tail(u.round() as u64, n1, n2)?
        }
        _ => {
            let n = n1f + n2f;
            let tie_term: f64 = tie_sizes
                .iter()
                .map(|&t| (t as f64).powi(3) - t as f64)
                .sum();
            let s = (n1f * n2f / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)))).sqrt();
            let numerator = u - n1f * n2f / 2.0 - 0.5;
            if s == 0.0 {
                // Every value tied: U sits on its mean, nothing to test (scipy gets 1 too).
                1.0
            } else {
                2.0 * normal_sf(numerator / s)
            }
        }
    };
    Ok(MannWhitney {
        u: u1,
        p: p.clamp(0.0, 1.0),
        method,
    })
}

/// Average ranks (1-based) in input order, and the size of every group of tied values.
fn average_ranks(values: impl Iterator<Item = f64>) -> (Vec<f64>, Vec<usize>) {
    let values: Vec<f64> = values.collect();
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Positions start..end hold ranks start+1..=end; their mean is (start+1+end)/2.
        let rank = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        ties.push(end - start);
        start = end;
    }
    (ranks, ties)
}

/// C(n1 + n2, n1) as a u128, or None on overflow.
fn binomial(n1: usize, n2: usize) -> Option<u128> {
    let k = n1.min(n2) as u128;
    let n = (n1 + n2) as u128;
    let mut c: u128 = 1;
    for i in 0..k {
        // c * (n - i) / (i + 1) stays an integer at every step.
        c = c.checked_mul(n - i)? / (i + 1);
    }
    Some(c)
}

fn exact_is_representable(n1: usize, n2: usize) -> bool {
    // The Gaussian-binomial recursion keeps signed intermediates up to the total count.
    binomial(n1, n2).is_some_and(|c| c <= i128::MAX as u128)
}

/// P(U >= k) under the null hypothesis, from the exact counts of U.
fn exact_upper_tail(k: u64, n1: usize, n2: usize) -> Result<f64, StatsError> {
    let total = binomial(n1, n2)
        .filter(|&c| c <= i128::MAX as u128)
        .ok_or(StatsError::ExactTooLarge { n1, n2 })?;
    let mn = (n1 * n2) as u64;
    if k > mn {
        return Ok(0.0);
    }
    let freqs = u_frequencies(n1, n2);
    // The distribution is symmetric, P(U >= k) = P(U <= mn - k): sum the short side.
    let upto = (mn - k) as usize;
    let count: i128 = freqs[..=upto].iter().sum();
    Ok(count as f64 / total as f64)
}

/// Number of ways each U = 0..=n1 n2 arises: the coefficients of the Gaussian binomial
/// [n1 + n2 choose m]_q, built as prod_{j=1..m} (1 - q^(n+j)) / (1 - q^j) with
/// m = min(n1, n2), n = max(n1, n2), in exact integer arithmetic.
fn u_frequencies(n1: usize, n2: usize) -> Vec<i128> {
    let (m, n) = (n1.min(n2), n1.max(n2));
    let mut poly = vec![0i128; m * n + 1];
    poly[0] = 1;
    for j in 1..=m {
        // Multiply by (1 - q^(n+j)). The quotient's coefficients up to degree j n depend only
        // on the product's up to j n, so higher terms are never formed.
        let shift = n + j;
        for d in (shift..=j * n).rev() {
            poly[d] -= poly[d - shift];
        }
        // Divide by (1 - q^j): a running sum with stride j; exact, of degree j n.
        for d in j..=(j * n) {
            poly[d] += poly[d - j];
        }
    }
    poly
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frequencies_are_gaussian_binomials() {
        // [5 choose 2]_q = 1 + q + 2q² + 2q³ + 2q⁴ + q⁵ + q⁶.
        assert_eq!(u_frequencies(2, 3), vec![1, 1, 2, 2, 2, 1, 1]);
        for (a, b) in [(1, 1), (3, 4), (8, 7), (5, 40)] {
            let f = u_frequencies(a, b);
            let total: i128 = f.iter().sum();
            assert_eq!(total as u128, binomial(a, b).unwrap(), "({a}, {b})");
            assert!(
                f.iter().all(|&c| c > 0),
                "({a}, {b}) has a non-positive count"
            );
            let rev: Vec<i128> = f.iter().rev().copied().collect();
            assert_eq!(f, rev, "({a}, {b}) not symmetric");
        }
    }

    #[test]
    fn ranks_average_ties() {
        let (r, t) = average_ranks([3.0, 1.0, 3.0, 2.0, 3.0].into_iter());
        assert_eq!(r, vec![4.0, 1.0, 4.0, 2.0, 4.0]);
        assert_eq!(t, vec![1, 1, 3]);
    }

    #[test]
    fn complete_separation_exact() {
        // Only one of C(6,3) = 20 orderings is this extreme on each side: p = 2/20.
        let r = mann_whitney_u(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0], MwuMethod::Auto).unwrap();
        assert_eq!(r.method, MwuMethod::Exact);
        assert_eq!(r.u, 0.0);
        assert!((r.p - 0.1).abs() < 1e-15);
        let s = mann_whitney_u(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0], MwuMethod::Auto).unwrap();
        assert_eq!(s.u, 9.0);
        assert!((s.p - 0.1).abs() < 1e-15);
    }

    #[test]
    fn auto_picks_like_scipy() {
        let a: Vec<f64> = (0..9).map(f64::from).collect();
        let b: Vec<f64> = (0..9).map(|i| f64::from(i) + 0.5).collect();
        assert_eq!(
            mann_whitney_u(&a, &b, MwuMethod::Auto).unwrap().method,
            MwuMethod::Asymptotic
        );
        assert_eq!(
            mann_whitney_u(&a[..8], &b, MwuMethod::Auto).unwrap().method,
            MwuMethod::Exact
        );
        assert_eq!(
            mann_whitney_u(&[1.0, 2.0], &[2.0, 3.0], MwuMethod::Auto)
                .unwrap()
                .method,
            MwuMethod::Asymptotic
        );
    }

    #[test]
    fn errors_and_degenerate_cases() {
        assert!(matches!(
            mann_whitney_u(&[], &[1.0], MwuMethod::Auto),
            Err(StatsError::TooFewValues { .. })
        ));
        assert_eq!(
            mann_whitney_u(&[1.0], &[f64::INFINITY], MwuMethod::Auto),
            Err(StatsError::NonFinite)
        );
        assert_eq!(
            mann_whitney_u(&[1.0, 2.0], &[2.0], MwuMethod::Exact),
            Err(StatsError::ExactWithTies)
        );
        let all_tied = mann_whitney_u(&[2.0; 4], &[2.0; 5], MwuMethod::Auto).unwrap();
        assert_eq!((all_tied.u, all_tied.p), (10.0, 1.0));
    }
}
