//! Shapiro-Wilk W test for normality: Royston's algorithm AS R94 (Applied Statistics 44,
//! 1995), the algorithm behind scipy's `stats.shapiro`, for complete (uncensored) samples.
//!
//! To agree with scipy to the last digits we follow it where the algorithm leaves room:
//! the sorted sample is shifted by the element at index n/2 of the *input order* before the
//! computation (scipy does this to reduce cancellation, gh-15777), the normal quantiles come
//! from AS 111 and the tail area from AS 66, exactly as AS R94 prescribes.

use super::StatsError;

/// Largest sample the approximation of AS R94 is valid for.
pub const MAX_SHAPIRO_N: usize = 5000;

/// The result of a Shapiro-Wilk test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapiroWilk {
    /// The W statistic, in (0, 1]; close to 1 for normal data.
    pub w: f64,
    /// The p-value of the null hypothesis that the sample comes from a normal distribution.
    pub p: f64,
}

// Polynomial coefficients of AS R94, lowest degree first.
/// Correction of the largest coefficient, a polynomial in 1/sqrt(n).
const C1: [f64; 6] = [0.0, 0.221_157, -0.147_981, -2.071_19, 4.434_685, -2.706_056];
/// Correction of the second largest coefficient, a polynomial in 1/sqrt(n).
const C2: [f64; 6] = [
    0.0, 0.042_981, -0.293_762, -1.752_461, 5.682_633, -3.582_633,
];
/// Mean and log-sd of the transformed W for 4 <= n <= 11, polynomials in n.
const C3: [f64; 4] = [0.544, -0.399_78, 0.025_054, -6.714e-4];
const C4: [f64; 4] = [1.3822, -0.778_57, 0.062_767, -0.002_032_2];
/// Mean and log-sd of log(1 - W) for n >= 12, polynomials in log(n).
const C5: [f64; 4] = [-1.5861, -0.310_82, -0.083_751, 0.003_891_5];
const C6: [f64; 3] = [-0.4803, -0.082_676, 0.003_030_2];
/// Upper bound of log(1 - W) for n <= 11 (linear in n).
const G: [f64; 2] = [-2.273, 0.459];
/// AS R94 reports this p-value when W is beyond the range of its approximation.
const SMALL: f64 = 1e-19;

/// Shapiro-Wilk test of `x` (3 <= n <= 5000, finite values, not all equal).
///
/// # Errors
/// [`StatsError::TooFewValues`], [`StatsError::TooManyValues`],
/// [`StatsError::NonFinite`] or [`StatsError::ZeroRange`].
pub fn shapiro_wilk(x: &[f64]) -> Result<ShapiroWilk, StatsError> {
    let n = x.len();
    if n < 3 {
        return Err(StatsError::TooFewValues { needed: 3, got: n });
    }
    if n > MAX_SHAPIRO_N {
        return Err(StatsError::TooManyValues {
            max: MAX_SHAPIRO_N,
            got: n,
        });
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(StatsError::NonFinite);
    }
    let shift = x[n / 2];
    let mut y: Vec<f64> = x.to_vec();
    y.sort_by(f64::total_cmp);
    for v in &mut y {
        *v -= shift;
    }

    let range = y[n - 1] - y[0];
    if range < SMALL {
        return Err(StatsError::ZeroRange);
    }
    let coef = full_coefficients(n);

    // Work on x/range, as AS R94 does, to keep the sums of squares well scaled.
    let nf = n as f64;
    let mean_a = coef.iter().sum::<f64>() / nf;
    let mean_x = y.iter().map(|v| v / range).sum::<f64>() / nf;
    let (mut ssa, mut ssx, mut sax) = (0.0, 0.0, 0.0);
    for (a, v) in coef.iter().zip(&y) {
        let da = a - mean_a;
        let dx = v / range - mean_x;
        ssa += da * da;
        ssx += dx * dx;
        sax += da * dx;
    }
    // 1 - W as a product of two sums, which loses no precision when W is close to 1.
    let root = (ssa * ssx).sqrt();
    let w1 = (root - sax) * (root + sax) / (ssa * ssx);
    let w = 1.0 - w1;

    if n == 3 {
        // Exact distribution for n = 3; W >= 3/4 in theory, clamp the rounding below it.
        if w < 0.75 {
            return Ok(ShapiroWilk { w: 0.75, p: 0.0 });
        }
        let p = 1.0 - 6.0 / std::f64::consts::PI * w.sqrt().acos();
        return Ok(ShapiroWilk { w, p });
    }

    let mut t = w1.ln();
    let (m, s) = if n <= 11 {
        let gamma = poly(&G, nf);
        if t >= gamma {
            return Ok(ShapiroWilk { w, p: SMALL });
        }
        t = -(gamma - t).ln();
        (poly(&C3, nf), poly(&C4, nf).exp())
    } else {
        let ln_n = nf.ln();
        (poly(&C5, ln_n), poly(&C6, ln_n).exp())
    };
    Ok(ShapiroWilk {
        w,
        p: alnorm_upper((t - m) / s),
    })
}

