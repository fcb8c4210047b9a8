//! Speaker identification in a room, on the FSDD subset in `tests/fixtures/fsdd` (CC BY-SA 4.0, see
//! its README; `CAIR_FSDD_DIR` points at a full copy instead): a quiet speaker's enrollment keeps his
//! speech whatever the gain, embeddings are the same bits on every kernel, and enrolled speakers are
//! identified through gain changes, noise and reverberation (`speech::perturb`, seeded). The encoder
//! weights come from `scripts/setup/voice-encoder.sh`.

use std::path::PathBuf;

use speech::audio::{Audio, load_wav};
use speech::encoder::preprocess::{denoise, preprocess_wav_report};
use speech::encoder::{Kernels, VoiceEncoder, default_model_path, preprocess_wav};
use speech::identify::{IdentifierConfig, SpeakerIdentifier, SpeakerProfile};
use speech::perturb::{NoiseKind, Perturbation, Rng};

fn fsdd_dir() -> PathBuf {
    std::env::var_os("CAIR_FSDD_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/fsdd")),
        PathBuf::from,
    )
}

fn recording(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    let path = fsdd_dir().join(format!("{digit}_{speaker}_{index}.wav"));
    let bytes =
        std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    load_wav(&bytes).expect("FSDD decodes").samples
}

/// Digits 0-9 of `indices`, each followed by a pause of 0.1-0.3 s; with the seconds of speech.
fn with_pauses(speaker: &str, indices: &[usize], rng: &mut Rng) -> (Vec<f32>, f64) {
    let (mut out, mut speech) = (Vec::new(), 0.0);
    for &i in indices {
        for d in 0..10 {
            let r = recording(d, speaker, i);
            speech += r.len() as f64 / 8000.0;
            out.extend(r);
            out.extend(vec![0.0; (rng.range(0.1, 0.3) * 8000.0) as usize]);
        }
    }
    (out, speech)
}

fn identifier() -> SpeakerIdentifier {
    let encoder = VoiceEncoder::load(None).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights are installed by scripts/setup/voice-encoder.sh)")
    });
    SpeakerIdentifier::new(encoder, IdentifierConfig::default())
}

/// theo, the quietest FSDD speaker, 12 dB quieter still in a quiet room, keeps at least 90 % of his
/// speech, exactly as a loud recording of the same speech would; his SNR is estimated.
#[test]
fn a_quiet_speaker_keeps_his_speech_whatever_the_gain() {
    let mut rng = Rng::new(10);
    let (clean, speech) = with_pauses("theo", &[5, 6, 7, 8], &mut rng);
    let room = |gain_db: f64| Perturbation {
        gain_db,
        noise: Some((NoiseKind::Pink, 30.0)),
        rt60: None,
    };
    let (quiet, quiet_report) =
        preprocess_wav_report(&Audio::new(room(-12.0).apply(&clean, 8000, &[], 3), 8000));
    let (loud, loud_report) =
        preprocess_wav_report(&Audio::new(room(6.0).apply(&clean, 8000, &[], 3), 8000));
    println!("speech {speech:.1} s; quiet {quiet_report:?}; loud {loud_report:?}");
    assert!(
        quiet_report.speech_seconds >= 0.9 * speech,
        "kept {:.1} of {speech:.1} s",
        quiet_report.speech_seconds
    );
    assert_eq!(quiet.len(), loud.len());
    let worst = quiet
        .iter()
        .zip(&loud)
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    assert!(
        worst < 1e-3,
        "quiet and loud preprocess differently: {worst}"
    );
    assert!(
        (25.0..40.0).contains(&quiet_report.snr_db),
        "{quiet_report:?}"
    );
    // Much noisier: the estimate follows.
    let noisy = Perturbation {
        gain_db: -12.0,
        noise: Some((NoiseKind::White, 5.0)),
        rt60: None,
    }
    .apply(&clean, 8000, &[], 4);
    let (_, noisy_report) = preprocess_wav_report(&Audio::new(noisy, 8000));
    assert!(noisy_report.snr_db < 12.0, "{noisy_report:?}");
}

