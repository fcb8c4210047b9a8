//! Proves the encoder port against resemblyzer 0.1.4 itself: `resemblyzer_embeddings.json` of
//! `test_support::reference` (override with `CAIR_RESEMBLYZER_REFERENCE`) holds, for 9 FSDD utterances, resemblyzer's
//! preprocessed waveform and its embedding (and, for the first, mel frames and partial embeddings).
//! Needs the weights: run `scripts/setup/voice-encoder.sh` first.
//!
//! Run with `cargo test -p speech --test resemblyzer_reference -- --nocapture` to see the figures.

use base64::Engine;
use serde_json::Value;
use speech::encoder::preprocess::{TARGET_DBFS, normalize_volume};
use speech::encoder::{HOP, N_MELS, VoiceEncoder, cosine, preprocess_wav};

fn reference() -> Value {
    test_support::reference::json("resemblyzer_embeddings.json", "CAIR_RESEMBLYZER_REFERENCE").1
}

fn encoder() -> VoiceEncoder {
    VoiceEncoder::load(None).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights are installed by scripts/setup/voice-encoder.sh)")
    })
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect()
}

fn decode_f32le(b64: &str) -> Vec<f32> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(b64)
        .expect("base64");
    assert_eq!(bytes.len() % 4, 0);
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn fsdd(name: &str) -> Vec<f32> {
    test_support::fsdd::audio(name).samples
}

#[test]
fn embeddings_match_resemblyzer() {
    let reference = reference();
    let enc = encoder();
    let cases = reference["cases"].as_array().expect("cases");
    assert!(!cases.is_empty());
    let mut worst = 1.0f32;
    for (i, case) in cases.iter().enumerate() {
        let wav = decode_f32le(
            case["preprocessed_16k_f32le_b64"]
                .as_str()
                .expect("waveform"),
        );
        assert_eq!(
            wav.len() as u64,
            case["preprocessed_samples"].as_u64().expect("count")
        );
        let ours = enc.embed_utterance(&wav);
        let theirs = floats(&case["embedding_of_preprocessed"]);
        let cos = cosine(&ours.embedding, &theirs);
        println!(
            "case {i} ({}): {} samples, {} partials, cosine {cos:.6}",
            case["speaker"],
            wav.len(),
            ours.partials.len()
        );
        worst = worst.min(cos);
        assert!(cos >= 0.999, "case {i}: cosine {cos}");

        if let Some(slices) = case["partial_slices"].as_array() {
            let expected: Vec<(u64, u64)> = slices
                .iter()
                .map(|s| (s[0].as_u64().expect("start"), s[1].as_u64().expect("end")))
                .collect();
            let got: Vec<(u64, u64)> = ours
                .slices
                .iter()
                .map(|r| ((r.start * HOP) as u64, (r.end * HOP) as u64))
                .collect();
            assert_eq!(got, expected, "partial slices");
            for (p, (a, b)) in ours
                .partials
                .iter()
                .zip(case["partial_embeddings"].as_array().expect("partials"))
                .enumerate()
            {
                let c = cosine(a, &floats(b));
                println!("  partial {p}: cosine {c:.6}");
                assert!(c >= 0.999, "partial {p}: cosine {c}");
            }
        }
        if let Some(frames) = case["mel_frames_first_5"].as_array() {
            let mel = enc.mel_spectrogram(&wav);
            let shape = &case["mel_shape"];
            assert_eq!(
                (mel.len() / N_MELS) as u64,
                shape[0].as_u64().expect("rows")
            );
            assert_eq!(N_MELS as u64, shape[1].as_u64().expect("cols"));
            let mut worst_rel = 0f64;
            for (t, frame) in frames.iter().enumerate() {
                let theirs = floats(frame);
                let ours = &mel[t * N_MELS..(t + 1) * N_MELS];
                let scale = theirs.iter().fold(0f32, |m, v| m.max(v.abs())) as f64;
                for (a, b) in ours.iter().zip(&theirs) {
                    worst_rel = worst_rel.max(f64::from((a - b).abs()) / scale);
                }
            }
            println!("  mel frames 0-4: worst error {worst_rel:.2e} of the frame's peak");
            assert!(worst_rel < 1e-3, "mel frames differ by {worst_rel}");
        }
    }
    println!("worst cosine over {} cases: {worst:.6}", cases.len());
}

/// Pearson correlation of the common prefix.
fn correlation(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let ma = a.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
    let mb = b.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (f64::from(x) - ma, f64::from(y) - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn our_preprocessing_is_close_to_resemblyzers() {
    let reference = reference();
    let enc = encoder();
    let mut worst_emb = 1.0f32;
    for (i, case) in reference["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .enumerate()
    {
        let raw: Vec<f32> = case["files"]
            .as_array()
            .expect("files")
            .iter()
            .flat_map(|f| fsdd(f.as_str().expect("name")))
            .collect();
        // resemblyzer only raises a recording's volume (to -30 dBFS over the whole file); we bring the
        // kept speech to -30 dBFS both ways, so that the microphone gain does not change the
        // embedding. Compare at that same level: what differs then is the silence trimming.
        let theirs = normalize_volume(
            decode_f32le(
                case["preprocessed_16k_f32le_b64"]
                    .as_str()
                    .expect("waveform"),
            ),
            TARGET_DBFS,
        );
        let ours = preprocess_wav(&speech::audio::Audio::new(raw.clone(), 8000));
        let corr = correlation(&ours, &theirs);
        // (resemblyzer's stored embedding is of its own level; the encoder is level-sensitive, e.g.
        // cosine 0.95 between george at -23 and at -30 dBFS, so embed its waveform at our level.)
        let cos = cosine(
            &enc.embed_utterance(&ours).embedding,
            &enc.embed_utterance(&theirs).embedding,
        );
        println!(
            "case {i}: raw {} samples at 8 kHz -> ours {} / resemblyzer {} at 16 kHz ({:+}), correlation {corr:.4}, embedding cosine {cos:.4}",
            raw.len(),
            ours.len(),
            theirs.len(),
            ours.len() as i64 - theirs.len() as i64
        );
        worst_emb = worst_emb.min(cos);
        // Same resampling and gain: where no window was trimmed differently, the waveforms coincide.
        if ours.len() == theirs.len() {
            assert!(corr > 0.99, "case {i}: correlation {corr}");
        }
        let rel = (ours.len() as f64 - theirs.len() as f64).abs() / theirs.len() as f64;
        assert!(
            rel < 0.15,
            "case {i}: length differs by {:.1} %",
            rel * 100.0
        );
        assert!(
            cos > 0.97,
            "case {i}: embedding of our preprocessing has cosine {cos}"
        );
    }
    println!("worst embedding cosine with our preprocessing: {worst_emb:.4}");
}