/// The n coefficients of W for a sorted sample of size n: antisymmetric, negative on the
/// lower half, zero in the middle when n is odd.
fn full_coefficients(n: usize) -> Vec<f64> {
    let half = half_coefficients(n);
    let mut coef = vec![0.0; n];
    for (i, a) in half.iter().enumerate() {
        coef[i] = -a;
        coef[n - 1 - i] = *a;
    }
    coef
}

/// The n/2 positive coefficients of AS R94: normal scores, with the one or two largest
/// replaced by Royston's polynomial approximations and the rest renormalised.
fn half_coefficients(n: usize) -> Vec<f64> {
    let nn2 = n / 2;
    if n == 3 {
        return vec![std::f64::consts::FRAC_1_SQRT_2];
    }
    let nf = n as f64;
    let an25 = nf + 0.25;
    let m: Vec<f64> = (0..nn2)
        .map(|i| ppnd((i as f64 + 1.0 - 0.375) / an25))
        .collect();
    let summ2 = 2.0 * m.iter().map(|v| v * v).sum::<f64>();
    let ssumm2 = summ2.sqrt();
    let rsn = 1.0 / nf.sqrt();
    let a1 = poly(&C1, rsn) - m[0] / ssumm2;

    let mut a = vec![0.0; nn2];
    let (first_scaled, fac) = if n > 5 {
        let a2 = -m[1] / ssumm2 + poly(&C2, rsn);
        let fac = ((summ2 - 2.0 * m[0] * m[0] - 2.0 * m[1] * m[1])
            / (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2))
            .sqrt();
        a[1] = a2;
        (2, fac)
    } else {
        (
            1,
            ((summ2 - 2.0 * m[0] * m[0]) / (1.0 - 2.0 * a1 * a1)).sqrt(),
        )
    };
    a[0] = a1;
    for i in first_scaled..nn2 {
        a[i] = -m[i] / fac;
    }
    a
}

