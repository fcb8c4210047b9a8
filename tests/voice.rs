//! The `cair mic` bridge end to end over real sockets: the 2023 robot client's registration
//! (port 9091) and recorder (port 9090) exchanges, spoken by a test TCP client, through the bridge
//! (audio from a WAV file: espeak-ng speech for the name, gender and age, FSDD speech for the
//! enrollment and the turn), the Audio Recorder (offline pocketsphinx,
//! `scripts/setup/speech-to-text.sh`) and the Registration service (real encoder weights,
//! `scripts/setup/voice-encoder.sh`; espeak-ng from `scripts/setup/voice-services.sh`).
//!
//! The services' own end-to-end tests (a three-speaker turn by `POST /turn` and `GET /stream`,
//! bad audio, restart and deletion) are in `crates/audio-recorder/tests/services.rs`; the
//! Registration API, erasure and crash tests in `crates/registration/tests/`.

use std::net::SocketAddr;
use std::sync::Arc;

use speech::audio::{load_wav, resample};
use test_support::http::get;
use test_support::voice::{enroll, recorder, registration};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

const RATE: u32 = 16_000;

fn fsdd(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    test_support::fsdd::recording(digit, speaker, index, RATE)
}

fn noise(seconds: f64, seed: u64) -> Vec<f32> {
    test_support::signal::noise(seconds, seed, RATE)
}

/// Speech said by espeak-ng, at [`RATE`].
fn espeak(text: &str) -> Vec<f32> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("say.wav");
    let status = std::process::Command::new("espeak-ng")
        .args(["-v", "en-us", "-w"])
        .arg(&out)
        .arg(text)
        .status()
        .unwrap_or_else(|e| {
            panic!("espeak-ng: {e} (install it with scripts/setup/voice-services.sh)")
        });
    assert!(status.success(), "espeak-ng failed");
    resample(&load_wav(&std::fs::read(&out).unwrap()).unwrap(), RATE).samples
}

fn wav(samples: &[f32]) -> Vec<u8> {
    test_support::voice::wav(samples, RATE)
}

async fn exchange(stream: &mut TcpStream, command: &str) -> String {
    stream.write_all(command.as_bytes()).await.unwrap();
    let mut buf = vec![0u8; 4096];
    let n = tokio::time::timeout(std::time::Duration::from_secs(120), stream.read(&mut buf))
        .await
        .unwrap_or_else(|_| panic!("no answer to {command}"))
        .unwrap();
    assert!(n > 0, "connection closed after {command}");
    String::from_utf8(buf[..n].to_vec()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bridge_speaks_the_2023_clients_protocols() {
    let dir = tempfile::tempdir().unwrap();
    let reg = registration(dir.path()).await;
    let rec = recorder(&reg.url).await;
    let http = reqwest::Client::new();
    // Another enrolled speaker, so identification has a choice.
    let theo = enroll(&http, &reg.url, "theo").await;

    // What the microphone hears, in order: name, gender, age, ~30 s of enrollment speech, then
    // a conversation turn of the new speaker.
    let mut audio = noise(0.5, 1);
    for (k, answer) in ["john", "male", "thirty four"].iter().enumerate() {
        audio.extend(espeak(answer));
        audio.extend(noise(2.5, 2 + k as u64));
    }
    let enrollment = test_support::fsdd::digits("george", 5..13, RATE);
    let enrollment_seconds = enrollment.len() as f64 / f64::from(RATE) + 1.5;
    audio.extend(enrollment);
    audio.extend(noise(4.0, 8));
    let test_turn: Vec<f32> = (0..5)
        .flat_map(|j| fsdd((j * 7) % 10, "george", j))
        .collect();
    audio.extend(test_turn);
    audio.extend(noise(2.5, 9));
    let wav_path = dir.path().join("microphone.wav");
    std::fs::write(&wav_path, wav(&audio)).unwrap();

    let config = cair::mic::MicConfig {
        audio_recorder_url: rec.url.clone(),
        registration_url: reg.url.clone(),
        enrollment_seconds,
        ..cair::mic::MicConfig::default()
    };
    let source = cair::mic::AudioSource::from_path(&wav_path).unwrap();
    let bridge = Arc::new(cair::mic::Bridge::new(config, source).unwrap());
    let recorder_l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let registration_l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let (recorder_addr, registration_addr): (SocketAddr, SocketAddr) = (
        recorder_l.local_addr().unwrap(),
        registration_l.local_addr().unwrap(),
    );
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let bridge_task = tokio::spawn(cair::mic::run(
        bridge,
        recorder_l,
        registration_l,
        async move {
            let _ = stop_rx.await;
        },
    ));

    // The 2023 client's registration_procedure.
    let mut s = TcpStream::connect(registration_addr).await.unwrap();
    let id = exchange(&mut s, "new_profile_id").await;
    assert!(uuid_like(&id), "{id:?}");
    let name = exchange(&mut s, "new_profile_name").await;
    let gender = exchange(&mut s, "new_profile_gender").await;
    let age = exchange(&mut s, "new_profile_age").await;
    let done = exchange(&mut s, "new_profile_enrollment").await;
    eprintln!(
        "registration answers: id {id}, name {name:?}, gender {gender:?}, age {age:?}, {done}"
    );
    assert_eq!(done, "enrollment_completed");
    drop(s);
    let (status, profile) = get(&http, &format!("{}/profiles/{id}", reg.url)).await;
    assert_eq!(status, 200);
    assert_eq!(profile["name"], name.as_str());
    assert_eq!(profile["gender"], cair::mic::gender_from_words(&gender));
    assert_eq!(
        profile["age"].as_u64().map(|a| a as u32),
        cair::mic::age_from_words(&age)
    );
    assert_eq!(profile["enrollment"]["enough"], true, "{profile}");

    // The recorder: the client sends the sentence type, gets the turn XML.
    let mut s = TcpStream::connect(recorder_addr).await.unwrap();
    let xml = exchange(&mut s, "q").await;
    eprintln!("recorder answer: {xml}");
    let turn = dialogue_state::Turn::from_xml(&xml).unwrap();
    assert_eq!(turn.pieces.len(), 1, "{xml}");
    assert_eq!(
        turn.pieces[0].profile_id, id,
        "the new speaker, not theo ({theo}) or generic: {xml}"
    );
    assert!(turn.pieces[0].seconds().unwrap() > 1.0);
    // The audio is used up: the bridge closes the connection instead of answering.
    s.write_all(b"q").await.unwrap();
    let mut buf = [0u8; 64];
    let n = tokio::time::timeout(std::time::Duration::from_secs(60), s.read(&mut buf))
        .await
        .unwrap()
        .unwrap_or(0);
    assert_eq!(n, 0);
    let _ = stop_tx.send(());
    bridge_task.await.unwrap().unwrap();
    rec.stop().await;
    reg.stop().await;
}

fn uuid_like(s: &str) -> bool {
    s.len() == 36 && s.chars().filter(|c| *c == '-').count() == 4
}
