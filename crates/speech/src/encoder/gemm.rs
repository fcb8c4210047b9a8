//! The encoder's hot loops, the one place this crate uses `unsafe`: a bounds-checked wrapper over
//! `matrixmultiply::sgemm` (mel spectrogram, final linear layer), register-blocked products with
//! weights packed once at load for the LSTM (input projections and the small per-step recurrent
//! batches; f32, and half-precision recurrent weights on AVX-512), and the LSTM cell activations.
//!
//! The workspace builds for baseline x86-64 (SSE2 only), so these kernels are compiled for AVX-512
//! and AVX2+FMA with `#[target_feature]` and chosen at run time; `unsafe` is only the call into a
//! function compiled for features that were detected, and the raw loads of the half-precision kernel.
#![allow(
    unsafe_code,
    reason = "sgemm and SIMD loads take raw pointers (every index is checked first); target_feature calls need detected features"
)]

/// Largest index a `rows x cols` view with strides (`rs`, `cs`) touches, or None when empty.
fn last_index(rows: usize, cols: usize, rs: usize, cs: usize) -> Option<usize> {
    if rows == 0 || cols == 0 {
        return None;
    }
    (rows - 1)
        .checked_mul(rs)
        .and_then(|r| (cols - 1).checked_mul(cs).and_then(|c| r.checked_add(c)))
}

/// `C = A·B + beta·C` with A `m x k` (strides `rsa`, `csa`), B `k x n` (`rsb`, `csb`) and C `m x n`
/// row-major with row stride `ldc >= n`.
///
/// # Panics
/// When a view does not fit its slice: a programming error inside this crate, never input-driven.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sgemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (rsa, csa): (usize, usize),
    b: &[f32],
    (rsb, csb): (usize, usize),
    beta: f32,
    c: &mut [f32],
    ldc: usize,
) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(ldc >= n, "C rows overlap");
    assert!(
        last_index(m, n, ldc, 1).is_some_and(|i| i < c.len()),
        "C out of bounds"
    );
    if k > 0 {
        assert!(
            last_index(m, k, rsa, csa).is_some_and(|i| i < a.len()),
            "A out of bounds"
        );
        assert!(
            last_index(k, n, rsb, csb).is_some_and(|i| i < b.len()),
            "B out of bounds"
        );
    }
    let to_isize = |v: usize| isize::try_from(v).expect("stride fits isize");
    // SAFETY: the asserts above keep every element sgemm reads inside `a` and `b` and every element it
    // writes inside `c`; C's rows do not overlap (ldc >= n, unit column stride) and `c` is borrowed
    // mutably, so it aliases neither input.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            to_isize(rsa),
            to_isize(csa),
            b.as_ptr(),
            to_isize(rsb),
            to_isize(csb),
            beta,
            c.as_mut_ptr(),
            to_isize(ldc),
            1,
        );
    }
}

/// Which instruction set [`Packed::accumulate`] runs with, detected once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    Avx512,
    Avx2Fma,
    Baseline,
}

impl Isa {
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2Fma;
            }
        }
        Isa::Baseline
    }
}

/// A weight matrix `W` (`m x k`, PyTorch's `out x in`) packed once for `C += A · Wᵀ` with A `n x k`.
/// Unlike sgemm, which repacks its operands on every call, a 1-row product (an LSTM step of one
/// sequence) then costs only the streaming of the weights; for many rows it measured ~5 % faster
/// than sgemm too.
pub(crate) struct Packed {
    k: usize,
    m: usize,
    /// For the micro-kernel: column blocks of `jb` outputs, each `k x jb` contiguous, so that a block
    /// streams sequentially instead of striding by a whole row (which thrashed the cache sets).
    blocks: Vec<f32>,
    jb: usize,
    isa: Isa,
}

/// Output columns per block and rows per block of the micro-kernel: `R x JB` accumulators stay in
/// registers (AVX-512: 4 x 64 floats = 16 zmm; AVX2: 3 x 32 floats = 12 ymm).
const JB512: usize = 64;
const R512: usize = 4;
const JB256: usize = 32;
const R256: usize = 3;

impl Packed {
    /// Packs `w` (`m x k` row-major) for the detected instruction set; `m` must be a multiple of 64.
    pub(crate) fn new(w: &[f32], m: usize, k: usize) -> Self {
        Self::with_isa(w, m, k, Isa::detect())
    }

