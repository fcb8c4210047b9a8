//! Whisper's input: the log-mel spectrogram exactly as OpenAI's `whisper.audio.log_mel_spectrogram`
//! computes it, because the model was trained on that and nothing else (ct2rs' own front end
//! normalises per frame and does not centre its window; both cost accuracy and speed).
//!
//! Steps, for 16 kHz mono samples:
//! 1. append `padding` zero samples (Whisper's transcription appends 30 s, so a short clip is the
//!    start of a 30 s window of silence);
//! 2. short-time Fourier transform as `torch.stft(n_fft=400, hop=160, window=hann(400, periodic),
//!    center=True, pad_mode="reflect")`, dropping the last frame;
//! 3. power spectrum through the 80-band Slaney mel filterbank (`librosa.filters.mel(16000, 400, 80)`);
//! 4. `log10(max(mel, 1e-10))`, floored at the spectrogram's maximum minus 8, then `(x + 4) / 4`.
//!
//! Frames that lie wholly in the appended zeros are exactly zero, so they are not transformed.

use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};

/// Whisper's sample rate.
pub const SAMPLE_RATE: u32 = 16_000;
/// FFT size and window length: 25 ms.
pub const N_FFT: usize = 400;
/// Hop between frames: 10 ms.
pub const HOP: usize = 160;
/// Mel bands of Whisper base (large-v3 has 128).
pub const N_MELS: usize = 80;
/// Frames in one 30 s window, the encoder's full input.
pub const WINDOW_FRAMES: usize = 3000;
/// Samples in one 30 s window.
pub const WINDOW_SAMPLES: usize = WINDOW_FRAMES * HOP;
const N_BINS: usize = N_FFT / 2 + 1;

/// Log-mel spectrogram, `N_MELS` rows of `n_frames` values (row-major, the layout the encoder
/// takes as `[1, N_MELS, n_frames]`).
#[derive(Debug, Clone, PartialEq)]
pub struct LogMel {
    /// `N_MELS * n_frames` values, band-major.
    pub values: Vec<f32>,
    /// Frames per band.
    pub n_frames: usize,
}

impl LogMel {
    /// Frames `start..start + len` of every band, zero past the end (Whisper's `pad_or_trim`).
    pub fn window(&self, start: usize, len: usize) -> Vec<f32> {
        let mut out = vec![0.0; N_MELS * len];
        for band in 0..N_MELS {
            let row = &self.values[band * self.n_frames..(band + 1) * self.n_frames];
            // Past the end: silence, not a panic.
            let start = start.min(row.len());
            let available = row.len().saturating_sub(start).min(len);
            out[band * len..band * len + available].copy_from_slice(&row[start..start + available]);
        }
        out
    }
}

/// Precomputed window, filterbank and FFT plan; shared by every transcription.
pub struct FeatureExtractor {
    window: Vec<f32>,
    /// `N_MELS x N_BINS`, row-major.
    filters: Vec<f32>,
    fft: Arc<dyn RealToComplex<f32>>,
}

impl Default for FeatureExtractor {
    fn default() -> Self {
        Self::new()
    }
}

