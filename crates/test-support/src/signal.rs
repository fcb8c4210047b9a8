//! Synthetic signals.

/// Deterministic low background noise at `rate`, uniform with amplitude 0.0007 (RMS about 0.4 on
/// the recorder's 0-1000 scale); each seed gives another sequence.
pub fn noise(seconds: f64, seed: u64, rate: u32) -> Vec<f32> {
    let mut x = seed.wrapping_mul(2654435761).wrapping_add(1);
    (0..(seconds * f64::from(rate)) as usize)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * 0.0007
        })
        .collect()
}
