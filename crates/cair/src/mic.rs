//! `cair mic`: the microphone-side bridge that lets the existing robot clients run unchanged.
//!
//! The original system ran two small TCP socket programs next to the microphone; this module
//! serves both protocols and does the work through our HTTP services:
//! - **recorder** (port 9090): the client sends its `sentence_type`; the bridge records one turn,
//!   has the Audio Recorder cut, transcribe and identify it (WebSocket `GET /stream`), and answers
//!   the turn XML (`<response>...</response>`). With `--announce-finished-talking` (newer
//!   recorders) it first sends `user finished talking` when the turn's final silence is seen.
//! - **registration** (port 9091): `new_profile_id` → a new id (`POST /profiles` on the
//!   Registration service, with a placeholder name); `new_profile_name`, `new_profile_gender`,
//!   `new_profile_age` → the bridge records one turn and answers what was said (the client keeps
//!   the text and maps gender words itself; the bridge also stores name, gender and age with
//!   `PATCH /profiles/{id}`); `new_profile_enrollment` → records `--enrollment-seconds` (default
//!   25 s; up to three times until the service says it is enough) and enrolls it, answer
//!   `enrollment_completed` (`enrollment_failed` when no speech could be enrolled).
//!
//! # Framing
//!
//! The original programs exchange short UTF-8 strings with one `send` and one `recv(256)` or
//! `recv(1024)` each, with no delimiter or length prefix. The bridge does the same: each read of
//! up to 1024 bytes is one command (trimmed of whitespace and NULs), each answer is one write of
//! the UTF-8 text, no terminator. A connection serves any number of exchanges until the client
//! closes it. An answer is never empty (an empty `send` would leave the client's `recv` waiting
//! forever): a name that could not be heard is answered as `user`. The recorder answer and the
//! optional `user finished talking` are two writes 50 ms apart, since the client reads them with
//! two `recv`s and TCP would otherwise be free to join them. `sentence_type` is logged; `w`
//! (wait for a closing phrase) is not implemented: every turn ends at the silence.
//!
//! # Audio
//!
//! `--wav FILE`: each request consumes the next turn of the file (the Audio Recorder says where
//! the turn ended; the next request starts there); enrollment takes the next
//! `--enrollment-seconds`. `--wav DIR`: each request (turn or enrollment) consumes the next
//! `.wav` file of the directory, in name order. When the audio is used up the bridge closes the
//! client's connection (there is nothing more to hear). Files are streamed at `--wav-speed`
//! times real time (default 20). The cargo feature `microphone` adds `--device` recording from a
//! sound device (cpal/ALSA).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use speech::audio::{Audio, load_wav, write_wav_16bit};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Mutex, mpsc};
use tokio_tungstenite::tungstenite::Message;

/// The most bytes one command read takes (the original clients' `recv(1024)`).
const MAX_COMMAND_BYTES: usize = 1024;
/// Enrollment rounds before giving up on "enough".
const ENROLL_ROUNDS: usize = 3;

