//! `cair mic` end to end over real sockets, spoken by the robot-side replica
//! (`pepper_client::sockets`, the clients' Python logic): the 2024 registration (9091), log
//! lines (9092) and recorder exchange with `ack` (9090), the 2023 exchange, an enrollment
//! without enough speech, and broken clients followed by a good session.
//!
//! The real Registration service (voice encoder weights `models/voice-encoder/pretrained.pt`,
//! `scripts/setup/voice-encoder.sh`) and Audio Recorder (offline Whisper,
//! `scripts/setup/whisper.sh`) run on loopback ports. Audio: FSDD recordings in
//! `tests/fixtures` (CC BY-SA 4.0, see its README) and espeak-ng speech
//! (`scripts/setup/voice-services.sh`).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use mic::{AudioSource, Bridge, ClientProtocol, Listeners, MicConfig};
use pepper_client::sockets::{self, RecorderProtocol, RecorderSocket};
use serde_json::{Value, json};
use speech::audio::{Audio, load_wav, resample, write_wav_16bit};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

const RATE: u32 = 16_000;
const READ_TIMEOUT: Duration = Duration::from_secs(180);

fn fixture(name: &str) -> Vec<f32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    resample(&load_wav(&bytes).unwrap(), RATE).samples
}

/// Deterministic low background noise (RMS about 0.4 on the recorder's 0-1000 scale).
fn noise(seconds: f64, seed: u64) -> Vec<f32> {
    test_support::signal::noise(seconds, seed, RATE)
}

/// Speech said by espeak-ng in `voice`, at [`RATE`].
fn espeak(voice: &str, text: &str) -> Vec<f32> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("say.wav");
    let status = std::process::Command::new("espeak-ng")
        .args(["-v", voice, "-w"])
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

fn encoder_weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/voice-encoder/pretrained.pt")
}

async fn registration(dir: &Path) -> Service {
    let mut config = registration::RegistrationConfig::new(dir);
    if encoder_weights().exists() {
        config.model_path = Some(encoder_weights());
    }
    let state = registration::AppState::new(config).unwrap_or_else(|e| {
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
        .unwrap_or_else(|e| panic!("{e} (install Whisper with scripts/setup/whisper.sh)"));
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

struct Voice {
    registration: Service,
    recorder: Service,
    http: reqwest::Client,
    _dir: tempfile::TempDir,
}

impl Voice {
    /// The bridge's default configuration, calling these services.
    fn mic_config(&self) -> MicConfig {
        MicConfig {
            audio_recorder_url: self.recorder.url.clone(),
            registration_url: self.registration.url.clone(),
            ..MicConfig::default()
        }
    }
}

async fn voice_services() -> Voice {
    let dir = tempfile::tempdir().unwrap();
    let registration = registration(dir.path()).await;
    let recorder = recorder(&registration.url).await;
    Voice {
        registration,
        recorder,
        http: reqwest::Client::new(),
        _dir: dir,
    }
}

impl Voice {
    async fn stop(self) {
        self.recorder.stop().await;
        self.registration.stop().await;
    }

    async fn profile(&self, id: &str) -> Value {
        let r = self
            .http
            .get(format!("{}/profiles/{id}", self.registration.url))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        r.json().await.unwrap()
    }

    /// Creates and enrolls a speaker directly over HTTP (someone registered earlier).
    async fn enroll(&self, name: &str, samples: &[f32]) -> String {
        let r = self
            .http
            .post(format!("{}/profiles", self.registration.url))
            .json(&json!({"name": name, "gender": "m"}))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201);
        let id = r.json::<Value>().await.unwrap()["profile_id"]
            .as_str()
            .unwrap()
            .to_owned();
        let r = self
            .http
            .post(format!(
                "{}/profiles/{id}/enrollment",
                self.registration.url
            ))
            .header("content-type", "audio/wav")
            .body(wav(samples))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{}", r.text().await.unwrap());
        id
    }
}

struct Running {
    recorder: SocketAddr,
    registration: SocketAddr,
    client_log: SocketAddr,
    stop: oneshot::Sender<()>,
    task: tokio::task::JoinHandle<std::io::Result<()>>,
}

impl Running {
    async fn stop(self) {
        let _ = self.stop.send(());
        self.task.await.unwrap().unwrap();
    }
}

async fn start_bridge(config: MicConfig, audio: &[f32], dir: &Path) -> Running {
    let wav_path = dir.join("microphone.wav");
    std::fs::write(&wav_path, wav(audio)).unwrap();
    start_bridge_on(config, AudioSource::from_path(&wav_path).unwrap()).await
}

/// The bridge on free loopback ports, hearing `source`.
async fn start_bridge_on(config: MicConfig, source: AudioSource) -> Running {
    let bridge = Arc::new(Bridge::new(config, source).unwrap());
    let bind = || async { TcpListener::bind("127.0.0.1:0").await.unwrap() };
    let listeners = Listeners {
        recorder: bind().await,
        registration: bind().await,
        client_log: bind().await,
    };
    let (recorder, registration, client_log) = (
        listeners.recorder.local_addr().unwrap(),
        listeners.registration.local_addr().unwrap(),
        listeners.client_log.local_addr().unwrap(),
    );
    let (stop, rx) = oneshot::channel::<()>();
    let task = tokio::spawn(mic::run(bridge, listeners, async move {
        let _ = rx.await;
    }));
    Running {
        recorder,
        registration,
        client_log,
        stop,
        task,
    }
}

/// Runs blocking replica code (the robot's Python logic) off the runtime.
async fn robot<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    tokio::task::spawn_blocking(f).await.unwrap()
}

/// Reads until the bridge closes the connection (or 60 s pass); the bytes it sent.
async fn until_closed(s: &mut TcpStream) -> Vec<u8> {
    let mut all = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match tokio::time::timeout(Duration::from_secs(60), s.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return all,
            Ok(Ok(n)) => all.extend_from_slice(&buf[..n]),
            Err(_) => panic!("the bridge kept a broken connection open"),
        }
    }
}

