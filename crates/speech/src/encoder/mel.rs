//! The encoder's input features: librosa-compatible power mel spectrogram (not log), as resemblyzer
//! computes it with `librosa.feature.melspectrogram(sr=16000, n_fft=400, hop_length=160, n_mels=40)`.
//!
//! librosa's defaults apply: a periodic Hann window of `n_fft` samples, centred frames (the signal is
//! padded with `n_fft / 2` zeros on each side, so there are `1 + len / hop` frames), power 2, and
//! Slaney's mel scale (linear below 1 kHz, logarithmic above) with Slaney area normalisation, from
//! 0 Hz to the Nyquist frequency.

use super::gemm::{Isa, Packed};

/// Sample rate of the encoder's input.
pub const SAMPLE_RATE: u32 = 16_000;
/// FFT size and window length: 25 ms at 16 kHz.
pub const N_FFT: usize = 400;
/// Hop between frames: 10 ms at 16 kHz.
pub const HOP: usize = 160;
/// Mel channels.
pub const N_MELS: usize = 40;
/// Frequency bins of a real FFT of `N_FFT` points.
const N_BINS: usize = N_FFT / 2 + 1;

/// Slaney's Hz -> mel (librosa `hz_to_mel(htk=False)`).
pub fn hz_to_mel(hz: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if hz >= min_log_hz {
        min_log_mel + (hz / min_log_hz).ln() / logstep
    } else {
        hz / f_sp
    }
}

/// Slaney's mel -> Hz (librosa `mel_to_hz(htk=False)`).
pub fn mel_to_hz(mel: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if mel >= min_log_mel {
        min_log_hz * (logstep * (mel - min_log_mel)).exp()
    } else {
        f_sp * mel
    }
}

/// The mel filterbank as `n_mels` rows of `1 + n_fft / 2` weights (librosa `filters.mel` with
/// `fmin = 0`, `fmax = sr / 2`, `htk = False`, `norm = "slaney"`).
pub fn mel_filterbank(sample_rate: u32, n_fft: usize, n_mels: usize) -> Vec<Vec<f64>> {
    let sr = f64::from(sample_rate);
    let n_bins = n_fft / 2 + 1;
    let fft_freqs: Vec<f64> = (0..n_bins).map(|k| k as f64 * sr / n_fft as f64).collect();
    let (mel_min, mel_max) = (hz_to_mel(0.0), hz_to_mel(sr / 2.0));
    // n_mels + 2 band edges, evenly spaced on the mel scale.
    let edges: Vec<f64> = (0..n_mels + 2)
        .map(|i| mel_to_hz(mel_min + (mel_max - mel_min) * i as f64 / (n_mels + 1) as f64))
        .collect();
    (0..n_mels)
        .map(|m| {
            let (lo, centre, hi) = (edges[m], edges[m + 1], edges[m + 2]);
            let norm = 2.0 / (hi - lo);
            fft_freqs
                .iter()
                .map(|&f| {
                    let rising = (f - lo) / (centre - lo);
                    let falling = (hi - f) / (hi - centre);
                    rising.min(falling).max(0.0) * norm
                })
                .collect()
        })
        .collect()
}

/// Precomputed tables for [`Mel::spectrogram`], packed for the encoder's fixed-order products (the
/// same bits on every CPU).
pub struct Mel {
    /// `(2 * N_BINS) x N_FFT`: windowed cosines then windowed sines, so one matrix product gives the
    /// real and imaginary parts of every frame's DFT.
    dft: Packed,
    /// `N_MELS x N_BINS`: the filterbank.
    filters: Packed,
}

impl Default for Mel {
    fn default() -> Self {
        Self::new()
    }
}

impl Mel {
    /// Builds the DFT and filterbank tables for the detected instruction set.
    pub fn new() -> Self {
        Self::with_isa(Isa::detect())
    }

