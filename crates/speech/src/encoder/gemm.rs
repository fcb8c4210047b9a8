//! Safe, bounds-checked wrapper over `matrixmultiply::sgemm`, the one place this crate uses `unsafe`.
//!
//! matrixmultiply picks an AVX-512/AVX2+FMA kernel at run time, which the workspace's default target
//! (x86-64 baseline, SSE2 only) could not get from auto-vectorisation; the LSTM spends >95 % of its
//! time here.
#![allow(
    unsafe_code,
    reason = "sgemm takes raw pointers; every index it can touch is checked below"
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

/// A weight matrix `W` (`m x k`, PyTorch's `out x in`) stored transposed (`k x m` row-major) for
/// `C += A · Wᵀ` with A `n x k`, where `n` is small (the batch of an LSTM step). Unlike sgemm, which
/// repacks its operands on every call, the layout is made once, so a 1-row product costs only the
/// streaming of the weights.
pub(crate) struct Packed {
    k: usize,
    m: usize,
    /// The weights as given (`m x k`), for sgemm.
    w: Vec<f32>,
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
/// From this many rows on, [`Packed::accumulate`] hands over to sgemm.
const SGEMM_ROWS: usize = 64;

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
            w: w.to_vec(),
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
        // Many rows (the input projection of a whole sequence): sgemm's packing pays for itself and its
        // cache blocking beats streaming the weights once per few rows.
        if n >= SGEMM_ROWS {
            sgemm(
                n,
                self.k,
                self.m,
                a,
                (self.k, 1),
                &self.w,
                (1, self.k),
                1.0,
                c,
                self.m,
            );
            return;
        }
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
        rows::<JB, R, FMA>(a, blocks, c, k, m, r0);
        r0 += R;
    }
    if R > 2 && r0 + 2 <= n {
        rows::<JB, 2, FMA>(a, blocks, c, k, m, r0);
        r0 += 2;
    }
    while r0 < n {
        rows::<JB, 1, FMA>(a, blocks, c, k, m, r0);
        r0 += 1;
    }
}

/// Rows `r0..r0 + R` of `c += a · Wᵀ`: for each block of JB output columns the R x JB partial sums
/// live in registers while the block's k x JB weights stream past.
#[inline(always)]
fn rows<const JB: usize, const R: usize, const FMA: bool>(
    a: &[f32],
    blocks: &[f32],
    c: &mut [f32],
    k: usize,
    m: usize,
    r0: usize,
) {
    let a_rows: [&[f32]; R] = std::array::from_fn(|r| &a[(r0 + r) * k..(r0 + r + 1) * k]);
    for (jb, block) in blocks.chunks_exact(k * JB).enumerate().take(m / JB) {
        let mut acc = [[0f32; JB]; R];
        for (p, w) in block.chunks_exact(JB).enumerate() {
            let w: &[f32; JB] = w.try_into().expect("block");
            for r in 0..R {
                let x = a_rows[r][p];
                for q in 0..JB {
                    acc[r][q] = madd::<FMA>(acc[r][q], x, w[q]);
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

#[cfg(test)]
mod tests {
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
}