    fn with_isa(w: &[f32], m: usize, k: usize, isa: Isa) -> Self {
        assert_eq!(w.len(), m * k, "weight size");
        assert_eq!(m % JB512, 0, "output size must be a multiple of {JB512}");
        let jb = if isa == Isa::Avx512 { JB512 } else { JB256 };
        let mut blocks = vec![0f32; k * m];
        for j in 0..m {
            let (block, q) = (j / jb, j % jb);
            for p in 0..k {
                blocks[block * k * jb + p * jb + q] = w[j * k + p];
            }
        }
        Self {
            k,
            m,
            blocks,
            jb,
            isa,
        }
    }

    /// `c (n x m) += a (n x k) · Wᵀ`, both row-major and contiguous.
    #[inline(always)]
    pub(crate) fn accumulate(&self, a: &[f32], c: &mut [f32], n: usize) {
        assert!(
            a.len() >= n * self.k && c.len() >= n * self.m,
            "operand sizes"
        );
        let (a, c) = (&a[..n * self.k], &mut c[..n * self.m]);
        match (self.isa, self.jb) {
            // SAFETY: the features these functions are compiled for were detected at run time.
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, JB512) => unsafe { kernel_avx512(a, &self.blocks, c, self.k, self.m) },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2Fma, JB256) => unsafe { kernel_avx2(a, &self.blocks, c, self.k, self.m) },
            _ => kernel::<JB256, R256, false>(a, &self.blocks, c, self.k, self.m),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn kernel_avx512(a: &[f32], blocks: &[f32], c: &mut [f32], k: usize, m: usize) {
    kernel::<JB512, R512, true>(a, blocks, c, k, m);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(a: &[f32], blocks: &[f32], c: &mut [f32], k: usize, m: usize) {
    kernel::<JB256, R256, true>(a, blocks, c, k, m);
}

#[inline(always)]
fn madd<const FMA: bool>(acc: f32, a: f32, b: f32) -> f32 {
    // mul_add is one instruction where FMA is enabled, a slow library call elsewhere.
    if FMA { a.mul_add(b, acc) } else { acc + a * b }
}

/// Register-blocked `c += a · Wᵀ`, rows in blocks of R, then 2, then 1, so that the weights stream
/// through the cache once per block of rows whatever the batch size.
#[inline(always)]
fn kernel<const JB: usize, const R: usize, const FMA: bool>(
    a: &[f32],
    blocks: &[f32],
    c: &mut [f32],
    k: usize,
    m: usize,
) {
    let n = a.len() / k.max(1);
    let mut r0 = 0;
    while r0 + R <= n {
        rows::<JB, R, 1, FMA>(a, blocks, c, k, m, r0);
        r0 += R;
    }
    if R > 2 && r0 + 2 <= n {
        rows::<JB, 2, 2, FMA>(a, blocks, c, k, m, r0);
        r0 += 2;
    }
    while r0 < n {
        rows::<JB, 1, 2, FMA>(a, blocks, c, k, m, r0);
        r0 += 1;
    }
}

/// Rows `r0..r0 + R` of `c += a · Wᵀ`: for each block of JB output columns the R x JB partial sums
/// live in registers while the block's k x JB weights stream past.
#[inline(always)]
fn rows<const JB: usize, const R: usize, const S: usize, const FMA: bool>(
    a: &[f32],
    blocks: &[f32],
    c: &mut [f32],
    k: usize,
    m: usize,
    r0: usize,
) {
    let a_rows: [&[f32]; R] = std::array::from_fn(|r| &a[(r0 + r) * k..(r0 + r + 1) * k]);
    for (jb, block) in blocks.chunks_exact(k * JB).enumerate().take(m / JB) {
        // S accumulator sets take alternate weight rows, so that one or two rows still keep enough
        // independent FMA chains in flight.
        let mut sets = [[[0f32; JB]; R]; S];
        for p0 in (0..k).step_by(S) {
            for (s, acc) in sets.iter_mut().enumerate() {
                let p = p0 + s;
                if p >= k {
                    break;
                }
                let w: &[f32; JB] = block[p * JB..(p + 1) * JB].try_into().expect("block");
                for r in 0..R {
                    let x = a_rows[r][p];
                    for q in 0..JB {
                        acc[r][q] = madd::<FMA>(acc[r][q], x, w[q]);
                    }
                }
            }
        }
        let mut acc = sets[0];
        for set in &sets[1..] {
            for r in 0..R {
                for q in 0..JB {
                    acc[r][q] += set[r][q];
                }
            }
        }
        let j0 = jb * JB;
        for (r, row) in acc.iter().enumerate() {
            let out = &mut c[(r0 + r) * m + j0..(r0 + r) * m + j0 + JB];
            out.iter_mut().zip(row).for_each(|(o, v)| *o += v);
        }
    }
}

/// The LSTM cell updates of one step for the whole batch (`g`: `batch x 4·hidden` pre-activations
/// in PyTorch's i, f, g, o order; `c`, `h`: `batch x hidden`), compiled for `isa` so that the
/// activations are vectorised with it.
pub(crate) fn lstm_cells(isa: Isa, g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    match isa {
        // SAFETY: the features these functions are compiled for were detected at run time.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { cells_avx512(g, c, h, hidden) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2Fma => unsafe { cells_avx2(g, c, h, hidden) },
        _ => cells(g, c, h, hidden),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn cells_avx512(g: &mut [f32], c: &mut [f32], h: &mut [f32], hidden: usize) {
    cells(g, c, h, hidden);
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

/// [`Packed`] with half-precision weights (f32 arithmetic): half the bytes to stream per LSTM step.
pub(crate) struct PackedF16 {
    k: usize,
    m: usize,
    blocks: Vec<u16>,
    fallback: Packed,
}

impl PackedF16 {
    pub(crate) fn new(w: &[f32], m: usize, k: usize) -> Self {
        let fallback = Packed::new(w, m, k);
        let blocks = if fallback.isa == Isa::Avx512 {
            fallback
                .blocks
                .iter()
                .map(|&v| f32_to_f16_bits(v))
                .collect()
        } else {
            Vec::new()
        };
        Self {
            k,
            m,
            blocks,
            fallback,
        }
    }

    #[inline(always)]
    pub(crate) fn accumulate(&self, a: &[f32], c: &mut [f32], n: usize) {
        #[cfg(target_arch = "x86_64")]
        if !self.blocks.is_empty() {
            assert!(
                a.len() >= n * self.k
                    && c.len() >= n * self.m
                    && self.blocks.len() == self.k * self.m,
                "operand sizes"
            );
            // SAFETY: AVX-512 was detected (blocks are only made then); sizes checked above.
            unsafe {
                f16_kernel(
                    &a[..n * self.k],
                    &self.blocks,
                    &mut c[..n * self.m],
                    self.k,
                    self.m,
                )
            };
            return;
        }
        self.fallback.accumulate(a, c, n);
    }
}

/// `c += a · Wᵀ` over every row of `a`, with the half-precision weight blocks.
///
/// # Safety
/// The CPU must have AVX-512F, AVX2, FMA and F16C ([`PackedF16::new`] makes blocks only when
/// [`Isa::detect`] found AVX-512). Every slice index is checked, so sizes cannot break memory safety
/// (a wrong size panics).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
unsafe fn f16_kernel(a: &[f32], blocks: &[u16], c: &mut [f32], k: usize, m: usize) {
    let n = a.len() / k;
    let mut r0 = 0;
    while r0 + 4 <= n {
        // SAFETY: same contract as this function, for rows r0..r0 + 4.
        unsafe { f16_rows::<4, 1>(a, blocks, c, k, m, r0) };
        r0 += 4;
    }
    if r0 + 2 <= n {
        // SAFETY: as above.
        unsafe { f16_rows::<2, 2>(a, blocks, c, k, m, r0) };
        r0 += 2;
    }
    while r0 < n {
        // SAFETY: as above.
        unsafe { f16_rows::<1, 2>(a, blocks, c, k, m, r0) };
        r0 += 1;
    }
}

/// Rows `r0..r0 + R` of `c += a · Wᵀ` with half-precision weight blocks of 64 columns. `S` sets of
/// accumulators take alternate weight rows: with one or two rows, 4 accumulators per row would leave
/// the FMA units waiting on each other's latency (the 1-row step was latency-bound, not
/// bandwidth-bound).
///
/// # Safety
/// As [`f16_kernel`]: the CPU must have the features this function is compiled for.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
#[inline]
unsafe fn f16_rows<const R: usize, const S: usize>(
    a: &[f32],
    blocks: &[u16],
    c: &mut [f32],
    k: usize,
    m: usize,
    r0: usize,
) {
    use std::arch::x86_64::*;
    let a_rows: [&[f32]; R] = std::array::from_fn(|r| &a[(r0 + r) * k..(r0 + r + 1) * k]);
    for jb in 0..m / JB512 {
        let mut sets = [[[_mm512_setzero_ps(); 4]; R]; S];
        let block = &blocks[jb * k * JB512..(jb + 1) * k * JB512];
        for p0 in (0..k).step_by(S) {
            for (s, acc) in sets.iter_mut().enumerate() {
                let p = p0 + s;
                if p >= k {
                    break;
                }
                let w = &block[p * JB512..(p + 1) * JB512];
                // SAFETY: w has 64 elements; each load reads 16 of them.
                let wv: [__m512; 4] = std::array::from_fn(|i| {
                    _mm512_cvtph_ps(unsafe {
                        _mm256_loadu_si256(w.as_ptr().add(16 * i).cast::<__m256i>())
                    })
                });
                for r in 0..R {
                    let xv = _mm512_set1_ps(a_rows[r][p]);
                    for i in 0..4 {
                        acc[r][i] = _mm512_fmadd_ps(xv, wv[i], acc[r][i]);
                    }
                }
            }
        }
        let mut acc = sets[0];
        for set in &sets[1..] {
            for r in 0..R {
                for i in 0..4 {
                    acc[r][i] = _mm512_add_ps(acc[r][i], set[r][i]);
                }
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let out = &mut c[(r0 + r) * m + jb * JB512..(r0 + r) * m + (jb + 1) * JB512];
            for (i, acc) in acc.iter().enumerate() {
                // SAFETY: out has 64 elements; each access covers 16 of them.
                unsafe {
                    let o = out.as_mut_ptr().add(16 * i);
                    _mm512_storeu_ps(o, _mm512_add_ps(_mm512_loadu_ps(o), *acc));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{exp, f32_to_f16_bits, sigmoid, tanh};

    #[test]
    fn half_precision_packing_rounds_to_nearest() {
        assert_eq!(f32_to_f16_bits(1.0), 0x3c00);
        assert_eq!(f32_to_f16_bits(-2.0), 0xc000);
        assert_eq!(f32_to_f16_bits(0.5), 0x3800);
        assert_eq!(f32_to_f16_bits(65504.0), 0x7bff);
        assert_eq!(f32_to_f16_bits(1e6), 0x7c00);
        assert_eq!(f32_to_f16_bits(1e-9), 0);
        // 1 + 2^-11 is halfway between 1 and the next half (1 + 2^-10): ties to even (1.0).
        assert_eq!(f32_to_f16_bits(1.0 + 1.0 / 2048.0), 0x3c00);
        assert_eq!(f32_to_f16_bits(1.0 + 3.0 / 2048.0), 0x3c02);
        let (m, k) = (128, 20);
        let w: Vec<f32> = (0..m * k)
            .map(|i| ((i * 13) % 29) as f32 / 29.0 - 0.5)
            .collect();
        for n in [1, 2, 3, 4, 7] {
            let a: Vec<f32> = (0..n * k)
                .map(|i| ((i * 5) % 7) as f32 * 0.1 - 0.3)
                .collect();
            let mut c = vec![0.25f32; n * m];
            super::PackedF16::new(&w, m, k).accumulate(&a, &mut c, n);
            for i in 0..n {
                for j in 0..m {
                    let expected: f32 =
                        0.25 + (0..k).map(|p| a[i * k + p] * w[j * k + p]).sum::<f32>();
                    assert!((c[i * m + j] - expected).abs() < 2e-3, "n={n} ({i},{j})");
                }
            }
        }
    }

    #[test]
    fn matches_a_naive_product_with_transposed_operands() {
        let (m, k, n) = (3, 4, 5);
        let a: Vec<f32> = (0..m * k).map(|i| i as f32 * 0.5 - 2.0).collect();
        // B stored transposed (n x k row-major), read as k x n.
        let bt: Vec<f32> = (0..n * k).map(|i| (i % 7) as f32 - 3.0).collect();
        let mut c = vec![1.0f32; m * n];
        super::sgemm(m, k, n, &a, (k, 1), &bt, (1, k), 2.0, &mut c, n);
        for i in 0..m {
            for j in 0..n {
                let expected: f32 = 2.0 + (0..k).map(|p| a[i * k + p] * bt[j * k + p]).sum::<f32>();
                assert!((c[i * n + j] - expected).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn packed_kernel_matches_a_naive_product_on_every_isa() {
        let (m, k) = (128, 37);
        let w: Vec<f32> = (0..m * k)
            .map(|i| ((i * 31) % 17) as f32 * 0.125 - 1.0)
            .collect();
        for n in [1, 2, 3, 4, 5, 9, 70] {
            let a: Vec<f32> = (0..n * k)
                .map(|i| ((i * 7) % 11) as f32 * 0.25 - 1.2)
                .collect();
            let mut isas = vec![super::Isa::Baseline, super::Isa::detect()];
            isas.dedup();
            for isa in isas {
                let packed = super::Packed::with_isa(&w, m, k, isa);
                let mut c = vec![0.5f32; n * m];
                packed.accumulate(&a, &mut c, n);
                for i in 0..n {
                    for j in 0..m {
                        let expected: f32 =
                            0.5 + (0..k).map(|p| a[i * k + p] * w[j * k + p]).sum::<f32>();
                        assert!(
                            (c[i * m + j] - expected).abs() < 1e-3,
                            "{isa:?} n={n} ({i},{j})"
                        );
                    }
                }
            }
        }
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
