//! The encoder's matrix products, with **one numeric path on every CPU**, so that an embedding (and
//! so a stored voice profile) is bit for bit the same on any x86-64 or aarch64 machine.
//!
//! Every product is `c += a · Wᵀ` with `W` packed once at load. Each output element is summed in one
//! fixed order whatever the instruction set and the number of rows: the even-indexed terms into one
//! accumulator and the odd-indexed terms into another, each in order of the index with fused
//! multiply-add (`f32::mul_add`, correctly rounded everywhere), then `c + (even + odd)`; two
//! chains keep the FMA units busy when a product has a single row (an LSTM step of one sequence). The kernels differ only in how many elements they compute
//! side by side, which does not change any element's arithmetic.
//! The LSTM's recurrent weights are rounded to half precision once at load on every CPU (the
//! reference test shows this costs nothing: cosine 0.999999 with resemblyzer); where the CPU converts
//! halves in hardware (x86-64 with F16C) they are also *stored* as halves, which halves the bytes
//! each time step streams, and elsewhere stored as the same values in f32. The `unsafe` here is only
//! calling functions compiled for features that were detected at run time, and the half-precision
//! loads. `tests` check that the paths agree exactly.
#![allow(
    unsafe_code,
    reason = "target_feature functions need detected features; the F16C loads read raw pointers after bounds checks"
)]

/// Which kernels run, detected once at load.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// x86-64 with AVX2, FMA and F16C.
    Avx2Fma,
    /// Plain Rust (SSE2 on x86-64, NEON on aarch64): the same results, more slowly.
    Portable,
}

impl Isa {
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && std::arch::is_x86_feature_detected!("f16c")
            {
                return Isa::Avx2Fma;
            }
        }
        Isa::Portable
    }
}

/// Output columns per packed block.
const JB: usize = 32;

/// A weight matrix `W` (`out x k`, PyTorch's `out x in`) packed for `c (n x out) += a (n x k) · Wᵀ`:
/// column blocks of [`JB`] outputs, each `k x JB` contiguous (zero-padded past `out`), so that a
/// block streams sequentially.
pub(crate) struct Packed {
    k: usize,
    out: usize,
    blocks: Vec<f32>,
    isa: Isa,
}

impl Packed {
    /// Packs `w` (`out x k` row-major) for the given kernels.
    pub(crate) fn new(w: &[f32], out: usize, k: usize, isa: Isa) -> Self {
        assert_eq!(w.len(), out * k, "weight size");
        let m = out.div_ceil(JB) * JB;
        let mut blocks = vec![0f32; k * m];
        for j in 0..out {
            let (block, q) = (j / JB, j % JB);
            for p in 0..k {
                blocks[block * k * JB + p * JB + q] = w[j * k + p];
            }
        }
        Self {
            k,
            out,
            blocks,
            isa,
        }
    }

