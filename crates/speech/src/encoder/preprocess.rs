//! resemblyzer's `preprocess_wav`, made level-independent: resample to 16 kHz, shorten silences
//! longer than ~ 0.2 s, and bring the kept speech to -30 dBFS (resemblyzer only raises the whole
//! recording's volume, so a loud microphone and a quiet one gave different embeddings).
//!
//! resemblyzer finds silence with webrtcvad (mode 3) on 30 ms windows, smooths the flags with a
//! moving average of 8 windows, rounds, then dilates the voiced regions by 3 windows on each side.
//! We keep the same windows, smoothing and dilation but replace webrtcvad's GMM classifier by an
//! energy test against the signal's own levels: within 40 dB of its loud windows and at least 0.5 dB
//! above its noise floor (see [`VadConfig`]); no absolute level except digital silence. On the 9 FSDD utterances of
//! `crates/test-support/fixtures/reference/resemblyzer_embeddings.json` this keeps the same 30 ms windows as resemblyzer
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

/// The energy test replacing webrtcvad, relative to the recording's own levels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VadConfig {
    /// A window is voice when its level is within this many dB of the loud windows' (the 90th
    /// percentile: one click or cough must not raise the bar) ...
    pub below_loud_db: f64,
    /// ... and at least this many dB above the noise floor ...
    pub above_floor_db: f64,
    /// ... where the noise floor is this percentile of the windows' levels (0..1) ...
    pub floor_percentile: f64,
    /// ... and above this absolute level (dBFS), which only digital silence fails.
    pub silence_dbfs: f64,
}

impl Default for VadConfig {
    fn default() -> Self {
        Self {
            below_loud_db: 40.0,
            above_floor_db: 0.5,
            floor_percentile: 0.05,
            silence_dbfs: -100.0,
        }
    }
}

/// What preprocessing found in a recording.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PreprocessReport {
    /// Seconds of audio received.
    pub input_seconds: f64,
    /// Seconds of speech kept (the length of the preprocessed waveform).
    pub speech_seconds: f64,
    /// Estimated signal-to-noise ratio in dB: mean power of the voiced windows over the mean power
    /// of the quietest tenth (the noise floor), capped at 60; 60 when the floor is digital silence.
    pub snr_db: f64,
    /// Level of the voiced windows before normalisation, in dBFS.
    pub speech_dbfs: f64,
}

/// Highest SNR [`PreprocessReport::snr_db`] reports.
pub const MAX_REPORTED_SNR_DB: f64 = 60.0;

/// resemblyzer's `preprocess_wav` for audio at any rate, made level-independent; returns 16 kHz
/// samples.
pub fn preprocess_wav(audio: &Audio) -> Vec<f32> {
    preprocess_wav_report(audio).0
}

/// [`preprocess_wav`] and what it found (speech kept, estimated SNR).
pub fn preprocess_wav_report(audio: &Audio) -> (Vec<f32>, PreprocessReport) {
    preprocess_wav_with(audio, &VadConfig::default(), false)
}

/// [`preprocess_wav_report`] with an explicit VAD configuration, and with `denoise`, background
/// noise suppressed first ([`denoise`]).
///
/// Resample to 16 kHz; estimate the SNR on the recording as it came (so the report says what the
/// room was like); with `denoise`, suppress the noise; find the voiced 30 ms windows relative to
/// the recording's own noise floor and peak (so a quiet speaker is kept as fully as a loud one:
/// the rule sees only level differences); drop silences longer than ~0.2 s; then scale the kept
/// speech to -30 dBFS RMS, up or down, so that the encoder sees the same level whatever the
/// microphone gain was.
pub fn preprocess_wav_with(
    audio: &Audio,
    vad: &VadConfig,
    denoise: bool,
) -> (Vec<f32>, PreprocessReport) {
    let mut wav = resample(audio, SAMPLE_RATE).samples;
    let mut levels = window_levels(&wav);
    let mut report = PreprocessReport {
        input_seconds: audio.duration_seconds(),
        ..PreprocessReport::default()
    };
    let (speech, noise) = speech_and_noise_power(&levels, vad);
    if denoise {
        wav = self::denoise(&wav);
        levels = window_levels(&wav);
    }
    let keep = keep_mask_of_levels(&levels, vad);
    let mut out: Vec<f32> = wav
        .chunks_exact(VAD_WINDOW)
        .zip(&keep)
        .filter(|(_, k)| **k)
        .flat_map(|(w, _)| w.iter().copied())
        .collect();
    report.speech_seconds = out.len() as f64 / f64::from(SAMPLE_RATE);
    if !out.is_empty() {
        report.speech_dbfs = 10.0 * speech.max(1e-20).log10();
        report.snr_db = if noise <= 1e-10 {
            MAX_REPORTED_SNR_DB
        } else {
            (10.0 * ((speech - noise).max(1e-20) / noise).log10()).min(MAX_REPORTED_SNR_DB)
        };
        out = normalize_volume(out, TARGET_DBFS);
    }
    (out, report)
}