/// c[0] + c[1] x + c[2] x² + ...
fn poly(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

/// Normal quantile, algorithm AS 111 (Beasley and Springer, 1977), which AS R94 uses for
/// its normal scores; about 7 significant digits, and scipy's W depends on these digits.
fn ppnd(p: f64) -> f64 {
    const SPLIT: f64 = 0.42;
    const A: [f64; 4] = [
        2.506_628_238_84,
        -18.615_000_625_29,
        41.391_197_735_34,
        -25.441_060_496_37,
    ];
    const B: [f64; 4] = [
        -8.473_510_930_90,
        23.083_367_437_43,
        -21.062_241_018_26,
        3.130_829_098_33,
    ];
    const C: [f64; 4] = [
        -2.787_189_311_38,
        -2.297_964_791_34,
        4.850_141_271_35,
        2.321_212_768_58,
    ];
    const D: [f64; 2] = [3.543_889_247_62, 1.637_067_818_97];
    let q = p - 0.5;
    if q.abs() <= SPLIT {
        let r = q * q;
        let num = q * (((A[3] * r + A[2]) * r + A[1]) * r + A[0]);
        let den = (((B[3] * r + B[2]) * r + B[1]) * r + B[0]) * r + 1.0;
        return num / den;
    }
    let r = if q > 0.0 { 1.0 - p } else { p };
    if r <= 0.0 {
        return 0.0;
    }
    let r = (-r.ln()).sqrt();
    let v = (((C[3] * r + C[2]) * r + C[1]) * r + C[0]) / ((D[1] * r + D[0]) * r + 1.0);
    if q < 0.0 { -v } else { v }
}

/// Upper normal tail area P(Z > x), algorithm AS 66 (Hill, 1973) with the extended upper
/// range (38 instead of 18.66) that scipy uses, as AS R94 does for its p-value.
fn alnorm_upper(x: f64) -> f64 {
    const LTONE: f64 = 7.0;
    const UTZERO: f64 = 38.0;
    const CON: f64 = 1.28;
    let (upper, z) = if x > 0.0 { (true, x) } else { (false, -x) };
    if !(z <= LTONE || (upper && z <= UTZERO)) {
        // Also catches NaN, which AS 66 sends to the lower branch.
        return if upper { 0.0 } else { 1.0 };
    }
    let y = 0.5 * z * z;
    let tail = if z <= CON {
        0.5 - z
            * (0.398_942_280_444
                - 0.399_903_438_504 * y
                    / (y + 5.758_854_804_58
                        - 29.821_355_780_8
                            / (y + 2.624_331_216_79 + 48.695_993_069_2 / (y + 5.928_857_244_38))))
    } else {
        0.398_942_280_385 * (-y).exp()
            / (z - 3.8052e-8
                + 1.000_006_153_02
                    / (z + 3.980_647_94e-4
                        + 1.986_153_813_64
                            / (z - 0.151_679_116_635
                                + 5.293_303_249_26
                                    / (z + 4.838_591_280_8
                                        - 15.150_897_245_1
                                            / (z + 0.742_380_924_027
                                                + 30.789_933_034 / (z + 3.990_194_170_11))))))
    };
    if upper { tail } else { 1.0 - tail }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_samples() {
        assert_eq!(
            shapiro_wilk(&[1.0, 2.0]),
            Err(StatsError::TooFewValues { needed: 3, got: 2 })
        );
        assert_eq!(
            shapiro_wilk(&[1.0, 1.0, 1.0, 1.0]),
            Err(StatsError::ZeroRange)
        );
        assert_eq!(
            shapiro_wilk(&[1.0, f64::NAN, 2.0]),
            Err(StatsError::NonFinite)
        );
        let big = vec![0.5; MAX_SHAPIRO_N + 1];
        assert!(matches!(
            shapiro_wilk(&big),
            Err(StatsError::TooManyValues { .. })
        ));
    }

    #[test]
    fn coefficients_are_normalised() {
        for n in [4, 5, 6, 11, 12, 50, 1000] {
            let c = full_coefficients(n);
            let ss: f64 = c.iter().map(|v| v * v).sum();
            assert!((ss - 1.0).abs() < 1e-12, "n={n}: sum of squares {ss}");
            assert!(c[0] < 0.0 && c[n - 1] > 0.0);
        }
    }

    #[test]
    fn as66_and_as111_are_accurate_enough() {
        assert!((alnorm_upper(1.959_963_984_540_054) - 0.025).abs() < 1e-9);
        assert!((alnorm_upper(-1.0) - 0.841_344_746_068_542_9).abs() < 1e-9);
        assert!((ppnd(0.975) - 1.959_963_984_540_054).abs() < 1e-6);
        assert!((ppnd(0.001) + 3.090_232_306_167_813_5).abs() < 1e-5);
    }

    #[test]
    fn perfectly_spaced_three_points_give_w_one() {
        let r = shapiro_wilk(&[22.0, 20.0, 24.0]).unwrap();
        assert!((r.w - 1.0).abs() < 1e-12 && (r.p - 1.0).abs() < 1e-12);
    }

    #[test]
    fn order_of_the_sample_does_not_change_w() {
        let x = [
            3.1, 0.2, 9.7, 4.4, 5.0, 1.9, 7.3, 2.2, 8.8, 6.1, 0.9, 12.0, 3.3,
        ];
        let mut y = x;
        y.reverse();
        let (a, b) = (shapiro_wilk(&x).unwrap(), shapiro_wilk(&y).unwrap());
        assert!((a.w - b.w).abs() < 1e-14 && (a.p - b.p).abs() < 1e-12);
    }
}