/// The portable kernels and the detected ones (AVX2/FMA/F16C here, when present) give the same
/// embedding bit for bit, so a profile enrolled on one CPU scores the same on any other.
#[test]
fn embeddings_are_the_same_bits_on_every_kernel() {
    let bytes = std::fs::read(default_model_path()).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights are installed by scripts/setup/voice-encoder.sh)")
    });
    let detected = VoiceEncoder::from_bytes_with(&bytes, Kernels::Detected).expect("weights");
    let portable = VoiceEncoder::from_bytes_with(&bytes, Kernels::Portable).expect("weights");
    let clip = recording(3, "jackson", 0);
    let wav = preprocess_wav(&Audio::new(clip, 8000));
    let a = detected.embed_whole(&wav);
    let b = portable.embed_whole(&wav);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    assert!(worst <= 1e-5, "kernels differ by {worst}");
    assert_eq!(a, b, "kernels differ in the last bits");
    // Batched partials too (another row count per product).
    let parts = |e: &VoiceEncoder| e.embed_utterance(&wav).partials;
    assert_eq!(parts(&detected), parts(&portable));
}

/// RNNoise takes much of a steady noise away and keeps the speech, time-aligned: on 3 s of speech
/// with white noise at 10 dB SNR, the error against the clean speech falls.
#[test]
fn denoising_takes_noise_away_and_keeps_speech() {
    let clean: Vec<f32> = (0..6).flat_map(|d| recording(d, "george", 1)).collect();
    let clean = speech::audio::resample(&Audio::new(clean, 8000), 16_000).samples;
    let noisy = Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::White, 10.0)),
        rt60: None,
    }
    .apply(&clean, 16_000, &[], 5);
    let cleaned = denoise(&noisy);
    assert_eq!(cleaned.len(), noisy.len());
    let error = |x: &[f32]| {
        x.iter()
            .zip(&clean)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum::<f64>()
    };
    let gain_db = 10.0 * (error(&noisy) / error(&cleaned).max(1e-20)).log10();
    println!("error against the clean speech {gain_db:.1} dB lower after denoising");
    assert!(
        gain_db > 3.0,
        "denoising lowered the error by {gain_db:.1} dB only"
    );
}

/// The denoiser's FFT (rustfft, through nnnoiseless) takes whichever SIMD path the CPU has (AVX,
/// SSE, NEON): measured here against the plain scalar path on RNNoise's transform size, they differ
/// in the last bits only (below 1e-6 of the spectrum's peak).
#[test]
fn the_denoisers_fft_paths_differ_in_rounding_only() {
    use rustfft::num_complex::Complex32;
    let n = 480; // RNNoise's 960-sample real transform is a 480-point complex one.
    let mut rng = Rng::new(3);
    let signal: Vec<Complex32> = (0..n)
        .map(|_| Complex32::new(rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32))
        .collect();
    let run = |fft: std::sync::Arc<dyn rustfft::Fft<f32>>| {
        let mut buffer = signal.clone();
        fft.process(&mut buffer);
        buffer
    };
    let detected = run(rustfft::FftPlanner::new().plan_fft_forward(n));
    let scalar = run(rustfft::FftPlannerScalar::new().plan_fft_forward(n));
    let peak = scalar.iter().map(|c| c.norm()).fold(0f32, f32::max);
    let worst = detected
        .iter()
        .zip(&scalar)
        .map(|(a, b)| (a - b).norm())
        .fold(0f32, f32::max);
    println!(
        "detected vs scalar FFT: largest difference {:e} of the peak",
        worst / peak
    );
    assert!(
        worst / peak < 1e-6,
        "FFT paths differ by {worst} (peak {peak})"
    );
}

