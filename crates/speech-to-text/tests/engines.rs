//! Engine tests on the committed espeak-ng fixtures: pocketsphinx directly, and the engine
//! configuration. The HTTP engine is tested against real servers in the `stt-server` crate.

#![cfg(feature = "pocketsphinx")]

use std::sync::{Arc, OnceLock};

use speech::audio::Audio;
use speech_to_text::{
    Language, LanguageChoice, PocketsphinxConfig, PocketsphinxEngine, SpeechToText, SttConfig,
    SttError, build_engine,
};

use test_support::espeak::{assert_words, audio as fixture};

/// One engine for the whole binary: loading the model takes a while.
fn pocketsphinx() -> Arc<PocketsphinxEngine> {
    static ENGINE: OnceLock<Arc<PocketsphinxEngine>> = OnceLock::new();
    ENGINE
        .get_or_init(|| Arc::new(PocketsphinxEngine::new(&PocketsphinxConfig::default()).unwrap()))
        .clone()
}

// ---- pocketsphinx ----

#[test]
fn pocketsphinx_hears_key_words() {
    let engine = pocketsphinx();
    let cases = [
        ("en-05.wav", &["brothers", "sisters"][..]),
        ("en-07.wav", &["robot", "people"][..]),
        ("en-02.wav", &["weather"][..]),
    ];
    for (file, words) in cases {
        let t = engine.transcribe(&fixture(file), Language::En).unwrap();
        assert_words(&t.text, words);
        assert_eq!(t.text, speech_to_text::normalise(&t.text), "not normalised");
    }
}

#[test]
fn pocketsphinx_transcribes_any_sample_rate() {
    // The same sentence at 22.05 kHz (as recorded) and at the recorder's 44.1 kHz.
    let engine = pocketsphinx();
    let audio = fixture("en-05.wav");
    let up = speech::audio::resample(&audio, 44_100);
    let t = engine.transcribe(&up, Language::En).unwrap();
    assert_words(&t.text, &["brothers", "sisters"]);
}

#[test]
fn pocketsphinx_refuses_italian_naming_the_missing_model() {
    let err = pocketsphinx()
        .transcribe(&fixture("it-01.wav"), Language::It)
        .unwrap_err();
    match &err {
        SttError::ModelMissing { language, .. } => assert_eq!(*language, Language::It),
        other => panic!("expected ModelMissing, got {other:?}"),
    }
    let message = err.to_string();
    assert!(
        message.contains("it-IT") && message.contains("Italian"),
        "{message}"
    );
}

#[test]
fn an_english_only_engine_answers_english_under_auto() {
    // Without an Italian model, `auto` with an Italian fallback must not refuse every turn.
    let engine = pocketsphinx();
    assert_eq!(engine.languages(), vec![Language::En]);
    let t = engine
        .transcribe_in(
            &fixture("en-05.wav"),
            LanguageChoice::Detect {
                fallback: Language::It,
            },
        )
        .unwrap();
    assert_eq!(t.language, Language::En);
    assert_words(&t.text, &["brothers", "sisters"]);
}

#[test]
fn pocketsphinx_refuses_bad_audio() {
    let engine = pocketsphinx();
    for audio in [
        Audio::new(vec![], 16_000),
        Audio::new(vec![0.1; 1000], 0),
        Audio::new(vec![0.0, f32::NAN], 16_000),
    ] {
        let err = engine.transcribe(&audio, Language::En).unwrap_err();
        assert!(matches!(err, SttError::InvalidAudio(_)), "{err:?}");
    }
}

#[test]
fn pocketsphinx_parallel_calls_agree() {
    let engine = pocketsphinx();
    let audio = Arc::new(fixture("en-07.wav"));
    let expected = engine.transcribe(&audio, Language::En).unwrap();
    let handles: Vec<_> = (0..3)
        .map(|_| {
            let (engine, audio) = (engine.clone(), audio.clone());
            std::thread::spawn(move || engine.transcribe(&audio, Language::En).unwrap())
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), expected);
    }
}

#[test]
fn pocketsphinx_reports_missing_model_files() {
    let config = PocketsphinxConfig {
        en_lm: "/nonexistent/en-us.lm.bin".into(),
        ..PocketsphinxConfig::default()
    };
    match PocketsphinxEngine::new(&config) {
        Err(SttError::ModelFile { path, .. }) => assert_eq!(path, "/nonexistent/en-us.lm.bin"),
        Err(other) => panic!("expected ModelFile, got {other:?}"),
        Ok(_) => panic!("built an engine without a language model"),
    }
    let partial = PocketsphinxConfig {
        it_hmm: Some("/tmp".into()),
        ..PocketsphinxConfig::default()
    };
    assert!(matches!(
        PocketsphinxEngine::new(&partial),
        Err(SttError::Config(_))
    ));
}

#[test]
fn build_engine_follows_the_configuration() {
    let default = if cfg!(feature = "whisper") {
        "whisper"
    } else {
        "pocketsphinx"
    };
    assert_eq!(build_engine(&SttConfig::default()).unwrap().name(), default);
    let pocketsphinx = SttConfig {
        engine: speech_to_text::EngineKind::Pocketsphinx,
        ..SttConfig::default()
    };
    assert_eq!(build_engine(&pocketsphinx).unwrap().name(), "pocketsphinx");
    let mut config = SttConfig {
        engine: speech_to_text::EngineKind::Http,
        ..SttConfig::default()
    };
    assert_eq!(build_engine(&config).unwrap().name(), "http");
    config.http.base_url = "nonsense".into();
    assert!(matches!(build_engine(&config), Err(SttError::Config(_))));
}

#[tokio::test]
async fn http_engine_can_be_built_and_dropped_in_async_code() {
    // Services build engines in their async main; the engine's runtime must not panic there.
    let engine = build_engine(&SttConfig {
        engine: speech_to_text::EngineKind::Http,
        ..SttConfig::default()
    })
    .unwrap();
    drop(engine);
}
