//! Speaker identification on a small FSDD subset, with the real encoder weights (run
//! `scripts/setup/voice-encoder.sh` first): accumulating enrollment, profile storage, closed-set
//! ranking, open-set rejection of a speaker who never enrolled, and single-word clips.

use speech::audio::Audio;
use speech::encoder::VoiceEncoder;
use speech::identify::{IdentifierConfig, SpeakerIdentifier, SpeakerProfile};
use test_support::fsdd;

fn recording(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    fsdd::recording(digit, speaker, index, fsdd::SAMPLE_RATE)
}

fn audio(parts: impl IntoIterator<Item = Vec<f32>>) -> Audio {
    Audio::new(parts.into_iter().flatten().collect(), 8000)
}

fn identifier() -> SpeakerIdentifier {
    let encoder = VoiceEncoder::load(None).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights are installed by scripts/setup/voice-encoder.sh)")
    });
    SpeakerIdentifier::new(encoder, IdentifierConfig::default())
}

/// Enrolls in two halves (digits 0-9 of indices 5-7, then 8-10; ~10 s each), to exercise accumulation.
fn enroll(id: &SpeakerIdentifier, speaker: &str) -> SpeakerProfile {
    let mut profile = SpeakerProfile::default();
    let first = id.enroll(
        &mut profile,
        &audio(
            (5..8)
                .flat_map(|i| (0..10).map(move |d| (d, i)))
                .map(|(d, i)| recording(d, speaker, i)),
        ),
    );
    assert!(
        first.speech_seconds > 4.0 && !first.enough,
        "{speaker}: {first:?}"
    );
    let second = id.enroll(
        &mut profile,
        &audio(
            (8..11)
                .flat_map(|i| (0..10).map(move |d| (d, i)))
                .map(|(d, i)| recording(d, speaker, i)),
        ),
    );
    assert!(
        second.speech_seconds > first.speech_seconds + 4.0,
        "{speaker}: {second:?}"
    );
    assert!((second.remaining_seconds - (20.0 - second.speech_seconds).max(0.0)).abs() < 1e-9);
    profile
}

#[test]
fn enrolled_speakers_are_recognised_and_strangers_are_not() {
    let id = identifier();
    let enrolled = ["george", "jackson", "theo"];
    let profiles: Vec<SpeakerProfile> = enrolled.iter().map(|s| enroll(&id, s)).collect();
    // Profiles survive their byte form (as the Registration service stores them).
    let stored: Vec<SpeakerProfile> = profiles
        .iter()
        .map(|p| SpeakerProfile::from_bytes(&p.to_bytes()).expect("round trip"))
        .collect();
    assert_eq!(stored, profiles);

    // 2 s tests of index 0-4, three per speaker: all ranked first and accepted.
    for speaker in enrolled.iter() {
        for k in 0..3 {
            let test = audio((0..5).map(|j| recording((k * 3 + j) % 10, speaker, j)));
            let result = id.identify(&test, enrolled.iter().copied().zip(&stored));
            assert_eq!(result.ranking.len(), 3);
            assert_eq!(
                result.ranking[0].speaker, *speaker,
                "{speaker} test {k}: {:?}",
                result.ranking
            );
            assert_eq!(
                result.speaker,
                Some(*speaker),
                "{speaker} test {k}: {:?}",
                result.ranking
            );
            assert!(result.ranking.windows(2).all(|w| w[0].score >= w[1].score));
        }
    }

    // nicolas never enrolled: most of his utterances must come out as "unknown".
    let unknown = (0..4)
        .filter(|&k| {
            let test = audio((0..5).map(|j| recording((k * 3 + j) % 10, "nicolas", j)));
            id.identify(&test, enrolled.iter().copied().zip(&stored))
                .speaker
                .is_none()
        })
        .count();
    assert!(
        unknown >= 3,
        "only {unknown} of 4 stranger utterances rejected"
    );

    // Single words (~0.4 s) through the short-clip path.
    let mut correct = 0;
    let mut total = 0;
    for speaker in enrolled {
        for d in 0..10 {
            let result = id.identify(
                &audio([recording(d, speaker, d % 5)]),
                enrolled.iter().copied().zip(&stored),
            );
            total += 1;
            if result.ranking[0].speaker == speaker {
                correct += 1;
            }
        }
    }
    assert!(
        correct * 10 >= total * 8,
        "single words: {correct} of {total}"
    );

    // Silence has nothing to identify.
    let silence = id.identify(
        &Audio::new(vec![0.0; 16_000], 16_000),
        enrolled.iter().copied().zip(&stored),
    );
    assert_eq!(silence.speaker, None);
}