    /// `c (n x out) += a (n x k) · Wᵀ`, both row-major and contiguous.
    pub(crate) fn accumulate(&self, a: &[f32], c: &mut [f32], n: usize) {
        assert!(
            a.len() >= n * self.k && c.len() >= n * self.out,
            "operand sizes"
        );
        let (a, c) = (&a[..n * self.k], &mut c[..n * self.out]);
        match self.isa {
            // SAFETY: the features this function is compiled for were detected at run time.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { kernel_avx2(a, &self.blocks, c, self.k, self.out) },
            _ => kernel(a, &self.blocks, c, self.k, self.out),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(a: &[f32], blocks: &[f32], c: &mut [f32], k: usize, out: usize) {
    kernel(a, blocks, c, k, out);
}

/// Rows in blocks of 3, then 2, then 1; one row takes 32 columns at a time, several take 16, so
/// that enough independent accumulators (8-12 vectors) are in flight without spilling registers.
#[inline(always)]
fn kernel(a: &[f32], blocks: &[f32], c: &mut [f32], k: usize, out: usize) {
    let n = a.len() / k.max(1);
    let mut r0 = 0;
    while r0 + 3 <= n {
        rows::<16, 3>(a, blocks, c, k, out, r0);
        r0 += 3;
    }
    if r0 + 2 <= n {
        rows::<16, 2>(a, blocks, c, k, out, r0);
        r0 += 2;
    }
    if r0 < n {
        rows::<32, 1>(a, blocks, c, k, out, r0);
    }
}

/// Rows `r0..r0 + R` of `c += a · Wᵀ`, `Q` columns at a time, in the fixed order of the module docs.
#[inline(always)]
fn rows<const Q: usize, const R: usize>(
    a: &[f32],
    blocks: &[f32],
    c: &mut [f32],
    k: usize,
    out: usize,
    r0: usize,
) {
    let a_rows: [&[f32]; R] = std::array::from_fn(|r| &a[(r0 + r) * k..(r0 + r + 1) * k]);
    for (jb, block) in blocks.chunks_exact(k * JB).enumerate() {
        for q0 in (0..JB).step_by(Q) {
            let j0 = jb * JB + q0;
            if j0 >= out {
                break;
            }
            let mut even = [[0f32; Q]; R];
            let mut odd = [[0f32; Q]; R];
            let w_at = |p: usize| -> &[f32; Q] {
                block[p * JB + q0..p * JB + q0 + Q]
                    .try_into()
                    .expect("block row")
            };
            let mut p = 0;
            while p + 1 < k {
                let (w0, w1) = (w_at(p), w_at(p + 1));
                for r in 0..R {
                    let (x0, x1) = (a_rows[r][p], a_rows[r][p + 1]);
                    for q in 0..Q {
                        even[r][q] = x0.mul_add(w0[q], even[r][q]);
                        odd[r][q] = x1.mul_add(w1[q], odd[r][q]);
                    }
                }
                p += 2;
            }
            if p < k {
                let w0 = w_at(p);
                for r in 0..R {
                    let x0 = a_rows[r][p];
                    for q in 0..Q {
                        even[r][q] = x0.mul_add(w0[q], even[r][q]);
                    }
                }
            }
            let width = Q.min(out - j0);
            for r in 0..R {
                let row = &mut c[(r0 + r) * out + j0..(r0 + r) * out + j0 + width];
                for (q, o) in row.iter_mut().enumerate() {
                    *o += even[r][q] + odd[r][q];
                }
            }
        }
    }
}

/// IEEE half-precision bits of `v`, rounded to nearest even (weights are normal numbers; tiny ones
/// flush to zero, overflow saturates to infinity).
fn f32_to_f16_bits(v: f32) -> u16 {
    let b = v.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
    let mant = b & 0x7f_ffff;
    if exp <= 0 {
        return sign;
    }
    if exp >= 31 {
        return sign | 0x7c00;
    }
    let mut h = ((exp as u32) << 10) | (mant >> 13);
    let rest = mant & 0x1fff;
    if rest > 0x1000 || (rest == 0x1000 && h & 1 == 1) {
        h += 1;
    }
    sign | h as u16
}

/// The f32 value of half-precision bits (exact: every half is a float). Only normal numbers, zero and
/// infinity occur, as [`f32_to_f16_bits`] makes no subnormals.
fn f16_bits_to_f32(h: u16) -> f32 {
    let sign = u32::from(h & 0x8000) << 16;
    let exp = u32::from((h >> 10) & 0x1f);
    let mant = u32::from(h & 0x3ff);
    let bits = match exp {
        0 => sign,
        31 => sign | 0x7f80_0000 | (mant << 13),
        e => sign | ((e + 127 - 15) << 23) | (mant << 13),
    };
    f32::from_bits(bits)
}

/// [`Packed`] with the weights rounded to half precision: stored as halves for the F16C kernel,
/// else as the same values in f32 for the portable kernel.
pub(crate) struct PackedHalf {
    k: usize,
    out: usize,
    halves: Vec<u16>,
    rounded: Option<Packed>,
}

impl PackedHalf {
    pub(crate) fn new(w: &[f32], out: usize, k: usize, isa: Isa) -> Self {
        let rounded: Vec<f32> = w
            .iter()
            .map(|&v| f16_bits_to_f32(f32_to_f16_bits(v)))
            .collect();
        let packed = Packed::new(&rounded, out, k, Isa::Portable);
        if isa == Isa::Avx2Fma && out.is_multiple_of(JB) {
            Self {
                k,
                out,
                halves: packed.blocks.iter().map(|&v| f32_to_f16_bits(v)).collect(),
                rounded: None,
            }
        } else {
            Self {
                k,
                out,
                halves: Vec::new(),
                rounded: Some(Packed { isa, ..packed }),
            }
        }
    }

    /// `c (n x out) += a (n x k) · Wᵀ` with the rounded weights.
    pub(crate) fn accumulate(&self, a: &[f32], c: &mut [f32], n: usize) {
        if let Some(p) = &self.rounded {
            return p.accumulate(a, c, n);
        }
        assert!(
            a.len() >= n * self.k
                && c.len() >= n * self.out
                && self.halves.len() == self.k * self.out,
            "operand sizes"
        );
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: halves are only stored when AVX2, FMA and F16C were detected; sizes checked above.
            unsafe {
                half_kernel(
                    &a[..n * self.k],
                    &self.halves,
                    &mut c[..n * self.out],
                    self.k,
                    self.out,
                )
            };
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
fn half_kernel(a: &[f32], blocks: &[u16], c: &mut [f32], k: usize, m: usize) {
    let n = a.len() / k.max(1);
    let mut r0 = 0;
    while r0 + 3 <= n {
        half_rows::<2, 3>(a, blocks, c, k, m, r0);
        r0 += 3;
    }
    if r0 + 2 <= n {
        half_rows::<2, 2>(a, blocks, c, k, m, r0);
        r0 += 2;
    }
    if r0 < n {
        half_rows::<4, 1>(a, blocks, c, k, m, r0);
    }
}

/// [`rows`] over half-precision blocks (`m` a multiple of [`JB`]), `V` vectors of 8 columns at a
/// time: the same operations in the same order, eight columns per instruction.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[inline]
fn half_rows<const V: usize, const R: usize>(
    a: &[f32],
    blocks: &[u16],
    c: &mut [f32],
    k: usize,
    m: usize,
    r0: usize,
) {
    use std::arch::x86_64::*;
    let q_cols = 8 * V;
    let a_rows: [&[f32]; R] = std::array::from_fn(|r| &a[(r0 + r) * k..(r0 + r + 1) * k]);
    let load = |block: &[u16], p: usize, q0: usize| -> [__m256; V] {
        let w = &block[p * JB + q0..p * JB + q0 + q_cols];
        // SAFETY: `w` holds 8 * V halves; each load reads 8 of them (16 bytes).
        std::array::from_fn(|i| unsafe {
            _mm256_cvtph_ps(_mm_loadu_si128(w.as_ptr().add(8 * i).cast::<__m128i>()))
        })
    };
    for (jb, block) in blocks.chunks_exact(k * JB).enumerate().take(m / JB) {
        for q0 in (0..JB).step_by(q_cols) {
            let mut even = [[_mm256_setzero_ps(); V]; R];
            let mut odd = [[_mm256_setzero_ps(); V]; R];
            let mut p = 0;
            while p + 1 < k {
                let w0 = load(block, p, q0);
                for r in 0..R {
                    let x0 = _mm256_set1_ps(a_rows[r][p]);
                    for i in 0..V {
                        even[r][i] = _mm256_fmadd_ps(x0, w0[i], even[r][i]);
                    }
                }
                let w1 = load(block, p + 1, q0);
                for r in 0..R {
                    let x1 = _mm256_set1_ps(a_rows[r][p + 1]);
                    for i in 0..V {
                        odd[r][i] = _mm256_fmadd_ps(x1, w1[i], odd[r][i]);
                    }
                }
                p += 2;
            }
            if p < k {
                let w0 = load(block, p, q0);
                for r in 0..R {
                    let x0 = _mm256_set1_ps(a_rows[r][p]);
                    for i in 0..V {
                        even[r][i] = _mm256_fmadd_ps(x0, w0[i], even[r][i]);
                    }
                }
            }
            for r in 0..R {
                let at = (r0 + r) * m + jb * JB + q0;
                let row = &mut c[at..at + q_cols];
                for i in 0..V {
                    // SAFETY: `row` holds 8 * V floats; each access covers 8 of them.
                    unsafe {
                        let o = row.as_mut_ptr().add(8 * i);
                        let sum = _mm256_add_ps(even[r][i], odd[r][i]);
                        _mm256_storeu_ps(o, _mm256_add_ps(_mm256_loadu_ps(o), sum));
                    }
                }
            }
        }
    }
}

/// The LSTM cell updates of one step for the whole batch (`g`: `batch x 4·hidden` pre-activations
/// in PyTorch's i, f, g, o order; `c`, `h`: `batch x hidden`). Element-wise and without fused
/// operations (Rust never contracts `a * b + c`), so every instruction set gives the same bits; the
/// AVX2 build only vectorises it.
pub(crate) fn lstm_cells(isa: Isa, g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    match isa {
        // SAFETY: the features this function is compiled for were detected at run time.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2Fma => unsafe { cells_avx2(g, c, h, hidden) },
        _ => cells(g, c, h, hidden),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn cells_avx2(g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    cells(g, c, h, hidden);
}

/// The cell updates of one step for the whole batch (`g` is `batch x 4 hidden`).
#[inline(always)]
fn cells(g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    for ((gb, cb), hb) in g
        .chunks_exact_mut(4 * hidden)
        .zip(c.chunks_exact_mut(hidden))
        .zip(h.chunks_exact_mut(hidden))
    {
        cell(gb, cb, hb, hidden);
    }
}

/// One LSTM cell update from pre-activations `g` (i, f, g, o blocks of `hidden`).
#[inline(always)]
fn cell(g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    let (gi, rest) = g.split_at_mut(hidden);
    let (gf, rest) = rest.split_at_mut(hidden);
    let (gg, go) = rest.split_at_mut(hidden);
    // Branch-free activations over whole blocks so the compiler vectorises them.
    gi.iter_mut().for_each(|v| *v = sigmoid(*v));
    gf.iter_mut().for_each(|v| *v = sigmoid(*v));
    gg.iter_mut().for_each(|v| *v = tanh(*v));
    go.iter_mut().for_each(|v| *v = sigmoid(*v));
    for k in 0..hidden {
        c[k] = gf[k] * c[k] + gi[k] * gg[k];
    }
    for k in 0..hidden {
        h[k] = go[k] * tanh(c[k]);
    }
}

/// `e^x` for x in about [-87, 87] to ~2 ulp, without branches: x = n·ln2 + r, e^r by a degree-6
/// polynomial, 2^n by building the float's exponent bits.
#[inline(always)]
fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 87.0);
    // Round to nearest by the 1.5 * 2^23 trick: `f32::round` is a library call on baseline x86-64.
    const MAGIC: f32 = 12_582_912.0;
    let n = (x * std::f32::consts::LOG2_E + MAGIC) - MAGIC;
    let r = x - n * 0.693_145_75 - n * 1.428_606_8e-6;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (0.166_666_67
                    + r * (0.041_666_668 + r * (0.008_333_334 + r * 0.001_388_889)))));
    // 2^n from the exponent bits; n + 127 (1..=253) is read out of the mantissa of n + 127 + 2^23
    // rather than by a float-to-int cast, whose saturating semantics cost extra instructions.
    let biased = (n + (127.0 + 8_388_608.0))
        .to_bits()
        .wrapping_sub(0x4B00_0000);
    let scale = f32::from_bits(biased << 23);
    p * scale
}

#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

#[inline(always)]
fn tanh(x: f32) -> f32 {
    // tanh(x) = 1 - 2 / (e^(2x) + 1), exact at both saturations.
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights(out: usize, k: usize) -> Vec<f32> {
        (0..out * k)
            .map(|i| ((i * 31) % 17) as f32 * 0.123 - 1.01)
            .collect()
    }

    fn input(n: usize, k: usize) -> Vec<f32> {
        (0..n * k)
            .map(|i| ((i * 7) % 11) as f32 * 0.2513 - 1.2)
            .collect()
    }

    #[test]
    fn half_precision_round_trip_rounds_to_nearest() {
        assert_eq!(f32_to_f16_bits(1.0), 0x3c00);
        assert_eq!(f32_to_f16_bits(-2.0), 0xc000);
        assert_eq!(f32_to_f16_bits(0.5), 0x3800);
        assert_eq!(f32_to_f16_bits(65504.0), 0x7bff);
        assert_eq!(f32_to_f16_bits(1e6), 0x7c00);
        assert_eq!(f32_to_f16_bits(1e-9), 0);
        // 1 + 2^-11 is halfway between 1 and the next half (1 + 2^-10): ties to even (1.0).
        assert_eq!(f32_to_f16_bits(1.0 + 1.0 / 2048.0), 0x3c00);
        assert_eq!(f32_to_f16_bits(1.0 + 3.0 / 2048.0), 0x3c02);
        for v in [1.0f32, -2.0, 0.5, 65504.0, 0.333_251_95, -0.000_061_035_156] {
            assert_eq!(f16_bits_to_f32(f32_to_f16_bits(v)), v);
        }
    }

    #[test]
    fn packed_product_matches_a_naive_one() {
        for (out, k) in [(64, 37), (402, 400), (40, 201), (256, 256)] {
            let w = weights(out, k);
            for n in [1, 2, 3, 4, 5, 7] {
                let a = input(n, k);
                let mut c = vec![0.5f32; n * out];
                Packed::new(&w, out, k, Isa::detect()).accumulate(&a, &mut c, n);
                for i in 0..n {
                    for j in 0..out {
                        let expected: f64 = 0.5
                            + (0..k)
                                .map(|p| f64::from(a[i * k + p]) * f64::from(w[j * k + p]))
                                .sum::<f64>();
                        let got = f64::from(c[i * out + j]);
                        assert!(
                            (got - expected).abs() < 1e-3 * (1.0 + expected.abs()),
                            "{out}x{k} n={n} ({i},{j}): {got} vs {expected}"
                        );
                    }
                }
            }
        }
    }

    /// The property profiles rely on: every kernel gives the same bits, for any number of rows (a
    /// row's result does not depend on where it sits in a batch either).
    #[test]
    fn every_kernel_and_batch_position_gives_the_same_bits() {
        let (out, k) = (1024, 256);
        let w = weights(out, k);
        let a = input(7, k);
        let portable = Packed::new(&w, out, k, Isa::Portable);
        let detected = Packed::new(&w, out, k, Isa::detect());
        let half_portable = PackedHalf::new(&w, out, k, Isa::Portable);
        let half_detected = PackedHalf::new(&w, out, k, Isa::detect());
        type Product<'a> = &'a dyn Fn(&[f32], &mut [f32], usize);
        let run = |f: Product, n: usize| {
            let mut c = vec![0.25f32; n * out];
            f(&a[..n * k], &mut c, n);
            c
        };
        for n in 1..=7 {
            let reference = run(&|a, c, n| portable.accumulate(a, c, n), n);
            assert_eq!(run(&|a, c, n| detected.accumulate(a, c, n), n), reference);
            let half = run(&|a, c, n| half_portable.accumulate(a, c, n), n);
            assert_eq!(run(&|a, c, n| half_detected.accumulate(a, c, n), n), half);
            // Row i alone equals row i of the batch.
            for i in 0..n {
                let single = {
                    let mut c = vec![0.25f32; out];
                    portable.accumulate(&a[i * k..(i + 1) * k], &mut c, 1);
                    c
                };
                assert_eq!(
                    &reference[i * out..(i + 1) * out],
                    &single[..],
                    "row {i} of {n}"
                );
            }
        }
        let mut g: Vec<f32> = input(3, 4 * 256).iter().map(|v| v * 3.0).collect();
        let mut g2 = g.clone();
        let (mut c1, mut h1) = (vec![0.1f32; 3 * 256], vec![0f32; 3 * 256]);
        let (mut c2, mut h2) = (c1.clone(), h1.clone());
        lstm_cells(Isa::Portable, &mut g, &mut c1, &mut h1, 256);
        lstm_cells(Isa::detect(), &mut g2, &mut c2, &mut h2, 256);
        assert_eq!((c1, h1), (c2, h2));
    }

    #[test]
    fn fast_activations_match_std() {
        let mut worst = 0f32;
        for i in -20_000..=20_000 {
            let x = i as f32 * 0.001;
            worst = worst.max((sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 1e-6, "worst error {worst}");
        assert_eq!(tanh(100.0), 1.0);
        assert_eq!(tanh(-100.0), -1.0);
        assert!(sigmoid(-100.0) < 1e-30);
        assert!((exp(10.0) / 10f32.exp() - 1.0).abs() < 1e-6);
    }
}