    pub(crate) fn with_isa(isa: Isa) -> Self {
        let mut dft = vec![0f32; 2 * N_BINS * N_FFT];
        for n in 0..N_FFT {
            // Periodic Hann, as scipy's get_window("hann", N_FFT, fftbins=True).
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / N_FFT as f64).cos();
            for k in 0..N_BINS {
                // Reduce the phase exactly in integers before the trigonometry.
                let phase = 2.0 * std::f64::consts::PI * ((n * k) % N_FFT) as f64 / N_FFT as f64;
                dft[k * N_FFT + n] = (w * phase.cos()) as f32;
                dft[(N_BINS + k) * N_FFT + n] = (w * phase.sin()) as f32;
            }
        }
        let bank: Vec<f32> = mel_filterbank(SAMPLE_RATE, N_FFT, N_MELS)
            .iter()
            .flatten()
            .map(|&w| w as f32)
            .collect();
        Self {
            dft: Packed::new(&dft, 2 * N_BINS, N_FFT, isa),
            filters: Packed::new(&bank, N_MELS, N_BINS, isa),
        }
    }

    /// Number of frames for `n_samples` samples (centred framing).
    pub fn n_frames(n_samples: usize) -> usize {
        1 + n_samples / HOP
    }

    /// Power mel spectrogram of 16 kHz samples, `n_frames x N_MELS` row-major.
    pub fn spectrogram(&self, samples: &[f32]) -> Vec<f32> {
        let n_frames = Self::n_frames(samples.len());
        // Frames of the zero-padded signal, one row each.
        let pad = N_FFT / 2;
        let mut frames = vec![0f32; n_frames * N_FFT];
        for (t, row) in frames.chunks_exact_mut(N_FFT).enumerate() {
            let start = (t * HOP) as isize - pad as isize;
            for (j, v) in row.iter_mut().enumerate() {
                let i = start + j as isize;
                if i >= 0 && (i as usize) < samples.len() {
                    *v = samples[i as usize];
                }
            }
        }
        let mut spectrum = vec![0f32; n_frames * 2 * N_BINS];
        self.dft.accumulate(&frames, &mut spectrum, n_frames);
        let mut power = vec![0f32; n_frames * N_BINS];
        for (p, s) in power
            .chunks_exact_mut(N_BINS)
            .zip(spectrum.chunks_exact(2 * N_BINS))
        {
            let (re, im) = s.split_at(N_BINS);
            for k in 0..N_BINS {
                p[k] = re[k] * re[k] + im[k] * im[k];
            }
        }
        let mut mel = vec![0f32; n_frames * N_MELS];
        self.filters.accumulate(&power, &mut mel, n_frames);
        mel
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slaney_scale_matches_librosa_values() {
        // librosa.hz_to_mel(1000) == 15, hz_to_mel(8000) == 15 + ln(8) / (ln(6.4) / 27).
        assert!((hz_to_mel(1000.0) - 15.0).abs() < 1e-12);
        assert!((hz_to_mel(500.0) - 7.5).abs() < 1e-12);
        assert!((hz_to_mel(8000.0) - 45.245_640_471_924_965).abs() < 1e-9);
        for hz in [0.0, 123.0, 999.0, 1000.0, 4321.0, 8000.0] {
            assert!((mel_to_hz(hz_to_mel(hz)) - hz).abs() < 1e-9);
        }
    }

    #[test]
    fn filterbank_is_slaney_normalised_triangles() {
        let bank = mel_filterbank(16_000, 400, 40);
        assert_eq!(bank.len(), 40);
        assert!(
            bank.iter()
                .all(|r| r.len() == 201 && r.iter().all(|&w| w >= 0.0))
        );
        // Filter 0 spans 0..147.14 Hz with its peak at 73.57 Hz: bin 1 (40 Hz) is on its rising edge,
        // weight 40 / 73.57 * 2 / 147.14.
        assert!(
            (bank[0][1] - 0.007_390_209_369_789).abs() < 1e-9,
            "{}",
            bank[0][1]
        );
        assert_eq!(bank[0][0], 0.0);
        assert_eq!(bank[39][200], 0.0);
        // Slaney normalisation: each triangle's area over Hz is 1, i.e. sum(w) * 40 Hz per bin ~ 1.
        for (m, row) in bank.iter().enumerate().skip(4) {
            let area: f64 = row.iter().sum::<f64>() * 40.0;
            assert!((area - 1.0).abs() < 0.05, "filter {m}: area {area}");
        }
    }

    #[test]
    fn spectrogram_of_a_tone_peaks_in_the_right_channel() {
        let mel = Mel::new();
        let n = 16_000;
        let tone: Vec<f32> = (0..n)
            .map(|i| (2.0 * std::f32::consts::PI * 1000.0 * i as f32 / 16_000.0).sin())
            .collect();
        let spec = mel.spectrogram(&tone);
        assert_eq!(spec.len(), (1 + n / HOP) * N_MELS);
        let frame = &spec[50 * N_MELS..51 * N_MELS];
        let peak = frame
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        // 1 kHz is 15 mel; the band centres are 45.25 / 41 mel apart, so channel 13 (centre 15.45 mel)
        // or its neighbour 12 (14.35 mel) holds the tone.
        assert!(peak == 12 || peak == 13, "peak channel {peak}");
        // Silence stays exactly silent.
        let quiet = mel.spectrogram(&[0.0; 1600]);
        assert!(quiet.iter().all(|&v| v == 0.0));
    }
}