impl FeatureExtractor {
    /// Builds the tables.
    pub fn new() -> Self {
        // Periodic Hann, as torch.hann_window(400).
        let window = (0..N_FFT)
            .map(|n| {
                (0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / N_FFT as f64).cos()) as f32
            })
            .collect();
        let filters = speech::encoder::mel::mel_filterbank(SAMPLE_RATE, N_FFT, N_MELS)
            .into_iter()
            .flatten()
            .map(|w| w as f32)
            .collect();
        let fft = RealFftPlanner::<f32>::new().plan_fft_forward(N_FFT);
        Self {
            window,
            filters,
            fft,
        }
    }

    /// The log-mel spectrogram of `samples` (16 kHz) followed by `padding` zero samples.
    pub fn log_mel(&self, samples: &[f32], padding: usize) -> LogMel {
        let total = samples.len() + padding;
        // torch.stft(center=True) gives 1 + total / HOP frames; Whisper drops the last one.
        let n_frames = total / HOP;
        let half = N_FFT / 2;
        // Reflect-padded signal value at index `i` of the centred frame grid.
        let at = |i: isize| -> f32 {
            let j = i - half as isize;
            let j = if j < 0 {
                -j
            } else if j >= total as isize {
                2 * (total as isize - 1) - j
            } else {
                j
            };
            samples.get(j as usize).copied().unwrap_or(0.0)
        };
        // Frames whose samples (reflections included) all lie past the real samples are zero.
        let last_nonzero_frame = (samples.len() + half).div_ceil(HOP).min(n_frames);
        let mut mel = vec![0f32; N_MELS * n_frames];
        let mut input = self.fft.make_input_vec();
        let mut spectrum = self.fft.make_output_vec();
        let mut power = [0f32; N_BINS];
        for t in 0..last_nonzero_frame {
            let start = (t * HOP) as isize;
            for (n, v) in input.iter_mut().enumerate() {
                *v = at(start + n as isize) * self.window[n];
            }
            if self.fft.process(&mut input, &mut spectrum).is_err() {
                // Unreachable: the buffers come from the plan itself.
                continue;
            }
            for (p, c) in power.iter_mut().zip(&spectrum) {
                *p = c.norm_sqr();
            }
            for band in 0..N_MELS {
                let weights = &self.filters[band * N_BINS..(band + 1) * N_BINS];
                mel[band * n_frames + t] = weights.iter().zip(&power).map(|(w, p)| w * p).sum();
            }
        }
        let mut values: Vec<f32> = mel.iter().map(|&m| m.max(1e-10).log10()).collect();
        let max = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        for v in &mut values {
            *v = (v.max(max - 8.0) + 4.0) / 4.0;
        }
        LogMel { values, n_frames }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_count_and_layout_follow_whisper() {
        let fx = FeatureExtractor::new();
        let one_second = vec![0.1f32; 16_000];
        let mel = fx.log_mel(&one_second, WINDOW_SAMPLES);
        // (16000 + 480000) / 160 frames, as log_mel_spectrogram(padding=N_SAMPLES) gives.
        assert_eq!(mel.n_frames, 3100);
        assert_eq!(mel.values.len(), N_MELS * 3100);
        assert_eq!(mel.window(0, WINDOW_FRAMES).len(), N_MELS * WINDOW_FRAMES);
    }

    #[test]
    fn a_tone_lights_its_band_and_silence_sits_at_the_floor() {
        let fx = FeatureExtractor::new();
        let tone: Vec<f32> = (0..32_000)
            .map(|i| 0.5 * (2.0 * std::f32::consts::PI * 1000.0 * i as f32 / 16_000.0).sin())
            .collect();
        let mel = fx.log_mel(&tone, 16_000);
        let frame = 100;
        let column: Vec<f32> = (0..N_MELS)
            .map(|b| mel.values[b * mel.n_frames + frame])
            .collect();
        let peak = column
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        // 1 kHz is 15 mel; with 80 bands 45.25 / 81 mel apart the tone falls in band 26 or 27.
        assert!(peak == 26 || peak == 27, "peak band {peak}");
        // The dynamic range is 8 log10 units, i.e. 2 after the (x + 4) / 4 scaling.
        let max = mel.values.iter().copied().fold(f32::MIN, f32::max);
        let min = mel.values.iter().copied().fold(f32::MAX, f32::min);
        assert!((max - min - 2.0).abs() < 1e-5, "range {}", max - min);
        // The appended second of zeros is at the floor in every band.
        let silent = mel.n_frames - 10;
        assert!((0..N_MELS).all(|b| mel.values[b * mel.n_frames + silent] == min));
    }

    #[test]
    fn reflect_padding_matches_torch_at_the_start() {
        // Frame 0 is centred on sample 0: its left half mirrors samples 1..=200.
        let fx = FeatureExtractor::new();
        let ramp: Vec<f32> = (0..1000).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut mirrored: Vec<f32> = ramp[1..=200].iter().rev().copied().collect();
        mirrored.extend_from_slice(&ramp[..200]);
        let direct = fx.log_mel(&ramp, 0);
        // The same frame computed by hand through the same FFT.
        let mut input: Vec<f32> = mirrored
            .iter()
            .zip(&fx.window)
            .map(|(s, w)| s * w)
            .collect();
        let mut spectrum = fx.fft.make_output_vec();
        fx.fft.process(&mut input, &mut spectrum).unwrap();
        let power: Vec<f32> = spectrum.iter().map(|c| c.norm_sqr()).collect();
        let band = 10;
        let expected: f32 = fx.filters[band * N_BINS..(band + 1) * N_BINS]
            .iter()
            .zip(&power)
            .map(|(w, p)| w * p)
            .sum();
        let max = direct.values.iter().copied().fold(f32::MIN, f32::max) * 4.0 - 4.0;
        let expected = (expected.max(1e-10).log10().max(max - 8.0) + 4.0) / 4.0;
        assert!((direct.values[band * direct.n_frames] - expected).abs() < 1e-5);
    }
}
