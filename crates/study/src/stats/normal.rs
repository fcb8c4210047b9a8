//! The standard normal tail, through an erfc accurate to double precision.
//!
//! `erfc` uses W. J. Cody's rational Chebyshev approximations ("Rational Chebyshev
//! approximations for the error function", Math. Comp. 23, 1969; the constants of his
//! CALERF routine), whose relative error is below 1e-16 on all three intervals. This is
//! what scipy's `norm.sf` needs to be matched to 1e-6 relative far into the tail.
#![allow(
    clippy::excessive_precision,
    reason = "Cody's published constants, kept digit for digit"
)]

/// First interval, |x| <= 0.46875: erf(x) = x P(x²)/Q(x²).
const A: [f64; 5] = [
    3.161_123_743_870_565_6e0,
    1.138_641_541_510_501_6e2,
    3.774_852_376_853_020_2e2,
    3.209_377_589_138_469_5e3,
    1.857_777_061_846_031_5e-1,
];
const B: [f64; 4] = [
    2.360_129_095_234_412_1e1,
    2.440_246_379_344_441_7e2,
    1.282_616_526_077_372_3e3,
    2.844_236_833_439_170_6e3,
];
/// Second interval, 0.46875 < |x| <= 4: erfc(x) = exp(-x²) P(x)/Q(x).
const C: [f64; 9] = [
    5.641_884_969_886_700_9e-1,
    8.883_149_794_388_376e0,
    6.611_919_063_714_163e1,
    2.986_351_381_974_001_3e2,
    8.819_522_212_417_691e2,
    1.712_047_612_634_070_6e3,
    2.051_078_377_826_071_5e3,
    1.230_339_354_797_997_2e3,
    2.153_115_354_744_038_5e-8,
];
const D: [f64; 8] = [
    1.574_492_611_070_983_5e1,
    1.176_939_508_913_125e2,
    5.371_811_018_620_098_6e2,
    1.621_389_574_566_690_2e3,
    3.290_799_235_733_459_6e3,
    4.362_619_090_143_247e3,
    3.439_367_674_143_721_6e3,
    1.230_339_354_803_749_4e3,
];
/// Third interval, |x| > 4: erfc(x) = exp(-x²)/x (1/√π + 1/x² P(1/x²)/Q(1/x²)).
const P: [f64; 6] = [
    3.053_266_349_612_323_4e-1,
    3.603_448_999_498_044_4e-1,
    1.257_817_261_112_292_5e-1,
    1.608_378_514_874_227_7e-2,
    6.587_491_615_298_378e-4,
    1.631_538_713_730_209_8e-2,
];
const Q: [f64; 5] = [
    2.568_520_192_289_822_4e0,
    1.872_952_849_923_460_5e0,
    5.279_051_029_514_284e-1,
    6.051_834_131_244_132e-2,
    2.335_204_976_268_691_8e-3,
];
const FRAC_1_SQRT_PI: f64 = 0.564_189_583_547_756_3;
/// Beyond this, erfc(x) underflows to zero in double precision.
const XBIG: f64 = 26.543;

/// The complementary error function, 1 - erf(x), to full double precision.
#[must_use]
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let y = x.abs();
    let result = if y <= 0.468_75 {
        let ysq = y * y;
        let mut num = A[4] * ysq;
        let mut den = ysq;
        for i in 0..3 {
            num = (num + A[i]) * ysq;
            den = (den + B[i]) * ysq;
        }
        // erf is odd, so the sign of x goes straight through; no fix-up needed below.
        return 1.0 - x * (num + A[3]) / (den + B[3]);
    } else if y <= 4.0 {
        let mut num = C[8] * y;
        let mut den = y;
        for i in 0..7 {
            num = (num + C[i]) * y;
            den = (den + D[i]) * y;
        }
        scaled_exp(y) * (num + C[7]) / (den + D[7])
    } else if y >= XBIG {
        0.0
    } else {
        let ysq = 1.0 / (y * y);
        let mut num = P[5] * ysq;
        let mut den = ysq;
        for i in 0..4 {
            num = (num + P[i]) * ysq;
            den = (den + Q[i]) * ysq;
        }
        let r = ysq * (num + P[4]) / (den + Q[4]);
        scaled_exp(y) * (FRAC_1_SQRT_PI - r) / y
    };
    if x < 0.0 { 2.0 - result } else { result }
}

/// exp(-y²) computed as exp(-t²) exp(-(y-t)(y+t)) with t = y rounded down to 1/16, so the
/// rounding error of y² is not amplified by the exponential (Cody's trick).
fn scaled_exp(y: f64) -> f64 {
    let t = (y * 16.0).trunc() / 16.0;
    let del = (y - t) * (y + t);
    (-t * t).exp() * (-del).exp()
}

/// Upper tail of the standard normal, P(Z > z), accurate far into both tails.
#[must_use]
pub fn normal_sf(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// Lower tail of the standard normal, P(Z <= z).
#[must_use]
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(x: f64, expected: f64) {
        let got = erfc(x);
        let rel = ((got - expected) / expected).abs();
        assert!(
            rel < 1e-14,
            "erfc({x}) = {got:e}, expected {expected:e} (rel {rel:e})"
        );
    }

    #[test]
    fn erfc_matches_tabulated_values_on_every_interval() {
        // Values from high-precision tables (mpmath, 30 digits, rounded to f64).
        check(0.0, 1.0);
        check(0.1, 0.887_537_083_981_715_2);
        check(0.468_75, 0.507_386_526_782_062);
        check(-0.3, 1.328_626_759_459_127_4);
        check(1.0, 0.157_299_207_050_285_13);
        check(2.5, 4.069_520_174_449_589_5e-4);
        check(4.0, 1.541_725_790_028_002e-8);
        check(-2.0, 1.995_322_265_018_952_8);
        check(5.0, 1.537_459_794_428_035e-12);
        check(10.0, 2.088_487_583_762_545e-45);
        check(26.0, 5.663_192_408_856_143e-296);
        assert_eq!(erfc(30.0), 0.0);
        assert_eq!(erfc(-30.0), 2.0);
        assert!(erfc(f64::NAN).is_nan());
    }

    #[test]
    fn normal_tails_are_complementary_and_symmetric() {
        for z in [-8.0, -3.3, -1.0, 0.0, 0.5, 2.0, 7.5] {
            assert!((normal_sf(z) + normal_cdf(z) - 1.0).abs() < 1e-15);
            assert!((normal_sf(z) - normal_cdf(-z)).abs() <= 1e-15 * normal_sf(z).max(1e-300));
        }
        assert_eq!(normal_sf(0.0), 0.5);
        assert_eq!(normal_sf(f64::INFINITY), 0.0);
        assert_eq!(normal_sf(f64::NEG_INFINITY), 1.0);
        // P(Z > 1.959963984540054) = 0.025.
        assert!((normal_sf(1.959_963_984_540_054_3) - 0.025).abs() < 1e-16);
    }
}
