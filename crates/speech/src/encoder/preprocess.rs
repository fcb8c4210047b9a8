//! resemblyzer's `preprocess_wav`: resample to 16 kHz, raise the volume to -30 dBFS (never lower
//! it), and shorten silences longer than ~ 0.2 s.
//!
//! resemblyzer finds silence with webrtcvad (mode 3) on 30 ms windows, smooths the flags with a
//! moving average of 8 windows, rounds, then dilates the voiced regions by 3 windows on each side.
//! We keep the same windows, smoothing and dilation but replace webrtcvad's GMM classifier by an
//! energy test against the signal's own level (see [`VadConfig`]). On the 9 FSDD utterances of
//! `shared/reference/resemblyzer_embeddings.json` this keeps the same 30 ms windows as resemblyzer
//! for 677 of 683 windows (7 of 9 utterances identical); webrtcvad also drops steady background hiss
//! 20 dB below the speech (nicolas), which an energy test cannot tell from soft speech: a noise-floor
//! rule tried for it trimmed more real speech than it saved. The reference test prints the figures.

use crate::audio::{Audio, resample};

use super::mel::SAMPLE_RATE;

/// Target loudness of the volume normalisation, in dBFS.
pub const TARGET_DBFS: f64 = -30.0;
/// VAD window: 30 ms at 16 kHz.
const VAD_WINDOW: usize = 480;
/// Moving-average width over VAD windows.
const VAD_AVERAGE: usize = 8;
/// Longest silence kept, in windows (the dilation reaches this many windows / 2 on each side).
const VAD_MAX_SILENCE: usize = 6;

/// The energy test replacing webrtcvad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VadConfig {
    /// A window is voice when its RMS is within this many dB of the loudest window's RMS ...
    pub below_peak_db: f64,
    /// ... and above this absolute level (dBFS), so that a silent file stays silent.
    pub floor_dbfs: f64,
}

impl Default for VadConfig {
    fn default() -> Self {
        Self {
            below_peak_db: 35.0,
            floor_dbfs: -60.0,
        }
    }
}

/// resemblyzer's `preprocess_wav` for audio at any rate; returns 16 kHz samples.
pub fn preprocess_wav(audio: &Audio) -> Vec<f32> {
    preprocess_wav_with(audio, &VadConfig::default())
}

/// [`preprocess_wav`] with an explicit VAD configuration.
pub fn preprocess_wav_with(audio: &Audio, vad: &VadConfig) -> Vec<f32> {
    let wav = resample(audio, SAMPLE_RATE).samples;
    let wav = normalize_volume(wav, TARGET_DBFS);
    trim_long_silences(&wav, vad)
}

/// Scales to `target_dbfs` RMS when the signal is quieter; louder signals are left alone.
pub fn normalize_volume(mut wav: Vec<f32>, target_dbfs: f64) -> Vec<f32> {
    if wav.is_empty() {
        return wav;
    }
    let rms = (wav
        .iter()
        .map(|&s| f64::from(s) * f64::from(s))
        .sum::<f64>()
        / wav.len() as f64)
        .sqrt();
    if rms <= 0.0 {
        return wav;
    }
    let change = target_dbfs - 20.0 * rms.log10();
    if change > 0.0 {
        let gain = 10f64.powf(change / 20.0) as f32;
        wav.iter_mut().for_each(|s| *s *= gain);
    }
    wav
}

/// Drops silences longer than 6 windows (180 ms); the tail that does not fill a window is
/// dropped, as in resemblyzer.
pub fn trim_long_silences(wav: &[f32], vad: &VadConfig) -> Vec<f32> {
    let keep = keep_mask(wav, vad);
    wav.chunks_exact(VAD_WINDOW)
        .zip(&keep)
        .filter(|(_, k)| **k)
        .flat_map(|(w, _)| w.iter().copied())
        .collect()
}

/// Which 30 ms windows [`trim_long_silences`] keeps.
pub fn keep_mask(wav: &[f32], vad: &VadConfig) -> Vec<bool> {
    let n_windows = wav.len() / VAD_WINDOW;
    if n_windows == 0 {
        return Vec::new();
    }
    let levels: Vec<f64> = wav
        .chunks_exact(VAD_WINDOW)
        .map(|w| {
            // resemblyzer's VAD sees 16-bit PCM: quantise the same way.
            let e = w
                .iter()
                .map(|&s| (f64::from(s) * 32767.0).round().clamp(-32768.0, 32767.0) / 32768.0)
                .map(|s| s * s)
                .sum::<f64>();
            10.0 * (e / VAD_WINDOW as f64 + 1e-20).log10()
        })
        .collect();
    let peak = levels.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let threshold = (peak - vad.below_peak_db).max(vad.floor_dbfs);
    let flags: Vec<f64> = levels
        .iter()
        .map(|&l| if l >= threshold { 1.0 } else { 0.0 })
        .collect();

    // Centred moving average, zero-padded ((w-1)/2 before, w/2 after), then rounded half to even
    // (numpy's rule: exactly half the windows voiced rounds to silence).
    let before = (VAD_AVERAGE - 1) / 2;
    let smoothed: Vec<bool> = (0..n_windows)
        .map(|i| {
            let lo = i as isize - before as isize;
            let sum: f64 = (lo..lo + VAD_AVERAGE as isize)
                .filter(|&j| j >= 0 && (j as usize) < n_windows)
                .map(|j| flags[j as usize])
                .sum();
            (sum / VAD_AVERAGE as f64).round_ties_even() >= 1.0
        })
        .collect();
    // Binary dilation with a structuring element of VAD_MAX_SILENCE + 1 windows, centred as scipy does
    // (3 windows back and 3 forward for 7).
    let len = VAD_MAX_SILENCE + 1;
    let back = len / 2;
    let forward = len - 1 - back;
    (0..n_windows)
        .map(|i| {
            let lo = i.saturating_sub(forward);
            let hi = (i + back).min(n_windows - 1);
            (lo..=hi).any(|j| smoothed[j])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_is_raised_but_never_lowered() {
        let quiet = vec![0.001f32; 1000];
        let raised = normalize_volume(quiet, TARGET_DBFS);
        let rms = (raised.iter().map(|s| s * s).sum::<f32>() / 1000.0).sqrt();
        assert!((20.0 * rms.log10() + 30.0).abs() < 0.01, "{rms}");
        let loud = vec![0.5f32; 10];
        assert_eq!(normalize_volume(loud.clone(), TARGET_DBFS), loud);
    }

    #[test]
    fn long_silences_shrink_and_short_ones_stay() {
        let tone = |n: usize| {
            (0..n)
                .map(|i| 0.3 * (i as f32 * 0.2).sin())
                .collect::<Vec<_>>()
        };
        let mut wav = tone(16_000);
        wav.extend(vec![0.0; 32_000]); // 2 s of silence
        wav.extend(tone(16_000));
        let out = trim_long_silences(&wav, &VadConfig::default());
        // The 2 s gap shrinks to a few windows of margin (~ 0.2-0.3 s), the speech stays.
        assert!(
            out.len() > 32_000 && out.len() < 32_000 + 8 * VAD_WINDOW * 2,
            "{}",
            out.len()
        );
        let mut short_gap = tone(16_000);
        short_gap.extend(vec![0.0; 1_440]); // 90 ms
        short_gap.extend(tone(16_000));
        let n = short_gap.len() / VAD_WINDOW * VAD_WINDOW;
        assert_eq!(
            trim_long_silences(&short_gap, &VadConfig::default()).len(),
            n
        );
    }
}
