//! The voice services as deployed, with the real models: the Registration service (encoder
//! weights from `scripts/setup/voice-encoder.sh`) and the Audio Recorder (offline Whisper from
//! `scripts/setup/whisper.sh` by default), each on a free loopback port.

use std::path::Path;
use std::sync::Arc;

use serde_json::json;
use speech::audio::{Audio, write_wav_16bit};

use crate::http::{post_json, post_wav};
use crate::service::Service;

/// The Registration service storing its profiles in `dir`.
pub async fn registration(dir: &Path) -> Service {
    let config = registration::RegistrationConfig::new(dir);
    let state = registration::AppState::new(config).unwrap_or_else(|e| {
        panic!(
            "{e}\n(the voice encoder weights models/voice-encoder/pretrained.pt are made by \
             scripts/setup/voice-encoder.sh)"
        )
    });
    Service::start(|listener, shutdown| registration::run(listener, state, shutdown)).await
}

/// The Audio Recorder with the default speech-to-text engine, identifying speakers at
/// `registration_url`.
pub async fn recorder(registration_url: &str) -> Service {
    recorder_with(registration_url, &speech_to_text::SttConfig::default()).await
}

/// The Audio Recorder with the speech-to-text engine `stt` configures.
pub async fn recorder_with(registration_url: &str, stt: &speech_to_text::SttConfig) -> Service {
    let engine = speech_to_text::build_engine(stt).unwrap_or_else(|e| {
        panic!(
            "{e} (the models are installed by scripts/setup/whisper.sh and \
             scripts/setup/speech-to-text.sh)"
        )
    });
    let config = audio_recorder::RecorderConfig {
        registration_url: registration_url.to_owned(),
        ..audio_recorder::RecorderConfig::default()
    };
    let state = audio_recorder::AppState::new(config, Arc::from(engine))
        .unwrap_or_else(|e| panic!("the audio recorder does not start: {e}"));
    Service::start(|listener, shutdown| audio_recorder::run(listener, state, shutdown)).await
}

/// `samples` at `rate` as a 16-bit WAV file.
pub fn wav(samples: &[f32], rate: u32) -> Vec<u8> {
    write_wav_16bit(&Audio::new(samples.to_vec(), rate))
}

/// Creates the profile `speaker` at the Registration service `base` and enrols it with FSDD
/// indices 5-12 of that speaker (about 30 s of digits, sent at 16 kHz); returns its id.
pub async fn enroll(http: &reqwest::Client, base: &str, speaker: &str) -> String {
    let (status, created) = post_json(
        http,
        &format!("{base}/profiles"),
        json!({"name": speaker, "gender": "m"}),
    )
    .await;
    assert_eq!(status, 201, "{created}");
    let id = created["profile_id"]
        .as_str()
        .unwrap_or_else(|| panic!("no profile_id: {created}"))
        .to_owned();
    let speech = crate::fsdd::digits(speaker, 5..13, 16_000);
    let (status, e) = post_wav(
        http,
        &format!("{base}/profiles/{id}/enrollment"),
        wav(&speech, 16_000),
    )
    .await;
    assert_eq!(status, 200, "{e}");
    assert_eq!(e["enough"], true, "{speaker}: {e}");
    id
}
