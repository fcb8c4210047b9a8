//! Where the audio comes from (WAV file, directory, sound device) and how a turn is recorded:
//! streamed to the Audio Recorder's `GET /stream` until it answers the turn. Also the calls to
//! the Registration service.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use speech::audio::{Audio, load_wav, write_wav_16bit};
use tokio::sync::{Mutex, mpsc};
use tokio_tungstenite::tungstenite::Message;

use crate::{Language, LanguageChoice, MicConfig, MicError, service};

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
    Device(crate::device::Device),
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
    pub(crate) config: MicConfig,
    http: reqwest::Client,
    source: Mutex<AudioSource>,
    /// Under `--language auto`, the language of the first turn long enough to tell it: one
    /// group, one robot, so later turns (a one-word answer among them, whose detection is a
    /// guess) are transcribed in it.
    heard_language: std::sync::Mutex<Option<Language>>,
}

/// Words a turn needs before its detected language is kept for the turns after it.
const WORDS_TO_KEEP_A_LANGUAGE: usize = 3;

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

    /// The language the first piece was transcribed in; `None` when nothing was heard.
    pub fn language(&self) -> Option<Language> {
        serde_json::from_value(self.answer["pieces"][0]["language"].clone()).ok()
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
            heard_language: std::sync::Mutex::new(None),
        })
    }

    /// The language the next turn is transcribed in: the configured one, or under detection
    /// the one kept from an earlier turn (else still detected).
    pub fn turn_language(&self) -> LanguageChoice {
        match self.config.language {
            LanguageChoice::Detect { .. } => self
                .heard_language
                .lock()
                .ok()
                .and_then(|heard| *heard)
                .map_or(self.config.language, LanguageChoice::Given),
            given => given,
        }
    }

    /// Keeps the language of a turn that says enough, under detection, once.
    fn learn_language(&self, turn: &RecordedTurn) {
        if !matches!(self.config.language, LanguageChoice::Detect { .. })
            || turn.text().split_whitespace().count() < WORDS_TO_KEEP_A_LANGUAGE
        {
            return;
        }
        if let (Some(language), Ok(mut heard)) = (turn.language(), self.heard_language.lock())
            && heard.is_none()
        {
            tracing::info!(
                language = language.bcp47(),
                "language detected; kept for the next turns"
            );
            *heard = Some(language);
        }
    }

    fn stream_url(&self, rate: u32) -> String {
        let language = self.turn_language().tag();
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
        format!("{ws}/stream?rate={rate}&language={language}{extra}")
    }

    /// Records the next turn; `None` when the audio is used up. `finished` is told when the
    /// turn's final silence is seen.
    pub async fn record_turn(
        &self,
        finished: Option<mpsc::UnboundedSender<()>>,
    ) -> Result<Option<RecordedTurn>, MicError> {
        let turn = self.record_next_turn(finished).await?;
        if let Some(turn) = &turn {
            self.learn_language(turn);
        }
        Ok(turn)
    }

    async fn record_next_turn(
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
                let (rate, rx) = device.start().await.map_err(|e| service("microphone", e))?;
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
        mut rx: mpsc::UnboundedReceiver<crate::device::Delivery>,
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
                chunk = crate::device::next_block(&mut rx), if sending => {
                    match chunk.map_err(|e| service("microphone", e))? {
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

    pub(crate) async fn new_profile(&self) -> Result<String, MicError> {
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

    pub(crate) async fn patch_profile(&self, id: &str, patch: Value) -> Result<(), MicError> {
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

    /// Records and enrolls until the Registration service says the profile has enough speech,
    /// at most `enrollment_rounds` recordings (fewer when the audio is used up).
    pub(crate) async fn enroll(&self, id: &str) -> Result<Enrollment, MicError> {
        let mut outcome = Enrollment::default();
        for _ in 0..self.config.enrollment_rounds.max(1) {
            let Some(audio) = self.take_audio(self.config.enrollment_seconds).await? else {
                tracing::warn!("enrollment: the audio is used up");
                break;
            };
            outcome.rounds += 1;
            let (status, v) = self
                .registration_json(
                    self.http
                        .post(self.registration(&format!("/profiles/{id}/enrollment")))
                        .header("content-type", "audio/wav")
                        .body(write_wav_16bit(&audio)),
                )
                .await?;
            if status.is_success() {
                outcome.speech_seconds = v["speech_seconds"].as_f64().unwrap_or(0.0);
                outcome.enough = v["enough"].as_bool() == Some(true);
                tracing::debug!(
                    profile_id = id,
                    round = outcome.rounds,
                    speech_seconds = outcome.speech_seconds,
                    remaining_seconds = v["remaining_seconds"].as_f64(),
                    enough = outcome.enough,
                    "enrollment round"
                );
                if outcome.enough {
                    break;
                }
            } else if matches!(
                v["error"].as_str(),
                Some("no_speech" | "too_little_speech" | "too_noisy")
            ) {
                // Registration refused the recording (nothing stored): record another.
                tracing::info!(
                    error = ?v["error"].as_str(),
                    "enrollment recording refused; recording again"
                );
            } else {
                return Err(service(
                    "registration",
                    format!("enrollment answered {status}: {v}"),
                ));
            }
        }
        Ok(outcome)
    }
}

/// How an enrollment ended.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Enrollment {
    /// Recordings sent.
    pub rounds: usize,
    /// Speech seconds the profile holds (the Registration service's count).
    pub speech_seconds: f64,
    /// The service says it is enough to identify the speaker.
    pub enough: bool,
}
