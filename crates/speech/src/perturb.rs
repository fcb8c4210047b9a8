//! Seeded perturbations of clean speech, as a room does it: a level change, additive noise at a
//! chosen signal-to-noise ratio (white, pink, or babble made of other speakers) and reverberation by a
//! synthetic room impulse response. Used to calibrate and evaluate speaker identification on audio
//! that the clean recordings never show (`benches/speaker_id.rs`, the tests).
//!
//! Pure: every function takes its randomness from a [`Rng`] built from a seed, so a perturbed
//! signal is a function of (signal, perturbation, seed) and a benchmark is reproducible.
//!
//! Definitions:
//! - SNR is `10·log10(P_speech / P_noise)` where `P_speech` is the mean power of the clean signal over
//!   its *active* 10 ms frames (those within 40 dB of its loudest frame; so a recording's own pauses
//!   do not lower it) and `P_noise` the mean power of the added noise over the whole signal.
//! - The room impulse response is the classic statistical model (Polack): a direct-path impulse, then
//!   Gaussian noise under an exponential envelope that falls by 60 dB in `rt60` seconds, starting
//!   after a short pre-delay; normalised to unit energy so that reverberation keeps the level.

/// A small, fast, seeded generator (SplitMix64): deterministic on every platform.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform index below `n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.uniform() * n as f64) as usize % n
        }
    }

    /// Standard normal (Box-Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The kind of additive noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum NoiseKind {
    /// Flat spectrum.
    White,
    /// 1/f spectrum (-3 dB per octave), like many rooms' background.
    Pink,
    /// Several other speakers talking at once (from the `babble` sources given to [`Perturbation::apply`]).
    Babble,
}

/// One perturbation of a clean signal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Perturbation {
    /// Level change in dB (applied last, to speech and noise alike, as a microphone gain would).
    pub gain_db: f64,
    /// Additive noise and its SNR in dB, if any.
    pub noise: Option<(NoiseKind, f64)>,
    /// Reverberation time (RT60, seconds) of a synthetic room impulse response, if any.
    pub rt60: Option<f64>,
}

impl Perturbation {
    /// No change.
    pub const CLEAN: Perturbation = Perturbation {
        gain_db: 0.0,
        noise: None,
        rt60: None,
    };

    /// Applies the perturbation to `speech` (at `rate` Hz). Order: reverberation, then noise at the
    /// SNR measured against the (reverberant) speech, then gain; the result is clipped to -1..1 as a
    /// 16-bit recording would be. Babble takes 3-5 of the `babble` sources (other speakers), each
    /// looped from a random offset and summed; without sources babble falls back to pink noise.
    pub fn apply(&self, speech: &[f32], rate: u32, babble: &[&[f32]], seed: u64) -> Vec<f32> {
        let mut rng = Rng::new(seed);
        let mut out = match self.rt60 {
            Some(rt60) if rt60 > 0.0 => {
                let rir = room_impulse_response(rate, rt60, &mut rng);
                convolve(speech, &rir)
            }
            _ => speech.to_vec(),
        };
        if let Some((kind, snr_db)) = self.noise {
            let noise = match kind {
                NoiseKind::White => white_noise(out.len(), &mut rng),
                NoiseKind::Pink => pink_noise(out.len(), &mut rng),
                NoiseKind::Babble if !babble.is_empty() => {
                    let talkers = 3 + rng.below(3);
                    babble_noise(out.len(), rate, babble, talkers, &mut rng)
                }
                NoiseKind::Babble => pink_noise(out.len(), &mut rng),
            };
            add_at_snr(&mut out, &noise, rate, snr_db);
        }
        let gain = db_to_amplitude(self.gain_db) as f32;
        out.iter_mut()
            .for_each(|s| *s = (*s * gain).clamp(-1.0, 1.0));
        out
    }
}

/// `10^(db / 20)`.
pub fn db_to_amplitude(db: f64) -> f64 {
    10f64.powf(db / 20.0)
}

/// Gaussian white noise of unit power.
pub fn white_noise(n: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n).map(|_| rng.gaussian() as f32).collect()
}