/// Why the bridge failed.
#[derive(Debug, thiserror::Error)]
pub enum MicError {
    /// A WAV source could not be read.
    #[error("cannot read audio {path}: {reason}")]
    Source {
        /// The file or directory.
        path: String,
        /// What failed.
        reason: String,
    },
    /// One of our services failed or answered an error.
    #[error("{service}: {detail}")]
    Service {
        /// Which service.
        service: &'static str,
        /// What happened.
        detail: String,
    },
    /// The client's connection failed.
    #[error("client connection: {0}")]
    Io(#[from] std::io::Error),
}

fn service(service: &'static str, detail: impl ToString) -> MicError {
    MicError::Service {
        service,
        detail: detail.to_string(),
    }
}

/// The bridge's settings.
#[derive(Debug, Clone)]
pub struct MicConfig {
    /// Base URL of the Audio Recorder (`http://127.0.0.1:5004`).
    pub audio_recorder_url: String,
    /// Base URL of the Registration service (`http://127.0.0.1:5003`).
    pub registration_url: String,
    /// Seconds recorded per enrollment round.
    pub enrollment_seconds: f64,
    /// Send `user finished talking` before each turn's XML (newer recorders).
    pub announce_finished_talking: bool,
    /// Extra query of the Audio Recorder (`threshold=40&turn_end_silence=2`, ...), without `?`.
    pub recorder_query: String,
    /// How much faster than real time WAV files are streamed.
    pub wav_speed: f64,
}

impl Default for MicConfig {
    fn default() -> Self {
        Self {
            audio_recorder_url: "http://127.0.0.1:5004".into(),
            registration_url: "http://127.0.0.1:5003".into(),
            enrollment_seconds: 25.0,
            announce_finished_talking: false,
            recorder_query: String::new(),
            wav_speed: 20.0,
        }
    }
}

/// Where the audio comes from.
pub enum AudioSource {
    /// One WAV file consumed turn by turn.
    File {
        /// The decoded file.
        audio: Audio,
        /// Next unread sample.
        cursor: usize,
    },
    /// A directory of WAV files, one per request.
    Directory {
        /// Files not yet used, in order.
        files: VecDeque<PathBuf>,
    },
    /// A sound device (feature `microphone`).
    #[cfg(feature = "microphone")]
    Device(device::Device),
}

fn read_wav(path: &Path) -> Result<Audio, MicError> {
    let err = |reason: String| MicError::Source {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    load_wav(&bytes).map_err(|e| err(e.to_string()))
}

impl AudioSource {
    /// A file (consumed turn by turn) or a directory (one file per request).
    pub fn from_path(path: &Path) -> Result<Self, MicError> {
        if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| MicError::Source {
                    path: path.display().to_string(),
                    reason: e.to_string(),
                })?
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("wav")))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(MicError::Source {
                    path: path.display().to_string(),
                    reason: "the directory holds no .wav file".into(),
                });
            }
            Ok(Self::Directory {
                files: files.into(),
            })
        } else {
            Ok(Self::File {
                audio: read_wav(path)?,
                cursor: 0,
            })
        }
    }
}

/// The bridge: shared by both listeners (one audio source, one microphone).
pub struct Bridge {
    config: MicConfig,
    http: reqwest::Client,
    source: Mutex<AudioSource>,
}

/// What one recorded turn gave.
#[derive(Debug, Clone)]
pub struct RecordedTurn {
    /// The Audio Recorder's answer (`client_sentence`, `pieces`, ...).
    pub answer: Value,
}

impl RecordedTurn {
    /// The turn XML (`""` when nothing was recognised).
    pub fn xml(&self) -> &str {
        self.answer["client_sentence"].as_str().unwrap_or("")
    }