/// RNNoise rate and frame.
const DENOISE_RATE: u32 = 48_000;

/// Suppresses background noise in 16 kHz audio with RNNoise (Valin 2018, a recurrent network that
/// predicts band gains; the `nnnoiseless` port, which runs at 48 kHz): the same length out,
/// time-aligned. White or pink noise at 20 dB moves the encoder's embeddings of every voice
/// towards each other; this takes most of that away (figures in `crate::identify`).
pub fn denoise(wav: &[f32]) -> Vec<f32> {
    use nnnoiseless::DenoiseState;
    const FRAME: usize = DenoiseState::FRAME_SIZE;
    let up = resample(&Audio::new(wav.to_vec(), SAMPLE_RATE), DENOISE_RATE).samples;
    let mut state = DenoiseState::new();
    let mut out = Vec::with_capacity(up.len() + 2 * FRAME);
    let (mut input, mut frame) = ([0f32; FRAME], [0f32; FRAME]);
    // One frame of zeros after the signal flushes RNNoise's one-frame delay.
    for chunk in up.chunks(FRAME).chain(std::iter::once(&[][..])) {
        input.fill(0.0);
        for (i, &x) in input.iter_mut().zip(chunk) {
            *i = x * 32768.0;
        }
        state.process_frame(&mut frame, &input);
        out.extend(frame.iter().map(|&y| y / 32768.0));
    }
    let aligned: Vec<f32> = out.into_iter().skip(FRAME).take(up.len()).collect();
    let mut down = resample(&Audio::new(aligned, DENOISE_RATE), SAMPLE_RATE).samples;
    down.truncate(wav.len());
    down
}

/// Scales to `target_dbfs` RMS (up or down), clipping to -1..1.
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
    let gain = 10f64.powf((target_dbfs - 20.0 * rms.log10()) / 20.0) as f32;
    wav.iter_mut()
        .for_each(|s| *s = (*s * gain).clamp(-1.0, 1.0));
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

/// Level of each whole 30 ms window, in dBFS (mean power).
fn window_levels(wav: &[f32]) -> Vec<f64> {
    wav.chunks_exact(VAD_WINDOW)
        .map(|w| {
            let e = w.iter().map(|&s| f64::from(s) * f64::from(s)).sum::<f64>();
            10.0 * (e / VAD_WINDOW as f64 + 1e-20).log10()
        })
        .collect()
}

/// The noise floor (the `floor_percentile` of the levels) and the voice threshold, in dBFS.
fn floor_and_threshold(levels: &[f64], vad: &VadConfig) -> (f64, f64) {
    // Digitally silent windows say nothing about the noise floor (zero padding between noisy parts).
    let mut sorted: Vec<f64> = levels
        .iter()
        .copied()
        .filter(|&l| l >= vad.silence_dbfs)
        .collect();
    if sorted.is_empty() {
        return (vad.silence_dbfs, vad.silence_dbfs);
    }
    sorted.sort_by(f64::total_cmp);
    let floor =
        sorted[((sorted.len() - 1) as f64 * vad.floor_percentile.clamp(0.0, 1.0)).round() as usize];
    let loud = sorted[((sorted.len() - 1) as f64 * 0.9).round() as usize];
    // A floor within 10 dB of the loud windows is no noise floor: the recording is (nearly) all
    // voice, and the floor rule would cut its softer half.
    let floor_rule = if loud - floor >= 10.0 {
        floor + vad.above_floor_db
    } else {
        f64::NEG_INFINITY
    };
    let threshold = (loud - vad.below_loud_db)
        .max(floor_rule)
        .max(vad.silence_dbfs);
    (floor, threshold)
}