/// Pink (1/f) noise of unit power: white noise through Paul Kellet's economy filter (within 0.5 dB
/// of -3 dB/octave above ~10 Hz at common rates).
pub fn pink_noise(n: usize, rng: &mut Rng) -> Vec<f32> {
    let (mut b0, mut b1, mut b2) = (0.0f64, 0.0f64, 0.0f64);
    let mut out: Vec<f32> = (0..n)
        .map(|_| {
            let w = rng.gaussian();
            b0 = 0.99765 * b0 + w * 0.0990460;
            b1 = 0.96300 * b1 + w * 0.2965164;
            b2 = 0.57000 * b2 + w * 1.0526913;
            (b0 + b1 + b2 + w * 0.1848) as f32
        })
        .collect();
    scale_to_unit_power(&mut out);
    out
}

/// Babble of unit power: `talkers` of the `sources`, each looped from a random offset, summed.
pub fn babble_noise(
    n: usize,
    rate: u32,
    sources: &[&[f32]],
    talkers: usize,
    rng: &mut Rng,
) -> Vec<f32> {
    let mut out = vec![0f32; n];
    for _ in 0..talkers.max(1) {
        let src = sources[rng.below(sources.len())];
        if src.is_empty() {
            continue;
        }
        let mut at = rng.below(src.len());
        let level = active_power(src, rate).max(1e-12).sqrt() as f32;
        for o in out.iter_mut() {
            *o += src[at] / level;
            at = (at + 1) % src.len();
        }
    }
    scale_to_unit_power(&mut out);
    out
}

/// Direct-to-reverberant energy ratio of [`room_impulse_response`], in dB: 0 dB, as for a talker a
/// metre or two from the microphone in a classroom.
pub const DIRECT_TO_REVERBERANT_DB: f64 = 0.0;

/// A synthetic room impulse response at `rate` Hz: direct path, 2-8 ms pre-delay, then Gaussian
/// noise under `exp(-6.91 t / rt60)` (60 dB down at `rt60`), lasting `rt60` (at most 1.5 s), scaled
/// to [`DIRECT_TO_REVERBERANT_DB`]; unit energy.
pub fn room_impulse_response(rate: u32, rt60: f64, rng: &mut Rng) -> Vec<f32> {
    let rate_f = f64::from(rate.max(1));
    let rt60 = rt60.clamp(0.01, 1.5);
    let len = ((rt60 * rate_f) as usize).max(2);
    let pre_delay = ((rng.range(0.002, 0.008) * rate_f) as usize).clamp(1, len - 1);
    let decay = 6.907_755 / rt60; // ln(1000): amplitude 60 dB down at rt60
    let mut rir = vec![0f32; len];
    rir[0] = 1.0;
    for (i, r) in rir.iter_mut().enumerate().skip(pre_delay) {
        let t = i as f64 / rate_f;
        *r = (rng.gaussian() * (-decay * t).exp()) as f32;
    }
    let tail = rir[1..]
        .iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>();
    let k = (10f64.powf(-DIRECT_TO_REVERBERANT_DB / 10.0) / tail.max(1e-30)).sqrt() as f32;
    rir[1..].iter_mut().for_each(|v| *v *= k);
    let energy = rir
        .iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>();
    let k = (1.0 / energy.max(1e-30).sqrt()) as f32;
    rir.iter_mut().for_each(|v| *v *= k);
    rir
}

/// Linear convolution truncated to the signal's length (the reverberant tail past the end is cut,
/// as a recording that stops would cut it).
pub fn convolve(signal: &[f32], kernel: &[f32]) -> Vec<f32> {
    let mut out = vec![0f32; signal.len()];
    for (i, &x) in signal.iter().enumerate() {
        if x == 0.0 {
            continue;
        }
        let end = kernel.len().min(signal.len() - i);
        for (o, &k) in out[i..i + end].iter_mut().zip(&kernel[..end]) {
            *o += x * k;
        }
    }
    out
}

/// Mean power of the signal's active 10 ms frames (within 40 dB of the loudest frame).
pub fn active_power(signal: &[f32], rate: u32) -> f64 {
    let frame = (rate as usize / 100).max(1);
    let powers: Vec<f64> = signal
        .chunks(frame)
        .map(|c| c.iter().map(|&s| f64::from(s) * f64::from(s)).sum::<f64>() / c.len() as f64)
        .collect();
    let peak = powers.iter().copied().fold(0.0, f64::max);
    if peak <= 0.0 {
        return 0.0;
    }
    let active: Vec<f64> = powers.into_iter().filter(|&p| p >= peak * 1e-4).collect();
    active.iter().sum::<f64>() / active.len() as f64
}