    /// Every piece's sentence, joined with spaces.
    pub fn text(&self) -> String {
        self.answer["pieces"]
            .as_array()
            .map(|ps| {
                ps.iter()
                    .filter_map(|p| p["sentence"].as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default()
    }
}

fn pcm_bytes(samples: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(samples.len() * 2);
    for s in samples {
        let v = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

impl Bridge {
    /// A bridge over `source`.
    pub fn new(config: MicConfig, source: AudioSource) -> Result<Self, MicError> {
        let http = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(2))
            .timeout(Duration::from_secs(120))
            .build()
            .map_err(|e| service("http client", e))?;
        Ok(Self {
            config,
            http,
            source: Mutex::new(source),
        })
    }

    fn stream_url(&self, rate: u32) -> String {
        let base = self.config.audio_recorder_url.trim_end_matches('/');
        let ws = if let Some(rest) = base.strip_prefix("https://") {
            format!("wss://{rest}")
        } else if let Some(rest) = base.strip_prefix("http://") {
            format!("ws://{rest}")
        } else {
            base.to_owned()
        };
        let extra = if self.config.recorder_query.is_empty() {
            String::new()
        } else {
            format!("&{}", self.config.recorder_query)
        };
        format!("{ws}/stream?rate={rate}{extra}")
    }

    /// Records the next turn; `None` when the audio is used up. `finished` is told when the
    /// turn's final silence is seen.
    pub async fn record_turn(
        &self,
        finished: Option<mpsc::UnboundedSender<()>>,
    ) -> Result<Option<RecordedTurn>, MicError> {
        let mut source = self.source.lock().await;
        match &mut *source {
            AudioSource::File { audio, cursor } => {
                if *cursor >= audio.samples.len() {
                    return Ok(None);
                }
                let rate = audio.sample_rate;
                let (turn, end) = self
                    .stream_samples(&audio.samples[*cursor..], rate, finished)
                    .await?;
                *cursor = match end {
                    Some(at) if at.is_finite() && at >= 0.0 => {
                        (*cursor + (at * f64::from(rate)).round() as usize).min(audio.samples.len())
                    }
                    _ => audio.samples.len(),
                };
                Ok(turn)
            }
            AudioSource::Directory { files } => loop {
                let Some(path) = files.pop_front() else {
                    return Ok(None);
                };
                let audio = read_wav(&path)?;
                let (turn, _) = self
                    .stream_samples(&audio.samples, audio.sample_rate, finished.clone())
                    .await?;
                if turn.is_some() {
                    return Ok(turn);
                }
                tracing::info!(file = %path.display(), "no speech in file, taking the next");
            },
            #[cfg(feature = "microphone")]
            AudioSource::Device(device) => {
                let (rate, rx) = device.start().map_err(|e| service("microphone", e))?;
                let result = self.stream_live(rx, rate, finished).await;
                device.stop();
                result
            }
        }
    }

    /// Streams samples to `GET /stream` until the first turn is answered (or the samples end).
    /// Returns the turn and where it ended (seconds from the first sample).
    async fn stream_samples(
        &self,
        samples: &[f32],
        rate: u32,
        finished: Option<mpsc::UnboundedSender<()>>,
    ) -> Result<(Option<RecordedTurn>, Option<f64>), MicError> {
        let (ws, _) = tokio_tungstenite::connect_async(self.stream_url(rate))
            .await
            .map_err(|e| service("audio recorder", e))?;
        let (mut sink, mut stream) = ws.split();
        // 100 ms frames, paced at `wav_speed` times real time.
        let frame = (rate as usize / 10).max(1);
        let pause = Duration::from_secs_f64(0.1 / self.config.wav_speed.clamp(0.1, 1000.0));
        let mut frames = samples.chunks(frame);
        let mut sending = true;
        let mut ticker = tokio::time::interval(pause);
        loop {
            tokio::select! {
                biased;
                message = stream.next() => {
                    let Some(message) = message else { return Ok((None, None)) };
                    let message = message.map_err(|e| service("audio recorder", e))?;
                    let Message::Text(text) = message else { continue };
                    let value: Value = serde_json::from_str(text.as_str()).map_err(|e| service("audio recorder", e))?;
                    match value["event"].as_str() {
                        Some("user finished talking") => {
                            sending = false;
                            if let Some(f) = &finished { let _ = f.send(()); }
                        }
                        Some("turn") => {
                            let end = value["turn_end_s"].as_f64();
                            let _ = sink.close().await;
                            return Ok((Some(RecordedTurn { answer: value }), end));
                        }
                        Some("end") => return Ok((None, None)),
                        Some("error") => return Err(service("audio recorder", value["detail"].as_str().unwrap_or("error"))),
                        _ => {}
                    }
                }
                _ = ticker.tick(), if sending => {
                    match frames.next() {
                        Some(chunk) => sink.send(Message::Binary(pcm_bytes(chunk).into())).await.map_err(|e| service("audio recorder", e))?,
                        None => {
                            sending = false;
                            sink.send(Message::Text(json!({"event": "end"}).to_string().into())).await.map_err(|e| service("audio recorder", e))?;
                        }
                    }
                }
            }
        }
    }

    /// Streams live samples (from a device) until the first turn is answered.
    #[cfg(feature = "microphone")]
    async fn stream_live(
        &self,
        mut rx: mpsc::UnboundedReceiver<Vec<f32>>,
        rate: u32,
        finished: Option<mpsc::UnboundedSender<()>>,
    ) -> Result<Option<RecordedTurn>, MicError> {
        let (ws, _) = tokio_tungstenite::connect_async(self.stream_url(rate))
            .await
            .map_err(|e| service("audio recorder", e))?;
        let (mut sink, mut stream) = ws.split();
        let mut sending = true;
        loop {
            tokio::select! {
                biased;
                message = stream.next() => {
                    let Some(message) = message else { return Ok(None) };
                    let message = message.map_err(|e| service("audio recorder", e))?;
                    let Message::Text(text) = message else { continue };
                    let value: Value = serde_json::from_str(text.as_str()).map_err(|e| service("audio recorder", e))?;
                    match value["event"].as_str() {
                        Some("user finished talking") => {
                            sending = false;
                            if let Some(f) = &finished { let _ = f.send(()); }
                        }
                        Some("turn") => {
                            let _ = sink.close().await;
                            return Ok(Some(RecordedTurn { answer: value }));
                        }
                        Some("end") => return Ok(None),
                        Some("error") => return Err(service("audio recorder", value["detail"].as_str().unwrap_or("error"))),
                        _ => {}
                    }
                }
                chunk = rx.recv(), if sending => {
                    match chunk {
                        Some(c) => sink.send(Message::Binary(pcm_bytes(&c).into())).await.map_err(|e| service("audio recorder", e))?,
                        None => {
                            sending = false;
                            sink.send(Message::Text(json!({"event": "end"}).to_string().into())).await.map_err(|e| service("audio recorder", e))?;
                        }
                    }
                }
            }
        }
    }

    /// Takes the next `seconds` of audio (a whole file for a directory); `None` when used up.
    pub async fn take_audio(&self, seconds: f64) -> Result<Option<Audio>, MicError> {
        let mut source = self.source.lock().await;
        match &mut *source {
            AudioSource::File { audio, cursor } => {
                if *cursor >= audio.samples.len() {
                    return Ok(None);
                }
                let n = (seconds * f64::from(audio.sample_rate)).round() as usize;
                let end = (*cursor + n.max(1)).min(audio.samples.len());
                let piece = Audio::new(audio.samples[*cursor..end].to_vec(), audio.sample_rate);
                *cursor = end;
                Ok(Some(piece))
            }
            AudioSource::Directory { files } => match files.pop_front() {
                Some(path) => Ok(Some(read_wav(&path)?)),
                None => Ok(None),
            },
            #[cfg(feature = "microphone")]
            AudioSource::Device(device) => device
                .record(seconds)
                .await
                .map(Some)
                .map_err(|e| service("microphone", e)),
        }
    }

    async fn registration_json(
        &self,
        request: reqwest::RequestBuilder,
    ) -> Result<(reqwest::StatusCode, Value), MicError> {
        let response = request
            .send()
            .await
            .map_err(|e| service("registration", e))?;
        let status = response.status();
        let value = response
            .json::<Value>()
            .await
            .map_err(|e| service("registration", e))?;
        Ok((status, value))
    }

    fn registration(&self, path: &str) -> String {
        format!(
            "{}{path}",
            self.config.registration_url.trim_end_matches('/')
        )
    }

    async fn new_profile(&self) -> Result<String, MicError> {
        let (status, v) = self
            .registration_json(
                self.http
                    .post(self.registration("/profiles"))
                    .json(&json!({"name": "new speaker", "gender": "nb"})),
            )
            .await?;
        match v["profile_id"].as_str() {
            Some(id) if status.is_success() => Ok(id.to_owned()),
            _ => Err(service(
                "registration",
                format!("POST /profiles answered {status}: {v}"),
            )),
        }
    }

    async fn patch_profile(&self, id: &str, patch: Value) -> Result<(), MicError> {
        let (status, v) = self
            .registration_json(
                self.http
                    .patch(self.registration(&format!("/profiles/{id}")))
                    .json(&patch),
            )
            .await?;
        if status.is_success() {
            Ok(())
        } else {
            Err(service(
                "registration",
                format!("PATCH /profiles/{id} answered {status}: {v}"),
            ))
        }
    }

    /// Enrolls up to [`ENROLL_ROUNDS`] recordings; true when something was enrolled.
    async fn enroll(&self, id: &str) -> Result<bool, MicError> {
        let mut enrolled = false;
        for _ in 0..ENROLL_ROUNDS {
            let Some(audio) = self.take_audio(self.config.enrollment_seconds).await? else {
                break;
            };
            let (status, v) = self
                .registration_json(
                    self.http
                        .post(self.registration(&format!("/profiles/{id}/enrollment")))
                        .header("content-type", "audio/wav")
                        .body(write_wav_16bit(&audio)),
                )
                .await?;
            if status.is_success() {
                enrolled = true;
                tracing::info!(
                    profile_id = id,
                    seconds = v["speech_seconds"].as_f64(),
                    "enrolled"
                );
                if v["enough"].as_bool() == Some(true) {
                    break;
                }
            } else if matches!(
                v["error"].as_str(),
                Some("no_speech" | "too_little_speech" | "too_noisy")
            ) {
                // Registration refused the recording (nothing stored): record another.
                tracing::info!(detail = ?v["detail"].as_str(), "enrollment recording refused; recording again");
            } else {
                return Err(service(
                    "registration",
                    format!("enrollment answered {status}: {v}"),
                ));
            }
        }
        Ok(enrolled)
    }
}

/// The gender pronoun a spoken answer asks for, with the 2023 client's word lists.
pub fn gender_from_words(text: &str) -> &'static str {
    let t = text.to_lowercase();
    if ["female", "femmina", "femminile", "donna"]
        .iter()
        .any(|w| t.contains(w))
    {
        "f"
    } else if ["male", "maschio", "maschile", "uomo"]
        .iter()
        .any(|w| t.contains(w))
    {
        "m"
    } else {
        "nb"
    }
}

/// An age in a spoken answer: digits (`"34"`) or English number words (`"thirty four"`).
pub fn age_from_words(text: &str) -> Option<u32> {
    if let Some(n) = text.split_whitespace().find_map(|w| w.parse::<u32>().ok()) {
        return (n <= 150).then_some(n);
    }
    const UNITS: [&str; 20] = [
        "zero",
        "one",
        "two",
        "three",
        "four",
        "five",
        "six",
        "seven",
        "eight",
        "nine",
        "ten",
        "eleven",
        "twelve",
        "thirteen",
        "fourteen",
        "fifteen",
        "sixteen",
        "seventeen",
        "eighteen",
        "nineteen",
    ];
    const TENS: [&str; 8] = [
        "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
    ];
    let mut total: Option<u32> = None;
    for word in text.split(|c: char| c.is_whitespace() || c == '-') {
        let w = word.to_lowercase();
        if let Some(u) = UNITS.iter().position(|x| *x == w) {
            total = Some(total.unwrap_or(0) + u as u32);
        } else if let Some(t) = TENS.iter().position(|x| *x == w) {
            total = Some(total.unwrap_or(0) + 20 + 10 * t as u32);
        } else if w == "hundred" {
            total = Some(total.unwrap_or(1) * 100);
        } else if total.is_some() && w != "and" {
            break;
        }
    }
    total.filter(|&n| n <= 150)
}

async fn read_command(stream: &mut TcpStream) -> Result<Option<String>, MicError> {
    let mut buf = [0u8; MAX_COMMAND_BYTES];
    let n = stream.read(&mut buf).await?;
    if n == 0 {
        return Ok(None);
    }
    let text = String::from_utf8_lossy(&buf[..n]);
    Ok(Some(
        text.trim_matches(|c: char| c.is_whitespace() || c == '\0')
            .to_owned(),
    ))
}

async fn send(stream: &mut TcpStream, text: &str) -> Result<(), MicError> {
    stream.write_all(text.as_bytes()).await?;
    stream.flush().await?;
    Ok(())
}

/// Serves one recorder (9090) connection.
async fn recorder_connection(bridge: Arc<Bridge>, mut stream: TcpStream) -> Result<(), MicError> {
    stream.set_nodelay(true)?;
    while let Some(sentence_type) = read_command(&mut stream).await? {
        tracing::info!(sentence_type, "recorder: listening for a turn");
        loop {
            let (tx, mut rx) = mpsc::unbounded_channel();
            let turn = bridge.record_turn(Some(tx));
            tokio::pin!(turn);
            let mut announced = false;
            let turn = loop {
                tokio::select! {
                    Some(()) = rx.recv(), if !announced => {
                        announced = true;
                        if bridge.config.announce_finished_talking {
                            send(&mut stream, "user finished talking").await?;
                        }
                    }
                    result = &mut turn => break result?,
                }
            };
            let Some(turn) = turn else {
                tracing::info!("recorder: the audio is used up; closing the connection");
                return Ok(());
            };
            if turn.xml().is_empty() {
                // Noise without words: the original recorder kept listening too.
                continue;
            }
            if bridge.config.announce_finished_talking {
                if !announced {
                    send(&mut stream, "user finished talking").await?;
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            send(&mut stream, turn.xml()).await?;
            break;
        }
    }
    Ok(())
}

/// Serves one registration (9091) connection.
async fn registration_connection(
    bridge: Arc<Bridge>,
    mut stream: TcpStream,
) -> Result<(), MicError> {
    stream.set_nodelay(true)?;
    let mut profile: Option<String> = None;
    while let Some(command) = read_command(&mut stream).await? {
        tracing::info!(command, "registration command");
        let answer = match command.as_str() {
            "new_profile_id" => {
                let id = bridge.new_profile().await?;
                profile = Some(id.clone());
                id
            }
            "new_profile_name" | "new_profile_gender" | "new_profile_age" => {
                let id = match &profile {
                    Some(id) => id.clone(),
                    None => {
                        let id = bridge.new_profile().await?;
                        profile = Some(id.clone());
                        id
                    }
                };
                let Some(turn) = bridge.record_turn(None).await? else {
                    tracing::info!("registration: the audio is used up; closing the connection");
                    return Ok(());
                };
                let text = turn.text();
                match command.as_str() {
                    "new_profile_name" => {
                        let name = if text.is_empty() {
                            "user".to_owned()
                        } else {
                            text
                        };
                        bridge.patch_profile(&id, json!({"name": name})).await?;
                        name
                    }
                    "new_profile_gender" => {
                        bridge
                            .patch_profile(&id, json!({"gender": gender_from_words(&text)}))
                            .await?;
                        if text.is_empty() {
                            "neutral".to_owned()
                        } else {
                            text
                        }
                    }
                    _ => {
                        if let Some(age) = age_from_words(&text) {
                            bridge.patch_profile(&id, json!({"age": age})).await?;
                        }
                        if text.is_empty() {
                            "nd".to_owned()
                        } else {
                            text
                        }
                    }
                }
            }
            "new_profile_enrollment" => {
                let id = match &profile {
                    Some(id) => id.clone(),
                    None => {
                        let id = bridge.new_profile().await?;
                        profile = Some(id.clone());
                        id
                    }
                };
                if bridge.enroll(&id).await? {
                    "enrollment_completed".to_owned()
                } else {
                    "enrollment_failed".to_owned()
                }
            }
            other => {
                tracing::warn!(command = other, "unknown registration command");
                "unknown_command".to_owned()
            }
        };
        send(&mut stream, &answer).await?;
    }
    Ok(())
}

/// Accepts connections on both listeners until `shutdown` resolves.
pub async fn run(
    bridge: Arc<Bridge>,
    recorder: TcpListener,
    registration: TcpListener,
    shutdown: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    tracing::info!(recorder = ?recorder.local_addr().ok(), registration = ?registration.local_addr().ok(), "cair mic listening");
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            () = &mut shutdown => return Ok(()),
            accepted = recorder.accept() => {
                let (stream, peer) = accepted?;
                let bridge = bridge.clone();
                tokio::spawn(async move {
                    if let Err(e) = recorder_connection(bridge, stream).await {
                        tracing::warn!(%peer, error = %e, "recorder connection ended");
                    }
                });
            }
            accepted = registration.accept() => {
                let (stream, peer) = accepted?;
                let bridge = bridge.clone();
                tokio::spawn(async move {
                    if let Err(e) = registration_connection(bridge, stream).await {
                        tracing::warn!(%peer, error = %e, "registration connection ended");
                    }
                });
            }
        }
    }
}

/// `cair mic` arguments.
#[derive(Debug, clap::Args)]
pub struct MicArgs {
    /// Address the two TCP ports listen on (the robot connects to it).
    #[arg(long, env = "CAIR_MIC_HOST", default_value = "0.0.0.0")]
    pub host: String,
    /// The recorder protocol's port.
    #[arg(long, env = "CAIR_MIC_RECORDER_PORT", default_value_t = 9090)]
    pub recorder_port: u16,
    /// The registration protocol's port.
    #[arg(long, env = "CAIR_MIC_REGISTRATION_PORT", default_value_t = 9091)]
    pub registration_port: u16,
    /// Base URL of the Audio Recorder.
    #[arg(
        long,
        env = "CAIR_AUDIO_RECORDER_URL",
        default_value = "http://127.0.0.1:5004"
    )]
    pub audio_recorder_url: String,
    /// Base URL of the Registration service.
    #[arg(
        long,
        env = "CAIR_REGISTRATION_URL",
        default_value = "http://127.0.0.1:5003"
    )]
    pub registration_url: String,
    /// Audio from a WAV file (one turn per request) or a directory of WAVs (one file per
    /// request) instead of a sound device.
    #[arg(long, value_name = "FILE|DIR")]
    pub wav: Option<PathBuf>,
    /// Record from the default sound input device (needs the `microphone` cargo feature).
    #[arg(long, conflicts_with = "wav")]
    pub device: bool,
    /// Seconds recorded per enrollment round.
    #[arg(long, default_value_t = 25.0)]
    pub enrollment_seconds: f64,
    /// Send `user finished talking` before each turn (newer recorders; the 2023 client does not
    /// expect it).
    #[arg(long)]
    pub announce_finished_talking: bool,
    /// Extra Audio Recorder query, e.g. `threshold=40&turn_end_silence=2`.
    #[arg(long, default_value = "")]
    pub recorder_query: String,
    /// How much faster than real time WAV files are streamed.
    #[arg(long, default_value_t = 20.0)]
    pub wav_speed: f64,
}

