//! The Whisper engine with the real weights (`scripts/setup/whisper.sh`), on the committed espeak-ng
//! fixtures (Italian and English) and on real recordings (the repository's FSDD subset).

#![cfg(feature = "whisper")]

use std::sync::{Arc, OnceLock};

use speech::audio::Audio;
use speech_to_text::{
    EncoderWindow, Language, LanguageChoice, SpeechToText, SttError, WhisperCompute, WhisperConfig,
    WhisperEngine, normalise, word_error_rate,
};

use test_support::espeak::audio as fixture;

/// One engine for the whole binary: loading the model takes a while.
fn whisper() -> Arc<WhisperEngine> {
    static ENGINE: OnceLock<Arc<WhisperEngine>> = OnceLock::new();
    ENGINE
        .get_or_init(|| {
            Arc::new(
                WhisperEngine::new(&WhisperConfig::default()).unwrap_or_else(|e| {
                    panic!("{e} (the weights are installed by scripts/setup/whisper.sh)")
                }),
            )
        })
        .clone()
}

/// `(file, language, reference)` of every fixture.
fn sentences() -> Vec<(String, Language, String)> {
    test_support::espeak::sentences()
        .into_iter()
        .map(|s| {
            let language = s.language.parse().unwrap();
            (s.file, language, normalise(&s.text))
        })
        .collect()
}

/// Corpus WER of `engine` on the fixtures in `language`.
fn fixture_wer(engine: &dyn SpeechToText, language: Language) -> f64 {
    let (mut errors, mut words) = (0, 0);
    for (file, lang, reference) in sentences().into_iter().filter(|s| s.1 == language) {
        let heard = engine.transcribe(&fixture(&file), lang).unwrap();
        let wer = word_error_rate(&reference, &heard.text);
        eprintln!("{file}: {:?} (ref {reference:?})", heard.text);
        errors += wer.edits;
        words += wer.reference_words;
    }
    errors as f64 / words as f64
}

#[test]
fn whisper_transcribes_italian() {
    let wer = fixture_wer(whisper().as_ref(), Language::It);
    // pocketsphinx cannot transcribe Italian at all.
    // espeak-ng's Italian voice is hard even for faster-whisper (about 30 % WER on these five).
    assert!(wer <= 0.45, "Italian WER {wer:.3}");
}

#[test]
fn whisper_detects_italian_and_english() {
    let engine = whisper();
    let mut wrong = Vec::new();
    for (file, language, _) in sentences() {
        // The fallback is the other language, so only a real detection passes.
        let fallback = language.other();
        let heard = engine
            .transcribe_in(&fixture(&file), LanguageChoice::Detect { fallback })
            .unwrap();
        eprintln!("{file}: detected {:?}: {:?}", heard.language, heard.text);
        if heard.language != language {
            wrong.push(file);
        }
    }
    assert!(wrong.is_empty(), "language detected wrong for {wrong:?}");
}

#[test]
fn whisper_transcribes_english() {
    let wer = fixture_wer(whisper().as_ref(), Language::En);
    assert!(wer <= 0.2, "English WER {wer:.3}");
}

#[test]
fn whisper_hears_real_recorded_digits() {
    // Real recordings (FSDD, four speakers): five digits in a row, as a turn of the study would
    // hold them. Isolated digits are harder ("four" is also "for"); a sequence gives Whisper the
    // context it was trained with.
    const DIGITS: [&str; 10] = [
        "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
    ];
    let engine = whisper();
    let (mut errors, mut words) = (0, 0);
    for (k, speaker) in ["george", "jackson", "nicolas", "theo"]
        .into_iter()
        .enumerate()
    {
        let digits: Vec<usize> = (0..5).map(|j| (3 * j + k) % 10).collect();
        let mut samples = Vec::new();
        for (j, &d) in digits.iter().enumerate() {
            samples.extend(test_support::fsdd::recording(d, speaker, j, 16_000));
            samples.extend(std::iter::repeat_n(0.0, 1600));
        }
        let heard = engine
            .transcribe(&Audio::new(samples, 16_000), Language::En)
            .unwrap();
        // Numerals count as the digit's word.
        let spelled: Vec<String> = heard
            .text
            .split(' ')
            .flat_map(|w| {
                if w.chars().all(|c| c.is_ascii_digit()) {
                    w.chars()
                        .map(|c| DIGITS[c as usize - '0' as usize].to_owned())
                        .collect()
                } else {
                    vec![w.to_owned()]
                }
            })
            .collect();
        let reference: Vec<&str> = digits.iter().map(|&d| DIGITS[d]).collect();
        let wer = word_error_rate(&reference.join(" "), &spelled.join(" "));
        eprintln!("{speaker}: heard {:?} for {reference:?}", heard.text);
        errors += wer.edits;
        words += wer.reference_words;
    }
    let wer = errors as f64 / words as f64;
    assert!(wer <= 0.3, "digit WER {wer:.3}");
}