/// Sends a command the bridge does not know and checks it answers `unknown_command`.
async fn assert_unknown_command_answered(s: &mut TcpStream) {
    s.write_all(b"delete_everything").await.unwrap();
    let mut buf = [0u8; 256];
    let n = tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(&buf[..n], b"unknown_command");
}

fn uuid_like(s: &str) -> bool {
    s.len() == 36 && s.chars().filter(|c| *c == '-').count() == 4
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_2024_client_registers_logs_and_talks() {
    let voice = voice_services().await;
    // Someone registered before, so identification has a choice.
    let nicolas = voice
        .enroll("nicolas", &fixture("nicolas-enrollment.wav"))
        .await;

    // What the microphone hears, in order: name, gender, age, ~40 s of enrollment speech, then
    // two conversation turns of the new speaker.
    let mut audio = noise(0.5, 1);
    for (k, answer) in ["john", "female", "twelve"].iter().enumerate() {
        audio.extend(espeak("en-us", answer));
        audio.extend(noise(2.5, 2 + k as u64));
    }
    let enrollment = fixture("george-enrollment.wav");
    let enrollment_seconds = enrollment.len() as f64 / f64::from(RATE) + 1.5;
    audio.extend(enrollment);
    audio.extend(noise(4.0, 8));
    audio.extend(fixture("george-turn-1.wav"));
    audio.extend(noise(2.5, 9));
    audio.extend(fixture("george-turn-2.wav"));
    audio.extend(noise(2.5, 10));

    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("client-logs");
    let config = MicConfig {
        client_protocol: ClientProtocol::Y2024,
        enrollment_seconds,
        client_log_dir: Some(logs.clone()),
        ..voice.mic_config()
    };
    let bridge = start_bridge(config, &audio, dir.path()).await;

    // The 2024 client's registration_procedure.
    let addr = bridge.registration;
    let answers = robot(move || sockets::register(addr, READ_TIMEOUT))
        .await
        .unwrap();
    eprintln!("registration answers: {answers:?}");
    assert!(uuid_like(&answers.profile_id), "{answers:?}");
    assert!(
        answers.answer_bytes.iter().all(|&n| (1..=256).contains(&n)),
        "{answers:?}"
    );
    assert_eq!(answers.enrollment, "enrollment_completed");
    assert!(
        ["female", "male", "neutral"].contains(&answers.gender.as_str()),
        "{answers:?}"
    );
    assert!(
        answers.age == "nd" || answers.age.parse::<u32>().is_ok(),
        "{answers:?}"
    );
    let id = answers.profile_id.clone();
    let profile = voice.profile(&id).await;
    assert_eq!(profile["name"], answers.name.as_str(), "{profile}");
    // What the client stores from the answer is what the Registration service holds.
    assert_eq!(
        profile["gender"],
        sockets::client_gender(&answers.gender),
        "{profile}"
    );
    if answers.age != "nd" {
        assert_eq!(profile["age"].to_string(), answers.age, "{profile}");
    }
    assert_eq!(profile["enrollment"]["enough"], true, "{profile}");

    // The log service and the recorder, connected in the same `try` as the client does.
    let (recorder_addr, log_addr) = (bridge.recorder, bridge.client_log);
    let turns = robot(move || {
        let mut recorder =
            RecorderSocket::connect(recorder_addr, RecorderProtocol::Y2024, READ_TIMEOUT).unwrap();
        let mut log = sockets::LogSocket::connect(log_addr).unwrap();
        let mut turns = Vec::new();
        for (k, sentence_type) in ["q", "s"].iter().enumerate() {
            log.send(&format!("d#timestamp:2024-06-09 11:20:3{k}\n"))
                .unwrap();
            turns.push(recorder.turn(sentence_type).unwrap());
            // A line split across two sends, as TCP may deliver it.
            log.send("d#ack_sentence_speaking_time:").unwrap();
            log.send(&format!("{}\n", 1.25 + k as f64)).unwrap();
            log.send_turn_record_tail(k);
        }
        log.send("garbage without a channel\n").unwrap();
        turns
    })
    .await;
    for t in &turns {
        eprintln!("recorder answer: {}", t.xml);
        assert_eq!(t.first_message.as_deref(), Some("user finished talking"));
        assert_eq!(t.turn.pieces.len(), 1, "{}", t.xml);
        assert_eq!(
            t.turn.pieces[0].profile_id, id,
            "the new speaker, not nicolas ({nicolas}) or generic: {}",
            t.xml
        );
        assert!(t.turn.pieces[0].seconds().unwrap() > 1.0);
    }

    // The log connection closed (the replica's socket dropped): one file of two records.
    let mut lines = Vec::new();
    for _ in 0..100 {
        let files = mic::client_log::log_files(&logs).unwrap_or_default();
        if let Some(file) = files.first() {
            lines = std::fs::read_to_string(file)
                .unwrap()
                .lines()
                .map(|l| serde_json::from_str::<Value>(l).unwrap())
                .collect();
            if lines.len() >= 2 {
                assert_eq!(files.len(), 1);
                break;
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!(
        lines[0],
        json!({"channel": "d", "timestamp": "2024-06-09 11:20:30",
            "ack_sentence_speaking_time": 1.25, "first_request_response_time": 0.5,
            "second_request_response_time": 0.75, "complete": true})
    );
    assert_eq!(lines[1]["ack_sentence_speaking_time"], 2.25);
    let summary = mic::client_log::read_dir(&logs).unwrap();
    let figures = summary.figures();
    let ack = figures
        .iter()
        .find(|f| f.key == "ack_sentence_speaking_time")
        .unwrap();
    assert_eq!(ack.count, 2);
    assert!((ack.mean - 1.75).abs() < 1e-9);

    bridge.stop().await;
    voice.stop().await;
}

/// The rest of one turn's record, as the 2024 client logs it after its two requests.
trait TurnRecordTail {
    fn send_turn_record_tail(&mut self, k: usize);
}

impl TurnRecordTail for sockets::LogSocket {
    fn send_turn_record_tail(&mut self, k: usize) {
        self.send(&format!(
            "d#first_request_response_time:{}\nd#second_request_response_time:{}\nd#********************\n",
            0.5 + k as f64,
            0.75 + k as f64
        ))
        .unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn broken_clients_do_not_stop_the_bridge_and_the_2023_client_gets_its_xml() {
    let voice = voice_services().await;
    let mut audio = noise(0.5, 11);
    audio.extend(fixture("george-turn-1.wav"));
    audio.extend(noise(2.5, 12));
    audio.extend(fixture("george-turn-2.wav"));
    audio.extend(noise(2.5, 13));
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("client-logs");
    let config = MicConfig {
        client_protocol: ClientProtocol::Y2023,
        client_log_dir: Some(logs.clone()),
        ..voice.mic_config()
    };
    let bridge = start_bridge(config, &audio, dir.path()).await;

    // Recorder: binary garbage, a huge message, a connection closed at once, one closed while
    // its turn is being recorded. Each is closed by the bridge (or closes itself).
    let mut s = TcpStream::connect(bridge.recorder).await.unwrap();
    s.write_all(&[0xff, 0xfe, 0x00, 0x01, 0x80]).await.unwrap();
    assert!(until_closed(&mut s).await.is_empty());
    let mut s = TcpStream::connect(bridge.recorder).await.unwrap();
    let _ = s.write_all(&vec![b'q'; 100_000]).await;
    assert!(until_closed(&mut s).await.is_empty());
    drop(TcpStream::connect(bridge.recorder).await.unwrap());
    let mut s = TcpStream::connect(bridge.recorder).await.unwrap();
    s.write_all(b"q").await.unwrap();
    tokio::time::sleep(Duration::from_millis(30)).await;
    drop(s);

    // Registration: half a command then gone, binary, an unknown command (answered, bounded).
    let mut s = TcpStream::connect(bridge.registration).await.unwrap();
    s.write_all(b"new_prof").await.unwrap();
    drop(s);
    let mut s = TcpStream::connect(bridge.registration).await.unwrap();
    s.write_all(&[0x00, 0x9f, 0x92, 0x96]).await.unwrap();
    assert!(until_closed(&mut s).await.is_empty());
    let mut s = TcpStream::connect(bridge.registration).await.unwrap();
    assert_unknown_command_answered(&mut s).await;
    drop(s);

    // Client log: binary, an endless line, a disconnect mid-line.
    let mut s = TcpStream::connect(bridge.client_log).await.unwrap();
    s.write_all(&[0xff; 3000]).await.unwrap();
    s.write_all(b"\n").await.unwrap();
    s.write_all(&vec![b'd'; 50_000]).await.unwrap();
    s.write_all(b"\nd#timestamp:x\nd#first_request_response_time:0.")
        .await
        .unwrap();
    drop(s);
    // Its handler frees its slot once it has written the cut record: wait for that, or under load
    // it still holds a slot below and one idle connection too many is closed.
    let written = || {
        mic::client_log::log_files(&logs).is_ok_and(|files| {
            files
                .iter()
                .any(|f| std::fs::read_to_string(f).is_ok_and(|t| t.ends_with('\n')))
        })
    };
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while !written() && std::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(written(), "the cut client-log line was never written");

    // More idle connections than the port serves: each newcomer closes the one idle longest.
    let mut idle = Vec::new();
    for _ in 0..mic::MAX_CONNECTIONS_PER_PORT + 8 {
        idle.push(TcpStream::connect(bridge.client_log).await.unwrap());
    }
    let mut closed = Vec::new();
    for (i, s) in idle.iter_mut().enumerate() {
        let mut b = [0u8; 16];
        if let Ok(Ok(0)) = tokio::time::timeout(Duration::from_millis(200), s.read(&mut b)).await {
            closed.push(i);
        }
    }
    assert_eq!(closed, (0..8).collect::<Vec<_>>());
    drop(idle);

    // Then a good 2023 session on each port.
    let addr = bridge.recorder;
    let turns = robot(move || {
        let mut recorder =
            RecorderSocket::connect(addr, RecorderProtocol::Y2023, READ_TIMEOUT).unwrap();
        vec![recorder.turn("q").unwrap(), recorder.turn("s").unwrap()]
    })
    .await;
    for t in &turns {
        eprintln!("recorder answer: {}", t.xml);
        assert!(t.first_message.is_none());
        assert!(t.xml.starts_with("<response>"), "{}", t.xml);
        assert_eq!(t.turn.pieces.len(), 1, "{}", t.xml);
    }
    // No 9092 line became a record but the cut one, closed as incomplete.
    let files = mic::client_log::log_files(&logs).unwrap();
    assert_eq!(files.len(), 1, "{files:?}");
    let text = std::fs::read_to_string(&files[0]).unwrap();
    let records: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        records,
        vec![
            json!({"channel": "d", "timestamp": "x", "first_request_response_time": 0.0, "complete": false})
        ]
    );
    let addr = bridge.registration;
    let id = robot(move || {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(READ_TIMEOUT)).unwrap();
        std::io::Write::write_all(&mut s, b"new_profile_id").unwrap();
        let mut buf = [0u8; 256];
        let n = std::io::Read::read(&mut s, &mut buf).unwrap();
        String::from_utf8(buf[..n].to_vec()).unwrap()
    })
    .await;
    assert!(uuid_like(&id), "{id}");

    // The audio is used up: the recorder closes the connection instead of answering.
    let mut s = TcpStream::connect(bridge.recorder).await.unwrap();
    s.write_all(b"q").await.unwrap();
    assert!(until_closed(&mut s).await.is_empty());

    bridge.stop().await;
    voice.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn enrollment_is_not_completed_without_enough_speech() {
    let voice = voice_services().await;
    let mut audio = noise(0.5, 21);
    for (k, answer) in ["mary", "female", "thirty"].iter().enumerate() {
        audio.extend(espeak("en-us", answer));
        audio.extend(noise(2.5, 22 + k as u64));
    }
    // About 6 s of speech: two rounds of 3 s, far from the 20 s the service wants.
    let speech = fixture("george-enrollment.wav");
    audio.extend(&speech[..6 * RATE as usize]);
    let dir = tempfile::tempdir().unwrap();
    let config = MicConfig {
        enrollment_seconds: 3.0,
        enrollment_rounds: 4,
        ..voice.mic_config()
    };
    let bridge = start_bridge(config, &audio, dir.path()).await;
    let addr = bridge.registration;
    let answers = robot(move || sockets::register(addr, READ_TIMEOUT))
        .await
        .unwrap();
    eprintln!("registration answers: {answers:?}");
    assert_eq!(answers.enrollment, "enrollment_incomplete");
    let profile = voice.profile(&answers.profile_id).await;
    assert_eq!(profile["enrollment"]["enough"], false, "{profile}");
    assert!(
        profile["enrollment"]["speech_seconds"].as_f64().unwrap() < 20.0,
        "{profile}"
    );
    bridge.stop().await;
    voice.stop().await;
}

/// The rate cpal picks for the virtual device.
const DEVICE_RATE: u32 = 48_000;

/// The ALSA configuration of the virtual capture device: `cairwav` is ALSA's `file` plugin,
/// whose reads return the `infile`'s bytes, over a `null` device that takes any format (behind
/// `plug`). A `plug` above the file plugin lost about 40 % of the samples, hence this order.
fn asoundrc(raw: &Path) -> String {
    format!(
        r#"pcm.cairwav {{
    type file
    slave.pcm {{ type plug; slave.pcm "null" }}
    file "/dev/null"
    infile "{}"
    format "raw"
    hint {{ show on; description "CAIR test: a WAV played as a capture device" }}
}}
"#,
        raw.display()
    )
}

/// Whether this is the child run of test `name` with the virtual capture device. ALSA reads
/// `~/.asoundrc`, so the parent runs the test again with `HOME` set to a folder holding one
/// (setting the variable in-process would race other threads) whose device reads the `infile`
/// that `make_infile` makes in that folder, asserts the child passed and returns false.
fn in_virtual_device_child(name: &str, make_infile: impl FnOnce(&Path) -> PathBuf) -> bool {
    const CHILD: &str = "CAIR_MIC_TEST_ALSA_CHILD";
    if std::env::var_os(CHILD).is_some() {
        return true;
    }
    let home = tempfile::tempdir().unwrap();
    let infile = make_infile(home.path());
    std::fs::write(home.path().join(".asoundrc"), asoundrc(&infile)).unwrap();
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture", "--test-threads=1"])
        .env("HOME", home.path())
        .env(CHILD, "1")
        .status()
        .unwrap();
    assert!(status.success(), "the test with the virtual device failed");
    false
}

/// Samples as the virtual device delivers them: 32-bit float, 2 channels (what cpal negotiates
/// with it at 48 kHz; the bridge logs it as "microphone opened"), raw.
fn device_pcm(samples: &[f32]) -> Vec<u8> {
    samples
        .iter()
        .flat_map(|s| [s.to_le_bytes(), s.to_le_bytes()])
        .flatten()
        .collect()
}

/// The live microphone path (`--device NAME`, cpal on ALSA) with no sound hardware: a virtual
/// capture device plays a held-out turn of george; the turn reaches the Audio Recorder and george
/// is identified.
#[test]
fn a_virtual_alsa_capture_device_reaches_the_audio_recorder() {
    let name = "a_virtual_alsa_capture_device_reaches_the_audio_recorder";
    let child = in_virtual_device_child(name, |home| {
        // The turn then 4 s of silence (the device starts over at each turn); the `file`
        // plugin hands its `infile` over as it is.
        let turn = resample(
            &load_wav(&std::fs::read(fixture_path("george-turn-1.wav")).unwrap()).unwrap(),
            DEVICE_RATE,
        );
        let mut samples = turn.samples;
        samples.extend(std::iter::repeat_n(0f32, 4 * DEVICE_RATE as usize));
        let raw = home.join("turn.raw");
        std::fs::write(&raw, device_pcm(&samples)).unwrap();
        raw
    });
    if !child {
        return;
    }
    let names = mic::device::input_device_names().unwrap();
    eprintln!("input devices: {names:?}");
    assert!(
        names.iter().any(|n| n.starts_with("cairwav\t")),
        "{names:?}"
    );
    let runtime = two_thread_runtime();
    runtime.block_on(async {
        let voice = voice_services().await;
        let nicolas = voice
            .enroll("nicolas", &fixture("nicolas-enrollment.wav"))
            .await;
        let george = voice
            .enroll("george", &fixture("george-enrollment.wav"))
            .await;
        let source = AudioSource::Device(mic::device::Device::new(Some("cairwav".into())));
        let bridge = start_bridge_on(voice.mic_config(), source).await;
        let addr = bridge.recorder;
        let turns = robot(move || {
            let mut r =
                RecorderSocket::connect(addr, RecorderProtocol::Y2024, READ_TIMEOUT).unwrap();
            vec![r.turn("q").unwrap(), r.turn("s").unwrap()]
        })
        .await;
        for t in &turns {
            eprintln!("recorder answer from the device: {}", t.xml);
            assert_eq!(t.first_message.as_deref(), Some("user finished talking"));
            assert_eq!(
                t.turn.pieces[0].profile_id, george,
                "george, not nicolas ({nicolas}): {}",
                t.xml
            );
        }
        bridge.stop().await;
        voice.stop().await;
    });
}

fn fixture_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// A turn whose XML is longer than the robot's `recv(1024)`: two people alternating, so each
/// segment is its own piece; the replica reads it in several chunks until it parses.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_turn_longer_than_1024_bytes_reaches_the_robot_whole() {
    let voice = voice_services().await;
    let nicolas_all = fixture("nicolas-enrollment.wav");
    let george_all = fixture("george-enrollment.wav");
    // Enrolled from the first 20 s of each; the turn uses later speech.
    let enrolled = 20 * RATE as usize;
    let george = voice.enroll("george", &george_all[..enrolled]).await;
    let nicolas = voice.enroll("nicolas", &nicolas_all[..enrolled]).await;
    let mut audio = noise(0.5, 31);
    let piece = (2.5 * f64::from(RATE)) as usize;
    // Six rounds of both speakers: twelve pieces, however short the engine writes the words
    // (Whisper writes digits as numerals). nicolas's 8.6 s after his enrolment are used twice.
    for k in 0..6 {
        let at = enrolled + (k % 4) * piece;
        audio.extend(&george_all[at..at + piece]);
        audio.extend(noise(0.9, 32 + k as u64));
        let at = enrolled + (k % 3) * piece;
        audio.extend(&nicolas_all[at..(at + piece).min(nicolas_all.len())]);
        audio.extend(noise(0.9, 40 + k as u64));
    }
    audio.extend(noise(3.0, 50));
    let dir = tempfile::tempdir().unwrap();
    let config = voice.mic_config();
    let bridge = start_bridge(config, &audio, dir.path()).await;
    let addr = bridge.recorder;
    let t = robot(move || {
        RecorderSocket::connect(addr, RecorderProtocol::Y2024, READ_TIMEOUT)
            .unwrap()
            .turn("q")
            .unwrap()
    })
    .await;
    eprintln!(
        "{} bytes in {} reads, {} pieces: {}",
        t.xml.len(),
        t.xml_reads,
        t.turn.pieces.len(),
        t.xml
    );
    assert!(t.xml.len() > 1024, "{}", t.xml);
    assert!(t.xml_reads >= 2);
    let speakers: std::collections::HashSet<&str> = t
        .turn
        .pieces
        .iter()
        .map(|p| p.profile_id.as_str())
        .collect();
    assert!(
        speakers.contains(george.as_str()) && speakers.contains(nicolas.as_str()),
        "{}",
        t.xml
    );
    bridge.stop().await;
    voice.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_italian_speaker_registers_in_italian() {
    // The robot's registration flow in Italian, the language unset (English where it cannot be
    // told): Whisper hears Italian, and the Italian words say name, gender and age.
    let voice = voice_services().await;
    let mut audio = noise(0.5, 31);
    for (k, answer) in ["mi chiamo Marco", "maschio", "ho dodici anni"]
        .iter()
        .enumerate()
    {
        audio.extend(espeak("it", answer));
        audio.extend(noise(2.5, 32 + k as u64));
    }
    let enrollment = fixture("george-enrollment.wav");
    let enrollment_seconds = enrollment.len() as f64 / f64::from(RATE) + 1.5;
    audio.extend(enrollment);
    audio.extend(noise(4.0, 38));
    let dir = tempfile::tempdir().unwrap();
    let config = MicConfig {
        client_protocol: ClientProtocol::Y2024,
        enrollment_seconds,
        language: mic::LanguageChoice::Detect {
            fallback: dialogue_state::Language::En,
        },
        ..voice.mic_config()
    };
    let bridge = start_bridge(config, &audio, dir.path()).await;
    let addr = bridge.registration;
    let answers = robot(move || sockets::register(addr, READ_TIMEOUT))
        .await
        .unwrap();
    eprintln!("registration answers: {answers:?}");
    assert_eq!(answers.name, "Marco", "{answers:?}");
    assert_eq!(answers.gender, "maschile", "{answers:?}");
    // The age is not checked: espeak-ng's Italian numbers are beyond Whisper base
    // (faster-whisper hears "Vodoro di tini" for "ho dodici anni"); the age parser's Italian is
    // tested in `words.rs`.
    assert_eq!(answers.enrollment, "enrollment_completed");
    let profile = voice.profile(&answers.profile_id).await;
    assert_eq!(
        (profile["name"].as_str(), profile["gender"].as_str()),
        (Some("Marco"), Some("m")),
        "{profile}"
    );
    bridge.stop().await;
    voice.stop().await;
}

/// With `--allow-peer`, a connection from any other address is closed unanswered on every port,
/// so strangers on the robot's network cannot fill the slots; the robot's address is served.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_allowed_peers_are_served() {
    let dir = tempfile::tempdir().unwrap();
    let robot_ip: std::net::IpAddr = "127.0.0.2".parse().unwrap();
    let config = MicConfig {
        allowed_peers: vec![robot_ip],
        ..MicConfig::default()
    };
    let bridge = start_bridge(config, &noise(0.5, 21), dir.path()).await;

    // From 127.0.0.1: closed without a word, on each of the three ports.
    for port in [bridge.recorder, bridge.registration, bridge.client_log] {
        let mut s = TcpStream::connect(port).await.unwrap();
        let _ = s.write_all(b"delete_everything").await;
        assert!(until_closed(&mut s).await.is_empty(), "{port}");
    }

    // From the robot's address: answered.
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.bind(SocketAddr::new(robot_ip, 0)).unwrap();
    let mut s = socket.connect(bridge.registration).await.unwrap();
    assert_unknown_command_answered(&mut s).await;
    drop(s);
    bridge.stop().await;
}

/// Silent connections from anyone used to fill a port's 32 slots and keep the robot out for as
/// long as they stayed open; now a newcomer closes the one silent the longest, and a connection
/// whose client has spoken is never closed (else 32 new ones would kick the robot out).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn at_the_cap_a_silent_connection_makes_room_and_one_heard_from_stays() {
    let dir = tempfile::tempdir().unwrap();
    let bridge = start_bridge(MicConfig::default(), &noise(0.5, 22), dir.path()).await;
    for port in [bridge.recorder, bridge.registration] {
        let mut squatters = Vec::new();
        for _ in 0..mic::MAX_CONNECTIONS_PER_PORT {
            squatters.push(TcpStream::connect(port).await.unwrap());
        }
        // Every squatter is being served (accepted before the robot comes).
        let mut robot = TcpStream::connect(port).await.unwrap();
        assert!(until_closed(&mut squatters[0]).await.is_empty(), "{port}");
        if port == bridge.registration {
            assert_unknown_command_answered(&mut robot).await;
            // Heard from now: more newcomers than slots close the squatters, never the robot.
            let mut newcomers = Vec::new();
            for _ in 0..mic::MAX_CONNECTIONS_PER_PORT + 8 {
                newcomers.push(TcpStream::connect(port).await.unwrap());
            }
            for squatter in &mut squatters[1..] {
                assert!(until_closed(squatter).await.is_empty());
            }
            assert_unknown_command_answered(&mut robot).await;
        }
        let mut b = [0u8; 16];
        let still_open = tokio::time::timeout(Duration::from_millis(300), robot.read(&mut b)).await;
        assert!(
            still_open.is_err(),
            "{port}: the robot's connection was closed"
        );
    }
    bridge.stop().await;
}

/// A microphone that stops delivering (unplugged, a stalled driver) used to leave the robot
/// waiting for its turn for ever. Here the virtual device reads a FIFO whose writer sends 0.75 s
/// and then nothing more: the turn's connection is closed within seconds, and the bridge goes on
/// serving.
#[test]
fn a_microphone_that_stops_delivering_ends_the_turn() {
    let name = "a_microphone_that_stops_delivering_ends_the_turn";
    let child = in_virtual_device_child(name, |home| {
        let fifo = home.join("stalled.fifo");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        fifo
    });
    if !child {
        return;
    }
    let fifo = PathBuf::from(std::env::var("HOME").unwrap()).join("stalled.fifo");
    // A reader that opens the FIFO (device listing may open the device too) gets 0.75 s of low
    // noise, then the writer holds the pipe open without writing.
    std::thread::spawn(move || {
        let pcm = device_pcm(&test_support::signal::noise(0.75, 23, DEVICE_RATE));
        loop {
            let Ok(mut pipe) = std::fs::OpenOptions::new().write(true).open(&fifo) else {
                return;
            };
            if std::io::Write::write_all(&mut pipe, &pcm).is_ok() {
                std::thread::sleep(Duration::from_secs(120));
                return;
            }
        }
    });
    let runtime = two_thread_runtime();
    runtime.block_on(async {
        let voice = voice_services().await;
        let source = AudioSource::Device(mic::device::Device::new(Some("cairwav".into())));
        let bridge = start_bridge_on(voice.mic_config(), source).await;
        let addr = bridge.recorder;
        let started = std::time::Instant::now();
        let mut robot = TcpStream::connect(addr).await.unwrap();
        robot.write_all(b"q").await.unwrap();
        let said = until_closed(&mut robot).await;
        let waited = started.elapsed();
        eprintln!("closed after {waited:?}, having sent {said:?}");
        assert!(said.is_empty(), "{}", String::from_utf8_lossy(&said));
        assert!(
            waited < mic::device::MAX_DEVICE_SILENCE * 4,
            "closed only after {waited:?}"
        );
        // The bridge still serves: the next connection is taken (and ends the same way).
        let mut next = TcpStream::connect(addr).await.unwrap();
        next.write_all(b"q").await.unwrap();
        assert!(until_closed(&mut next).await.is_empty());
        bridge.stop().await;
        voice.stop().await;
    });
}

/// A runtime for a test that starts in a plain `#[test]` (it forks or feeds a device first).
fn two_thread_runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}