/// Runs `cair mic` until Ctrl-C or SIGTERM.
pub fn mic_command(args: MicArgs) -> anyhow::Result<()> {
    service_kit::init_tracing();
    let source = match (&args.wav, args.device) {
        (Some(path), _) => AudioSource::from_path(path)?,
        #[cfg(feature = "microphone")]
        (None, true) => AudioSource::Device(device::Device::default()),
        #[cfg(not(feature = "microphone"))]
        (None, true) => anyhow::bail!(
            "this cair was built without the `microphone` feature: rebuild with `--features microphone` (needs libasound2-dev) or use --wav"
        ),
        (None, false) => {
            anyhow::bail!("say where the audio comes from: --wav FILE|DIR or --device")
        }
    };
    let config = MicConfig {
        audio_recorder_url: args.audio_recorder_url,
        registration_url: args.registration_url,
        enrollment_seconds: args.enrollment_seconds,
        announce_finished_talking: args.announce_finished_talking,
        recorder_query: args.recorder_query,
        wav_speed: args.wav_speed,
    };
    let bridge = Arc::new(Bridge::new(config, source)?);
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let recorder = TcpListener::bind((args.host.as_str(), args.recorder_port)).await?;
        let registration = TcpListener::bind((args.host.as_str(), args.registration_port)).await?;
        run(
            bridge,
            recorder,
            registration,
            service_kit::shutdown_signal(),
        )
        .await?;
        anyhow::Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spoken_gender_and_age_are_read_like_the_client() {
        assert_eq!(gender_from_words("female"), "f");
        assert_eq!(gender_from_words("i am a male"), "m");
        assert_eq!(gender_from_words("neutral please"), "nb");
        assert_eq!(gender_from_words("femminile"), "f");
        assert_eq!(age_from_words("i am 34"), Some(34));
        assert_eq!(age_from_words("thirty four"), Some(34));
        assert_eq!(age_from_words("twenty-one years"), Some(21));
        assert_eq!(age_from_words("one hundred and five"), Some(105));
        assert_eq!(age_from_words("seven"), Some(7));
        assert_eq!(age_from_words("no idea"), None);
        assert_eq!(age_from_words("999"), None);
    }

    #[test]
    fn pcm_is_16_bit_little_endian() {
        assert_eq!(
            pcm_bytes(&[0.0, 1.0, -1.0]),
            vec![0, 0, 0xff, 0x7f, 0x01, 0x80]
        );
    }
}