/// Adds `noise` (same length or longer) scaled so that the SNR against `signal` is `snr_db`.
pub fn add_at_snr(signal: &mut [f32], noise: &[f32], rate: u32, snr_db: f64) {
    let speech = active_power(signal, rate);
    let n = signal.len().min(noise.len());
    if n == 0 || speech <= 0.0 {
        return;
    }
    let noise_power = noise[..n]
        .iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>()
        / n as f64;
    if noise_power <= 0.0 {
        return;
    }
    let k = (speech / noise_power / 10f64.powf(snr_db / 10.0)).sqrt() as f32;
    signal[..n]
        .iter_mut()
        .zip(&noise[..n])
        .for_each(|(s, v)| *s += k * v);
}

fn scale_to_unit_power(v: &mut [f32]) {
    let p = v.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>() / v.len().max(1) as f64;
    if p > 0.0 {
        let k = (1.0 / p.sqrt()) as f32;
        v.iter_mut().for_each(|x| *x *= k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(n: usize) -> Vec<f32> {
        (0..n).map(|i| 0.1 * (i as f32 * 0.3).sin()).collect()
    }

    fn power(v: &[f32]) -> f64 {
        v.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>() / v.len() as f64
    }

    #[test]
    fn same_seed_same_signal_other_seed_other_signal() {
        let s = tone(8000);
        let p = Perturbation {
            gain_db: -6.0,
            noise: Some((NoiseKind::Pink, 10.0)),
            rt60: Some(0.4),
        };
        assert_eq!(p.apply(&s, 8000, &[], 7), p.apply(&s, 8000, &[], 7));
        assert_ne!(p.apply(&s, 8000, &[], 7), p.apply(&s, 8000, &[], 8));
    }

    #[test]
    fn noise_lands_at_the_requested_snr() {
        let s = tone(16_000);
        for kind in [NoiseKind::White, NoiseKind::Pink, NoiseKind::Babble] {
            for snr in [10.0, 20.0, 30.0] {
                let other = tone(5000).iter().map(|x| x * 3.0).collect::<Vec<_>>();
                let p = Perturbation {
                    gain_db: 0.0,
                    noise: Some((kind, snr)),
                    rt60: None,
                };
                let noisy = p.apply(&s, 8000, &[&other], 3);
                let noise: Vec<f32> = noisy.iter().zip(&s).map(|(a, b)| a - b).collect();
                let got = 10.0 * (power(&s) / power(&noise)).log10();
                assert!((got - snr).abs() < 0.1, "{kind:?} {snr}: {got}");
            }
        }
    }

    #[test]
    fn gain_scales_and_reverb_keeps_the_level_roughly() {
        let s = tone(16_000);
        let p = Perturbation {
            gain_db: -12.0,
            ..Perturbation::CLEAN
        };
        let quiet = p.apply(&s, 8000, &[], 1);
        assert!((10.0 * (power(&quiet) / power(&s)).log10() + 12.0).abs() < 0.01);
        let p = Perturbation {
            rt60: Some(0.5),
            ..Perturbation::CLEAN
        };
        let wet = p.apply(&s, 8000, &[], 1);
        let change = 10.0 * (power(&wet) / power(&s)).log10();
        assert!(
            change.abs() < 6.0,
            "reverb changed the level by {change} dB"
        );
        assert!(wet != s);
    }

    #[test]
    fn pink_noise_falls_with_frequency() {
        let mut rng = Rng::new(5);
        let n = pink_noise(1 << 15, &mut rng);
        // Power of first differences (a high-pass) is far below that of the signal for pink noise
        // (for white noise it is twice the signal's).
        let diff: Vec<f32> = n.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(power(&diff) < 0.5 * power(&n), "{}", power(&diff));
        let w = white_noise(1 << 15, &mut rng);
        let wdiff: Vec<f32> = w.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(power(&wdiff) > 1.5 * power(&w));
    }

    #[test]
    fn impulse_response_decays_by_sixty_db() {
        let mut rng = Rng::new(2);
        let rir = room_impulse_response(16_000, 0.5, &mut rng);
        assert_eq!(rir.len(), 8000);
        let energy = |r: &[f32]| r.iter().map(|&v| f64::from(v) * f64::from(v)).sum::<f64>();
        assert!((energy(&rir) - 1.0).abs() < 1e-4);
        let early = energy(&rir[200..1000]) / 800.0;
        let late = energy(&rir[7000..8000]) / 1000.0;
        let drop = 10.0 * (early / late).log10();
        // Envelope from ~0.04 s to ~0.47 s: 60 dB * 0.43 / 0.5 ~ 52 dB.
        assert!(drop > 40.0 && drop < 65.0, "{drop}");
    }
}