#[test]
fn silence_and_noise_give_no_words() {
    let engine = whisper();
    let silence = Audio::new(vec![0.0; 3 * 16_000], 16_000);
    assert_eq!(engine.transcribe(&silence, Language::It).unwrap().text, "");
    // White noise at about -28 dBFS: the signal module's background noise, 100 times louder.
    let loud: Vec<f32> = test_support::signal::noise(3.0, 7, 16_000)
        .iter()
        .map(|s| s * 100.0)
        .collect();
    let noise = Audio::new(loud, 16_000);
    let heard = engine.transcribe(&noise, Language::En).unwrap();
    assert!(
        heard.text.split(' ').count() <= 3,
        "noise heard as {:?}",
        heard.text
    );
}

#[test]
fn long_audio_is_decoded_window_by_window() {
    // 36 s: a sentence at the start and one after the first 30 s window.
    let engine = whisper();
    let first = fixture("en-07.wav");
    let second = speech::audio::resample(&fixture("en-03.wav"), first.sample_rate);
    let rate = first.sample_rate as usize;
    let mut samples = first.samples.clone();
    samples.resize(31 * rate, 0.0);
    samples.extend_from_slice(&second.samples);
    samples.resize(samples.len() + rate, 0.0);
    let heard = engine
        .transcribe(&Audio::new(samples, first.sample_rate), Language::En)
        .unwrap();
    for word in ["robot", "group", "pizza"] {
        assert!(
            heard.text.split(' ').any(|w| w == word),
            "{word} not in {:?}",
            heard.text
        );
    }
}

#[test]
fn parallel_calls_agree() {
    let engine = whisper();
    let audio = Arc::new(fixture("it-02.wav"));
    let expected = engine.transcribe(&audio, Language::It).unwrap();
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let (engine, audio) = (engine.clone(), audio.clone());
            std::thread::spawn(move || engine.transcribe(&audio, Language::It).unwrap())
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), expected);
    }
}

#[test]
fn bad_audio_and_bad_configuration_are_refused_by_name() {
    let engine = whisper();
    for audio in [
        Audio::new(vec![], 16_000),
        Audio::new(vec![0.0, f32::INFINITY], 16_000),
    ] {
        let err = engine.transcribe(&audio, Language::En).unwrap_err();
        assert!(matches!(err, SttError::InvalidAudio(_)), "{err:?}");
    }
    let missing = WhisperConfig {
        model_dir: "/nonexistent/whisper".into(),
        ..WhisperConfig::default()
    };
    match WhisperEngine::new(&missing) {
        Err(SttError::ModelFile { path, reason }) => {
            assert!(path.starts_with("/nonexistent/whisper"), "{path}");
            assert!(reason.contains("scripts/setup/whisper.sh"), "{reason}");
        }
        other => panic!("expected ModelFile, got {other:?}"),
    }
    let zero_threads = WhisperConfig {
        threads: 0,
        ..WhisperConfig::default()
    };
    assert!(matches!(
        WhisperEngine::new(&zero_threads),
        Err(SttError::Config(_))
    ));
}

#[test]
fn the_full_window_and_float32_hear_the_same_sentence() {
    // Both options must still transcribe; the benchmark compares their WER and speed.
    let audio = fixture("it-05.wav");
    for config in [
        WhisperConfig {
            window: EncoderWindow::Full,
            ..WhisperConfig::default()
        },
        WhisperConfig {
            compute_type: WhisperCompute::Float32,
            ..WhisperConfig::default()
        },
    ] {
        let engine = WhisperEngine::new(&config).unwrap();
        assert_eq!(engine.compute_type(), Some(config.compute_type.name()));
        let heard = engine.transcribe(&audio, Language::It).unwrap();
        let wer = word_error_rate("parliamo di musica e di sport", &heard.text);
        assert!(wer.rate() <= 0.34, "{config:?}: {:?}", heard.text);
    }
}

/// A stop set while a long clip is being transcribed ends the work at the next step, with
/// `Stopped`; one set before the start does no work at all.
#[test]
fn a_stop_ends_the_transcription_between_steps() {
    let engine = whisper();
    let sentence = fixture("en-05.wav");
    // About a minute of speech: several 30 s windows, each encoded then decoded.
    let mut samples = Vec::new();
    while samples.len() < 60 * sentence.sample_rate as usize {
        samples.extend_from_slice(&sentence.samples);
    }
    let long = Audio::new(samples, sentence.sample_rate);
    let stop = std::sync::atomic::AtomicBool::new(true);
    let given = LanguageChoice::Given(Language::En);
    assert!(matches!(
        engine.transcribe_until(&long, given, &stop),
        Err(SttError::Stopped)
    ));
    stop.store(false, std::sync::atomic::Ordering::Relaxed);
    let (result, after_stop) = std::thread::scope(|scope| {
        let worker = scope.spawn(|| engine.transcribe_until(&long, given, &stop));
        std::thread::sleep(std::time::Duration::from_millis(300));
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let stopped_at = std::time::Instant::now();
        let result = worker.join().unwrap();
        (result, stopped_at.elapsed())
    });
    println!(
        "stopped {:.2} s after the stop was set",
        after_stop.as_secs_f64()
    );
    assert!(matches!(result, Err(SttError::Stopped)), "{result:?}");
    // One step at most (a 30 s window's decoding took 1.8 s here), not the whole minute.
    assert!(
        after_stop < std::time::Duration::from_secs(10),
        "{after_stop:?}"
    );
}