/// ... and an input changed by more than that (1e-6 relative) moves the embedding by less than
/// 1e-5, so profiles still move between machines.
#[test]
fn denoised_embeddings_do_not_depend_on_rounding() {
    let id = identifier();
    let clean: Vec<f32> = (0..4).flat_map(|d| recording(d, "jackson", 1)).collect();
    let noisy = Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::Pink, 15.0)),
        rt60: None,
    }
    .apply(&clean, 8000, &[], 9);
    let nudged: Vec<f32> = noisy.iter().map(|&x| x * (1.0 + 1e-6)).collect();
    let a = id.query(&Audio::new(noisy, 8000));
    let b = id.query(&Audio::new(nudged, 8000));
    let worst = a
        .embedding
        .iter()
        .zip(&b.embedding)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    println!("largest embedding difference {worst:e}");
    assert!(worst < 1e-5, "embeddings moved by {worst}");
}

/// Three speakers enrolled (about 18 s each, random gain, a quiet room); 2-3 s utterances of the
/// test split under gain -12..+6 dB with white, pink or babble noise at 10-30 dB or a reverberant
/// room. The fourth speaker never enrolled.
#[test]
fn speakers_are_identified_in_a_noisy_room() {
    let id = identifier();
    let mut rng = Rng::new(7);
    let enrolled = ["george", "jackson", "theo"];
    let mut profiles = Vec::new();
    for speaker in enrolled {
        let (clean, _) = with_pauses(speaker, &[5, 6, 7, 8], &mut rng);
        let p = Perturbation {
            gain_db: rng.range(-12.0, 6.0),
            noise: Some((NoiseKind::Pink, 30.0)),
            rt60: None,
        };
        let mut profile = SpeakerProfile::default();
        let (status, report) = id
            .enroll_checked(
                &mut profile,
                &Audio::new(p.apply(&clean, 8000, &[], rng.next_u64()), 8000),
            )
            .expect("usable enrollment");
        assert!(status.speech_seconds > 15.0, "{speaker}: {report:?}");
        profiles.push(profile);
    }
    let babble: Vec<Vec<f32>> = (0..10).map(|d| recording(d, "nicolas", 5)).collect();
    let babble: Vec<&[f32]> = babble.iter().map(Vec::as_slice).collect();
    let conditions = [
        (None, None),
        (Some((NoiseKind::White, 20.0)), None),
        (Some((NoiseKind::Babble, 20.0)), None),
        (Some((NoiseKind::Pink, 20.0)), Some(0.4)),
        (Some((NoiseKind::Pink, 10.0)), None),
    ];
    let (mut trials, mut top1, mut accepted_right) = (0, 0, 0);
    let (mut strangers, mut strangers_accepted) = (0, 0);
    for speaker in enrolled.iter().copied().chain(["nicolas"]) {
        for (k, (noise, rt60)) in conditions.iter().enumerate() {
            for u in 0..2 {
                // Five different recordings of index 0-1 per utterance (2-2.5 s of speech).
                let clean: Vec<f32> = (0..5)
                    .flat_map(|j| {
                        let mut r = recording((k * 3 + u * 5 + j * 2) % 10, speaker, (u + j) % 2);
                        r.extend(vec![0.0; 1200]);
                        r
                    })
                    .collect();
                let p = Perturbation {
                    gain_db: rng.range(-12.0, 6.0),
                    noise: *noise,
                    rt60: *rt60,
                };
                let audio = Audio::new(p.apply(&clean, 8000, &babble, rng.next_u64()), 8000);
                let result = id.identify(&audio, enrolled.iter().copied().zip(&profiles));
                if speaker == "nicolas" {
                    strangers += 1;
                    strangers_accepted += usize::from(result.speaker.is_some());
                } else {
                    trials += 1;
                    top1 += usize::from(result.ranking[0].speaker == speaker);
                    accepted_right += usize::from(result.speaker == Some(speaker));
                }
            }
        }
    }
    println!(
        "top-1 {top1}/{trials}, accepted and right {accepted_right}/{trials}, stranger accepted {strangers_accepted}/{strangers}"
    );
    assert!(top1 * 10 >= trials * 9, "top-1 {top1} of {trials}");
    assert!(
        accepted_right * 4 >= trials * 3,
        "accepted and right {accepted_right} of {trials}"
    );
    // The stranger: the benchmark measures the rate (0.9-4.8 % at 20 dB and above); 10 trials here.
    assert!(
        strangers_accepted * 5 <= strangers,
        "stranger accepted {strangers_accepted} of {strangers}"
    );
}
