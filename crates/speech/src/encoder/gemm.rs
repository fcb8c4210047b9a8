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
}
