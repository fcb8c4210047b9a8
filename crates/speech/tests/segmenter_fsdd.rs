//! The segmenter on real speech: FSDD recordings (8 kHz, resampled to the recorder's 44.1 kHz)
//! placed in a noisy turn at known times must come out as the right segments at the right times.

use speech::segmenter::{Event, SegmenterConfig, segment_all, segments};

const RATE: u32 = 44_100;
const CHUNK: f64 = 1024.0 / 44_100.0;

fn fsdd(name: &str) -> Vec<f32> {
    test_support::fsdd::samples(name, RATE)
}

/// Low background noise (RMS 0.4 on the recorder's scale), deterministic.
fn noise(seconds: f64, seed: u64) -> Vec<f32> {
    let mut x = seed;
    (0..(seconds * f64::from(RATE)) as usize)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * 0.0004 * 3f32.sqrt()
        })
        .collect()
}

/// Where a recording's speech is, independently of the segmenter: first and last 10 ms frame whose
/// RMS on the recorder's scale reaches 1.2 (three times the noise bed's 0.4: what the adaptive
/// threshold settles at over this bed). FSDD files keep some quiet lead-in and tail around the speech.
fn speech_span(speech: &[f32]) -> (f64, f64) {
    let frame = RATE as usize / 100;
    let loud: Vec<usize> = speech
        .chunks(frame)
        .enumerate()
        .filter(|(_, c)| {
            1000.0 * (c.iter().map(|s| s * s).sum::<f32>() / c.len() as f32).sqrt() >= 1.2
        })
        .map(|(i, _)| i)
        .collect();
    let first = loud.first().copied().unwrap_or(0);
    let last = loud.last().copied().unwrap_or(0);
    (
        (first * frame) as f64 / f64::from(RATE),
        (((last + 1) * frame).min(speech.len())) as f64 / f64::from(RATE),
    )
}

/// A turn: gap, speech, gap, speech... Returns the signal and each speech part's (start, end) in s.
fn turn(parts: &[(f64, &[&str])], tail: f64) -> (Vec<f32>, Vec<(f64, f64)>) {
    let mut signal = Vec::new();
    let mut spans = Vec::new();
    for (i, (gap, names)) in parts.iter().enumerate() {
        signal.extend(noise(*gap, i as u64 + 1));
        let mut span: Option<(f64, f64)> = None;
        for n in *names {
            let speech = fsdd(n);
            let at = signal.len() as f64 / f64::from(RATE);
            let (a, b) = speech_span(&speech);
            span = Some((span.map_or(at + a, |s| s.0), at + b));
            let bed = noise(
                speech.len() as f64 / f64::from(RATE) + 0.001,
                100 + i as u64,
            );
            signal.extend(speech.iter().zip(bed).map(|(s, b)| s + b));
        }
        spans.extend(span);
    }
    signal.extend(noise(tail, 99));
    (signal, spans)
}

fn near(got: f64, expected: f64, what: &str) {
    assert!(
        (got - expected).abs() <= CHUNK + 1e-9,
        "{what}: {got:.4} s, expected {expected:.4} s ± 1 chunk"
    );
}

#[test]
fn a_multi_speaker_turn_is_cut_into_its_segments() {
    // george; a quiet theo; jackson and nicolas back to back (one segment: no 0.5 s pause).
    let parts: [(f64, &[&str]); 3] = [
        (0.8, &["0_george_5"]),
        (1.0, &["7_theo_12"]),
        (0.9, &["5_jackson_9", "2_nicolas_10"]),
    ];
    let (signal, spans) = turn(&parts, 2.5);
    let events = segment_all(&signal, RATE, SegmenterConfig::default());
    let segs = segments(&events);
    let found: Vec<(f64, f64)> = segs
        .iter()
        .map(|s| (s.speech_start, s.speech_end))
        .collect();
    println!("placed {spans:.3?}\nfound  {found:.3?}");
    assert_eq!(segs.len(), 3, "{found:?}");
    for (i, (seg, (start, end))) in segs.iter().zip(&spans).enumerate() {
        near(seg.speech_start, *start, &format!("segment {i} start"));
        near(seg.speech_end, *end, &format!("segment {i} end"));
        assert!(seg.start < seg.speech_start && seg.end > seg.speech_end);
    }
    let turn_end = events.iter().find_map(|e| {
        if let Event::TurnEnded { at, .. } = e {
            Some(*at)
        } else {
            None
        }
    });
    // The last loud chunk ends up to a chunk after the speech, and 2 s of silence are 87 whole
    // chunks (2.02 s): up to two chunks late.
    let turn_end = turn_end.expect("the turn ends");
    assert!(
        turn_end >= spans[2].1 + 2.0 - CHUNK && turn_end <= spans[2].1 + 2.0 + 2.0 * CHUNK + 1e-9,
        "turn end {turn_end:.4} s, speech end {:.4} s",
        spans[2].1
    );

    // The original fixed threshold of 40 does not hear theo.
    let original = segment_all(&signal, RATE, SegmenterConfig::original());
    let heard: Vec<f64> = segments(&original).iter().map(|s| s.speech_start).collect();
    assert!(
        heard.iter().all(|&t| (t - spans[1].0).abs() > 0.3),
        "fixed threshold found theo: {heard:?}"
    );
}

#[test]
fn every_fsdd_speaker_is_found_in_padded_silence() {
    for name in [
        "3_george_20",
        "3_jackson_20",
        "3_nicolas_20",
        "3_theo_20",
        "8_theo_33",
    ] {
        let speech = fsdd(name);
        let mut signal = noise(1.0, 7);
        let (a, b) = speech_span(&speech);
        let (start, end) = (1.0 + a, 1.0 + b);
        signal.extend(&speech);
        signal.extend(noise(3.0, 8));
        let events = segment_all(&signal, RATE, SegmenterConfig::default());
        let segs = segments(&events);
        assert_eq!(segs.len(), 1, "{name}");
        near(segs[0].speech_start, start, name);
        near(segs[0].speech_end, end, name);
    }
    // Noise alone is no speech.
    assert!(
        segments(&segment_all(
            &noise(5.0, 9),
            RATE,
            SegmenterConfig::default()
        ))
        .is_empty()
    );
}