/// Recording from the default sound input device (cargo feature `microphone`: cpal, which on
/// Linux links ALSA; install `libasound2-dev` to build it).
#[cfg(feature = "microphone")]
pub mod device {
    use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
    use speech::audio::Audio;
    use tokio::sync::mpsc;

    /// The default input device. The cpal stream lives on its own thread (it is not `Send` on
    /// every host), which forwards mono samples over a channel while a recording is on.
    #[derive(Default)]
    pub struct Device {
        stop: Option<std::sync::mpsc::Sender<()>>,
    }

    fn mono<T: Copy>(data: &[T], channels: usize, to_f32: impl Fn(T) -> f32) -> Vec<f32> {
        data.chunks(channels.max(1))
            .map(|frame| frame.iter().map(|&s| to_f32(s)).sum::<f32>() / frame.len() as f32)
            .collect()
    }

    impl Device {
        /// Starts recording: the rate and a channel of mono sample blocks.
        pub fn start(&mut self) -> Result<(u32, mpsc::UnboundedReceiver<Vec<f32>>), String> {
            self.stop();
            let (tx, rx) = mpsc::unbounded_channel();
            let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<u32, String>>();
            let (stop_tx, stop_rx) = std::sync::mpsc::channel::<()>();
            std::thread::spawn(move || {
                let opened = (|| {
                    let device = cpal::default_host()
                        .default_input_device()
                        .ok_or_else(|| "no sound input device".to_owned())?;
                    let supported = device.default_input_config().map_err(|e| e.to_string())?;
                    let channels = usize::from(supported.channels());
                    let rate = supported.sample_rate();
                    let config = supported.config();
                    let on_error =
                        |e: cpal::Error| tracing::warn!(error = %e, "microphone stream error");
                    let stream = match supported.sample_format() {
                        cpal::SampleFormat::F32 => device.build_input_stream::<f32, _, _>(
                            config,
                            move |data: &[f32], _: &cpal::InputCallbackInfo| {
                                let _ = tx.send(mono(data, channels, |s| s));
                            },
                            on_error,
                            None,
                        ),
                        cpal::SampleFormat::I16 => device.build_input_stream::<i16, _, _>(
                            config,
                            move |data: &[i16], _: &cpal::InputCallbackInfo| {
                                let _ = tx.send(mono(data, channels, |s| f32::from(s) / 32768.0));
                            },
                            on_error,
                            None,
                        ),
                        other => return Err(format!("unsupported sample format {other:?}")),
                    }
                    .map_err(|e| e.to_string())?;
                    stream.play().map_err(|e| e.to_string())?;
                    Ok((stream, rate))
                })();
                match opened {
                    Ok((stream, rate)) => {
                        let _ = ready_tx.send(Ok(rate));
                        // Until stop() drops the sender.
                        let _ = stop_rx.recv();
                        drop(stream);
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                    }
                }
            });
            let rate = ready_rx
                .recv()
                .map_err(|_| "the microphone thread ended".to_owned())??;
            self.stop = Some(stop_tx);
            Ok((rate, rx))
        }

        /// Stops recording.
        pub fn stop(&mut self) {
            self.stop = None;
        }

        /// Records `seconds` of audio.
        pub async fn record(&mut self, seconds: f64) -> Result<Audio, String> {
            let (rate, mut rx) = self.start()?;
            let want = (seconds * f64::from(rate)) as usize;
            let mut samples = Vec::with_capacity(want);
            while samples.len() < want {
                match rx.recv().await {
                    Some(block) => samples.extend(block),
                    None => break,
                }
            }
            self.stop();
            samples.truncate(want);
            Ok(Audio::new(samples, rate))
        }
    }
}
