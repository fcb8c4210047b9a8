//! Speaker identification benchmark on FSDD (george, jackson, nicolas, theo; 8 kHz, resampled by us).
//!
//! Run: `scripts/setup/voice-encoder.sh && cargo bench -p speech --bench speaker_id`
//!
//! Enrollment: ~20 s per speaker from recordings with index 5-49. Tests: 2 s utterances made of five
//! recordings with index 0-4 (closed-set accuracy, equal error rate over all test x profile pairs),
//! and single recordings (~0.4 s) with three ways of embedding them. Also prints the encoder's CPU
//! time per second of audio on one core.

use std::time::Instant;

use speech::audio::Audio;
use speech::encoder::{PartialConfig, VoiceEncoder, cosine, mean_embedding, preprocess_wav};
use speech::identify::{IdentifierConfig, Query, SpeakerIdentifier, SpeakerProfile};

const SPEAKERS: [&str; 4] = ["george", "jackson", "nicolas", "theo"];
const ENROLL_SECONDS: f64 = 20.0;

/// From the repository's subset (indices 0-12), or the whole dataset with `CAIR_FSDD_DIR`.
fn recording(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    test_support::fsdd::recording(digit, speaker, index, test_support::fsdd::SAMPLE_RATE)
}

/// CPU time of this thread in seconds (Linux schedstat), falling back to wall time elsewhere.
fn thread_cpu_seconds(wall: Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// Equal error rate and its threshold from genuine and impostor scores.
fn equal_error_rate(genuine: &[f32], impostor: &[f32]) -> (f64, f32) {
    let mut thresholds: Vec<f32> = genuine.iter().chain(impostor).copied().collect();
    thresholds.sort_by(f32::total_cmp);
    let mut best = (f64::INFINITY, 0.0, 0.0f32);
    for &t in &thresholds {
        let frr = genuine.iter().filter(|&&s| s < t).count() as f64 / genuine.len() as f64;
        let far = impostor.iter().filter(|&&s| s >= t).count() as f64 / impostor.len() as f64;
        if (frr - far).abs() < best.0 {
            best = ((frr - far).abs(), (frr + far) / 2.0, t);
        }
    }
    (best.1, best.2)
}

struct Trial {
    speaker: usize,
    wav: Vec<f32>,
}

fn main() {
    let encoder = VoiceEncoder::load(None).unwrap_or_else(|e| panic!("{e}"));
    let id = SpeakerIdentifier::new(encoder, IdentifierConfig::default());
    let enc = id.encoder();
    let start = Instant::now();

    // Enrollment: recordings 5.. in digit-major order until 20 s of raw audio.
    let mut profiles = Vec::new();
    let mut enroll_audio = 0.0;
    let mut enroll_cpu = 0.0;
    for speaker in SPEAKERS {
        let mut raw = Vec::new();
        'fill: for index in 5..50 {
            for digit in 0..10 {
                raw.extend(recording(digit, speaker, index));
                if raw.len() as f64 / 8000.0 >= ENROLL_SECONDS {
                    break 'fill;
                }
            }
        }
        let wav = preprocess_wav(&Audio::new(raw, 8000));
        let mut profile = SpeakerProfile::default();
        let t0 = thread_cpu_seconds(start);
        let status = id.enroll_preprocessed(&mut profile, &wav);
        enroll_cpu += thread_cpu_seconds(start) - t0;
        enroll_audio += wav.len() as f64 / 16_000.0;
        println!(
            "enrolled {speaker}: {:.1} s of speech, enough: {}",
            status.speech_seconds, status.enough
        );
        profiles.push(profile);
    }

    // Tests: five recordings of index 0-4, a different mix for each of 25 rotations per speaker; and
    // the 50 single recordings per speaker.
    let mut long_trials = Vec::new();
    let mut short_trials = Vec::new();
    for (s, speaker) in SPEAKERS.iter().enumerate() {
        let singles: Vec<Vec<f32>> = (0..10)
            .flat_map(|d| (0..5).map(move |i| (d, i)))
            .map(|(d, i)| recording(d, speaker, i))
            .collect();
        for k in 0..25 {
            let raw: Vec<f32> = (0..5)
                .flat_map(|j| singles[(k * 7 + j * 11) % singles.len()].iter().copied())
                .collect();
            long_trials.push(Trial {
                speaker: s,
                wav: preprocess_wav(&Audio::new(raw, 8000)),
            });
        }
        for raw in &singles {
            short_trials.push(Trial {
                speaker: s,
                wav: preprocess_wav(&Audio::new(raw.clone(), 8000)),
            });
        }
    }

    // 2 s tests: our query path (each utterance embedded whole), then resemblyzer's overlapping
    // 1.6 s partials for comparison.
    let mut test_audio = 0.0;
    for t in &long_trials {
        test_audio += t.wav.len() as f64 / 16_000.0;
    }
    let mut test_cpu = 0.0;
    for (label, style) in [
        ("default (whole utterance)", 0),
        ("resemblyzer partials (rate 1.3)", 1),
        ("0.5 s windows", 2),
    ] {
        let t0 = thread_cpu_seconds(start);
        let queries: Vec<Query> = long_trials
            .iter()
            .map(|t| {
                let speech_seconds = t.wav.len() as f64 / 16_000.0;
                match style {
                    1 => Query {
                        speech_seconds,
                        short: false,
                        embedding: enc.embed_utterance(&t.wav).embedding,
                    },
                    2 => Query {
                        speech_seconds,
                        short: true,
                        embedding: mean_embedding(&id.window_embeddings(&t.wav)),
                    },
                    _ => id.query_preprocessed(&t.wav),
                }
            })
            .collect();
        let cpu = thread_cpu_seconds(start) - t0;
        if style == 0 {
            test_cpu = cpu;
        }
        let mut correct = 0;
        let mut accepted = 0;
        let mut rejected = 0;
        let (mut genuine, mut impostor) = (Vec::new(), Vec::new());
        for (t, q) in long_trials.iter().zip(&queries) {
            let result = id.identify_query(q, profiles.iter().enumerate());
            if result.ranking[0].speaker == t.speaker {
                correct += 1;
            }
            if result.speaker == Some(t.speaker) {
                accepted += 1;
            }
            // Open set: the same utterance when its speaker never enrolled must be "unknown".
            let others = profiles.iter().enumerate().filter(|(i, _)| *i != t.speaker);
            if id.identify_query(q, others).speaker.is_none() {
                rejected += 1;
            }
            for r in &result.ranking {
                if r.speaker == t.speaker {
                    genuine.push(r.score)
                } else {
                    impostor.push(r.score)
                }
            }
        }
        let (eer, eer_threshold) = equal_error_rate(&genuine, &impostor);
        let lowest_genuine = genuine.iter().copied().fold(f32::INFINITY, f32::min);
        let highest_impostor = impostor.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        println!(
            "2 s tests, {label} ({} utterances, mean {:.2} s): closed-set accuracy {:.1} %, EER {:.2} % at threshold {eer_threshold:.3} \
             (lowest genuine {lowest_genuine:.3}, highest impostor {highest_impostor:.3}); at the default thresholds \
             {:.1} % accepted as the right speaker, {:.1} % rejected as unknown when their speaker is not enrolled; \
             {:.4} CPU-s per s of audio",
            long_trials.len(),
            test_audio / long_trials.len() as f64,
            100.0 * correct as f64 / long_trials.len() as f64,
            100.0 * eer,
            100.0 * accepted as f64 / long_trials.len() as f64,
            100.0 * rejected as f64 / long_trials.len() as f64,
            cpu / test_audio
        );
    }

    // Single recordings, three ways.
    let padded_profiles: Vec<Vec<f32>> = profiles.iter().map(SpeakerProfile::embedding).collect();
    let mut acc = [0usize; 3];
    let mut short_audio = 0.0;
    let mut short_cpu = 0.0;
    let (mut short_accepted, mut short_rejected) = (0usize, 0usize);
    let mut short_genuine = Vec::new();
    let mut short_impostor = Vec::new();
    for t in &short_trials {
        short_audio += t.wav.len() as f64 / 16_000.0;
        // (a) resemblyzer: zero-padded to a 1.6 s partial, against the 1.6 s profile.
        let padded = enc
            .embed_utterance_with(&t.wav, &PartialConfig::default())
            .embedding;
        let a = argmax(padded_profiles.iter().map(|p| cosine(&padded, p)));
        // (b) unpadded, against the 1.6 s profile.
        let whole = enc.embed_whole(&t.wav);
        let b = argmax(padded_profiles.iter().map(|p| cosine(&whole, p)));
        // (c) our short-clip path: unpadded, against the 0.5 s-window profile.
        let t0 = thread_cpu_seconds(start);
        let q = id.query_preprocessed(&t.wav);
        short_cpu += thread_cpu_seconds(start) - t0;
        let result = id.identify_query(&q, profiles.iter().enumerate());
        for r in &result.ranking {
            if r.speaker == t.speaker {
                short_genuine.push(r.score)
            } else {
                short_impostor.push(r.score)
            }
        }
        if result.speaker == Some(t.speaker) {
            short_accepted += 1;
        }
        let others = profiles.iter().enumerate().filter(|(i, _)| *i != t.speaker);
        if id.identify_query(&q, others).speaker.is_none() {
            short_rejected += 1;
        }
        for (slot, guess) in [a, b, result.ranking[0].speaker].into_iter().enumerate() {
            if guess == t.speaker {
                acc[slot] += 1;
            }
        }
    }
    let n = short_trials.len() as f64;
    let (short_eer, short_thr) = equal_error_rate(&short_genuine, &short_impostor);
    println!(
        "single recordings ({} clips, mean {:.2} s): accuracy padded like resemblyzer {:.1} %, unpadded vs 1.6 s profile {:.1} %, \
         unpadded vs 0.5 s profile (default) {:.1} %; EER of the default {:.2} % at {short_thr:.3}; at the default short threshold \
         {:.1} % accepted as the right speaker, {:.1} % rejected as unknown when their speaker is not enrolled",
        short_trials.len(),
        short_audio / n,
        100.0 * acc[0] as f64 / n,
        100.0 * acc[1] as f64 / n,
        100.0 * acc[2] as f64 / n,
        100.0 * short_eer,
        100.0 * short_accepted as f64 / n,
        100.0 * short_rejected as f64 / n
    );

    // Speed: the encoder on a long stretch, then what the 2 s tests and enrollment cost.
    let long_wav: Vec<f32> = long_trials
        .iter()
        .take(30)
        .flat_map(|t| t.wav.iter().copied())
        .collect();
    let secs = long_wav.len() as f64 / 16_000.0;
    let t0 = thread_cpu_seconds(start);
    let e = enc.embed_utterance(&long_wav);
    let resemblyzer_cpu = thread_cpu_seconds(start) - t0;
    let t0 = thread_cpu_seconds(start);
    let _ = id.query_preprocessed(&long_wav);
    let query_cpu = thread_cpu_seconds(start) - t0;
    println!(
        "embedding CPU-s per s of audio (one thread): {secs:.0} s utterance {:.4} with resemblyzer's partials ({} partials), \
         {:.4} with our query partials (no overlap); 2 s tests {:.4}; single recordings {:.4}; enrollment {:.4} (1.6 s partials + 0.5 s windows)",
        resemblyzer_cpu / secs,
        e.partials.len(),
        query_cpu / secs,
        test_cpu / test_audio,
        short_cpu / short_audio,
        enroll_cpu / enroll_audio
    );
    // Preprocessing (resampling, volume, silence trimming) of the recorder's 44.1 kHz audio.
    let recorder_audio = speech::audio::resample(&Audio::new(long_wav.clone(), 16_000), 44_100);
    let t0 = thread_cpu_seconds(start);
    let _ = preprocess_wav(&recorder_audio);
    println!(
        "preprocess_wav of 44.1 kHz audio: {:.4} CPU-s per s of audio",
        (thread_cpu_seconds(start) - t0) / recorder_audio.duration_seconds()
    );
    println!("total wall time {:.1} s", start.elapsed().as_secs_f64());
}

fn argmax(scores: impl Iterator<Item = f32>) -> usize {
    scores
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(i, _)| i)
}