/// Mean power of the voiced windows and of the windows at or below the noise floor.
fn speech_and_noise_power(levels: &[f64], vad: &VadConfig) -> (f64, f64) {
    if levels.is_empty() {
        return (0.0, 0.0);
    }
    let (floor, threshold) = floor_and_threshold(levels, vad);
    let mean = |pick: &dyn Fn(f64) -> bool| {
        let v: Vec<f64> = levels
            .iter()
            .filter(|&&l| pick(l))
            .map(|&l| 10f64.powf(l / 10.0))
            .collect();
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    (
        mean(&|l| l >= threshold),
        mean(&|l| l <= floor && l >= vad.silence_dbfs),
    )
}

/// Which 30 ms windows [`trim_long_silences`] keeps.
pub fn keep_mask(wav: &[f32], vad: &VadConfig) -> Vec<bool> {
    keep_mask_of_levels(&window_levels(wav), vad)
}

fn keep_mask_of_levels(levels: &[f64], vad: &VadConfig) -> Vec<bool> {
    let n_windows = levels.len();
    if n_windows == 0 {
        return Vec::new();
    }
    let (_, threshold) = floor_and_threshold(levels, vad);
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
    fn volume_is_brought_to_the_target_both_ways() {
        for level in [0.001f32, 0.5] {
            let out = normalize_volume(vec![level; 1000], TARGET_DBFS);
            let rms = (out.iter().map(|s| s * s).sum::<f32>() / 1000.0).sqrt();
            assert!((20.0 * rms.log10() + 30.0).abs() < 0.01, "{level}: {rms}");
        }
    }

    /// A quiet recording and a loud one of the same speech give the same preprocessed waveform,
    /// and noise well below the speech is found as the floor.
    #[test]
    fn preprocessing_does_not_depend_on_the_level() {
        let mut speechy = Vec::new();
        for burst in 0..6 {
            speechy.extend((0..8000).map(|i| {
                0.2 * (i as f32 * 0.05 * (1.0 + burst as f32 * 0.1)).sin()
                    * (i as f32 / 8000.0 * 3.1).sin()
            }));
            speechy.extend(vec![0.0f32; 6000]);
        }
        let mut rng = crate::perturb::Rng::new(1);
        let noise = crate::perturb::white_noise(speechy.len(), &mut rng);
        let noisy: Vec<f32> = speechy
            .iter()
            .zip(&noise)
            .map(|(s, n)| s + 0.002 * n)
            .collect();
        let (loud, report_loud) = preprocess_wav_report(&Audio::new(noisy.clone(), 16_000));
        let quiet_in: Vec<f32> = noisy.iter().map(|s| s * 0.01).collect();
        let (quiet, report_quiet) = preprocess_wav_report(&Audio::new(quiet_in, 16_000));
        assert_eq!(loud.len(), quiet.len());
        let worst = loud
            .iter()
            .zip(&quiet)
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(worst < 1e-4, "{worst}");
        assert!((report_loud.snr_db - report_quiet.snr_db).abs() < 0.01);
        assert!((report_loud.speech_dbfs - report_quiet.speech_dbfs - 40.0).abs() < 0.01);
        // Speech 3 of the 5.25 s (plus kept margins), SNR about 10 log10(0.2^2 / 4 / 0.002^2) = 34 dB.
        assert!(
            report_loud.speech_seconds > 3.0 && report_loud.speech_seconds < 4.5,
            "{report_loud:?}"
        );
        assert!(
            report_loud.snr_db > 25.0 && report_loud.snr_db < 40.0,
            "{report_loud:?}"
        );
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
