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
use std::path::Path;
use std::sync::Arc;

use serde_json::{Value, json};
use speech::audio::{Audio, load_wav, resample, write_wav_16bit};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

const RATE: u32 = 16_000;

fn fsdd(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    let path = format!(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/fsdd/recordings/{}_{}_{}.wav"
        ),
        digit, speaker, index
    );
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {path}: {e}"));
    resample(&load_wav(&bytes).unwrap(), RATE).samples
}

/// The ten digits of each index, concatenated.
fn digits(speaker: &str, indices: std::ops::Range<usize>) -> Vec<f32> {
    indices
        .flat_map(|i| (0..10).map(move |d| (d, i)))
        .flat_map(|(d, i)| fsdd(d, speaker, i))
        .collect()
}

/// Deterministic low background noise (RMS about 0.4 on the recorder's 0-1000 scale).
fn noise(seconds: f64, seed: u64) -> Vec<f32> {
    let mut x = seed.wrapping_mul(2654435761).wrapping_add(1);
    (0..(seconds * f64::from(RATE)) as usize)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * 0.0007
        })
        .collect()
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
    write_wav_16bit(&Audio::new(samples.to_vec(), RATE))
}

struct Service {
    url: String,
    stop: Option<oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<std::io::Result<()>>,
}

impl Service {
    async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        self.task.await.unwrap().unwrap();
    }
}

async fn listener() -> (TcpListener, String) {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", l.local_addr().unwrap());
    (l, url)
}

async fn registration(dir: &Path) -> Service {
    let state = registration::AppState::new(registration::RegistrationConfig::new(dir)).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights models/voice-encoder/pretrained.pt are made by scripts/setup/voice-encoder.sh)")
    });
    let (l, url) = listener().await;
    let (tx, rx) = oneshot::channel::<()>();
    let task = tokio::spawn(registration::run(l, state, async move {
        let _ = rx.await;
    }));
    Service {
        url,
        stop: Some(tx),
        task,
    }
}

async fn recorder(registration_url: &str) -> Service {
    let engine = speech_to_text::build_engine(&speech_to_text::SttConfig::default())
        .unwrap_or_else(|e| {
            panic!("{e} (install pocketsphinx with scripts/setup/speech-to-text.sh)")
        });
    let config = audio_recorder::RecorderConfig {
        registration_url: registration_url.to_owned(),
        ..audio_recorder::RecorderConfig::default()
    };
    let state = audio_recorder::AppState::new(config, Arc::from(engine)).unwrap();
    let (l, url) = listener().await;
    let (tx, rx) = oneshot::channel::<()>();
    let task = tokio::spawn(audio_recorder::run(l, state, async move {
        let _ = rx.await;
    }));
    Service {
        url,
        stop: Some(tx),
        task,
    }
}

async fn post_json(http: &reqwest::Client, url: &str, body: Value) -> (u16, Value) {
    let r = http.post(url).json(&body).send().await.unwrap();
    (r.status().as_u16(), r.json().await.unwrap())
}

async fn post_wav(http: &reqwest::Client, url: &str, bytes: Vec<u8>) -> (u16, Value) {
    let r = http
        .post(url)
        .header("content-type", "audio/wav")
        .body(bytes)
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let text = r.text().await.unwrap();
    (
        status,
        serde_json::from_str(&text)
            .unwrap_or_else(|_| panic!("{url}: not JSON ({status}): {text}")),
    )
}

async fn get(http: &reqwest::Client, url: &str) -> (u16, Value) {
    let r = http.get(url).send().await.unwrap();
    (r.status().as_u16(), r.json().await.unwrap())
}

/// Creates and enrolls a speaker from FSDD indices 5-12 (about 30 s of digits).
async fn enroll(http: &reqwest::Client, base: &str, speaker: &str) -> String {
    let (status, created) = post_json(
        http,
        &format!("{base}/profiles"),
        json!({"name": speaker, "gender": "m"}),
    )
    .await;
    assert_eq!(status, 201, "{created}");
    let id = created["profile_id"].as_str().unwrap().to_owned();
    let (status, e) = post_wav(
        http,
        &format!("{base}/profiles/{id}/enrollment"),
        wav(&digits(speaker, 5..13)),
    )
    .await;
    assert_eq!(status, 200, "{e}");
    assert_eq!(e["enough"], true, "{speaker}: {e}");
    id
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
    let enrollment = digits("george", 5..13);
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
