//! The HTTP engine: a client of OpenAI's `POST /v1/audio/transcriptions` (multipart `file`,
//! `model`, `language`; answer `{"text": "..."}`), which OpenAI, local Whisper servers and
//! the `stt-server` crate all implement.

use std::time::Duration;

use reqwest::{Client, multipart};
use serde::Deserialize;
use speech::audio::{Audio, write_wav_16bit};

use crate::{HttpConfig, Language, LanguageChoice, SpeechToText, SttError, Transcript, audio};

/// Most bytes of an answer read: a transcript of 300 s of speech is a few kB, so anything near
/// this is not a transcription answer and must not be buffered without bound.
const MAX_ANSWER_BYTES: u64 = 1 << 20;
/// Characters of a non-2xx body kept in [`SttError::Status`].
const BODY_EXCERPT_CHARS: usize = 300;

/// Speech-to-text through an OpenAI-compatible server.
///
/// It drives reqwest's async client on a current-thread runtime of its own. reqwest's blocking
/// client would do the same on a hidden thread, but it panics when dropped inside async code (a
/// service's `main`); this runtime is shut down in the background on drop instead, so the engine
/// can be built and dropped anywhere. `transcribe` blocks, so async code calls it inside
/// `spawn_blocking`, like every engine.
pub struct HttpEngine {
    /// Always `Some` until `drop` takes it out to shut it down.
    runtime: Option<tokio::runtime::Runtime>,
    client: Client,
    url: String,
    model: String,
    api_key: Option<String>,
    timeout_secs: f64,
}

#[derive(Deserialize)]
struct Answer {
    text: String,
    /// What the server heard, in `verbose_json` answers (OpenAI: `"english"`; some servers a
    /// code such as `"en"`).
    #[serde(default)]
    language: Option<String>,
}

impl HttpEngine {
    /// Checks the configuration and builds the client; connects to nothing yet.
    pub fn new(config: &HttpConfig) -> Result<Self, SttError> {
        let base = reqwest::Url::parse(config.base_url.trim())
            .map_err(|e| SttError::Config(format!("base URL {:?}: {e}", config.base_url)))?;
        if !matches!(base.scheme(), "http" | "https") {
            return Err(SttError::Config(format!(
                "base URL {:?} is not http or https",
                config.base_url
            )));
        }
        if !(config.timeout_secs.is_finite() && config.timeout_secs > 0.0) {
            return Err(SttError::Config(format!(
                "timeout must be a positive number of seconds, not {}",
                config.timeout_secs
            )));
        }
        if config.model.trim().is_empty() {
            return Err(SttError::Config("the model name is empty".into()));
        }
        let client = Client::builder()
            .timeout(Duration::from_secs_f64(config.timeout_secs))
            .build()
            .map_err(|e| SttError::Config(format!("cannot build the HTTP client: {e}")))?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| SttError::Config(format!("cannot start the HTTP runtime: {e}")))?;
        Ok(Self {
            runtime: Some(runtime),
            client,
            url: format!(
                "{}/audio/transcriptions",
                base.as_str().trim_end_matches('/')
            ),
            model: config.model.clone(),
            api_key: config.api_key.clone().filter(|k| !k.is_empty()),
            timeout_secs: config.timeout_secs,
        })
    }

    /// The endpoint requests go to.
    pub fn url(&self) -> &str {
        &self.url
    }

    fn transport_error(&self, e: &reqwest::Error) -> SttError {
        if e.is_timeout() {
            SttError::Timeout {
                url: self.url.clone(),
                seconds: self.timeout_secs,
            }
        } else {
            // `{:#}`-like: reqwest's own message hides the cause (e.g. "connection refused").
            let mut reason = e.to_string();
            let mut source = std::error::Error::source(e);
            while let Some(s) = source {
                reason.push_str(": ");
                reason.push_str(&s.to_string());
                source = s.source();
            }
            SttError::Unreachable {
                url: self.url.clone(),
                reason,
            }
        }
    }
}

impl HttpEngine {
    /// One request: `language` given, or absent for the server to detect it (then asked as
    /// `verbose_json`, whose answer names the language heard).
    fn request(&self, audio: &Audio, language: Option<Language>) -> Result<Answer, SttError> {
        // 16 kHz is what the servers' models use; sending it instead of 44.1 kHz cuts the upload
        // by almost three.
        let wav = write_wav_16bit(&audio::to_engine_rate(audio)?);
        let file = multipart::Part::bytes(wav)
            .file_name("segment.wav")
            .mime_str("audio/wav")
            .map_err(|e| SttError::Config(e.to_string()))?;
        let mut form = multipart::Form::new()
            .part("file", file)
            .text("model", self.model.clone());
        form = match language {
            Some(language) => form
                .text("language", language.code())
                .text("response_format", "json"),
            None => form.text("response_format", "verbose_json"),
        };
        let mut request = self.client.post(&self.url).multipart(form);
        if let Some(key) = &self.api_key {
            request = request.bearer_auth(key);
        }
        let Some(runtime) = &self.runtime else {
            return Err(SttError::Config("the HTTP engine was shut down".into()));
        };
        let (status, body) = runtime.block_on(async {
            let mut response = request.send().await.map_err(|e| self.transport_error(&e))?;
            let status = response.status();
            let mut body = Vec::new();
            while let Some(chunk) = response
                .chunk()
                .await
                .map_err(|e| self.transport_error(&e))?
            {
                body.extend_from_slice(&chunk);
                if body.len() as u64 > MAX_ANSWER_BYTES {
                    return Err(SttError::BadResponse(format!(
                        "answer longer than {MAX_ANSWER_BYTES} bytes"
                    )));
                }
            }
            Ok::<_, SttError>((status, body))
        })?;
        if !status.is_success() {
            let text = String::from_utf8_lossy(&body);
            return Err(SttError::Status {
                status: status.as_u16(),
                body: text.chars().take(BODY_EXCERPT_CHARS).collect(),
            });
        }
        serde_json::from_slice(&body).map_err(|e| {
            let excerpt: String = String::from_utf8_lossy(&body).chars().take(80).collect();
            SttError::BadResponse(format!("expected {{\"text\": ...}}: {e} in {excerpt:?}"))
        })
    }
}

impl SpeechToText for HttpEngine {
    fn transcribe(&self, audio: &Audio, language: Language) -> Result<Transcript, SttError> {
        let answer = self.request(audio, Some(language))?;
        Ok(Transcript::from_raw(&answer.text, language))
    }

    /// Under [`LanguageChoice::Detect`] the server detects the language; one it names that
    /// is neither Italian nor English (or none) is reported as the fallback.
    fn transcribe_in(&self, audio: &Audio, choice: LanguageChoice) -> Result<Transcript, SttError> {
        let LanguageChoice::Detect { fallback } = choice else {
            return self.transcribe(audio, choice.fallback());
        };
        let answer = self.request(audio, None)?;
        let heard = answer
            .language
            .as_deref()
            .and_then(Language::from_tag)
            .unwrap_or(fallback);
        Ok(Transcript::from_raw(&answer.text, heard))
    }

    fn name(&self) -> &'static str {
        "http"
    }
}

impl Drop for HttpEngine {
    fn drop(&mut self) {
        // Unlike a plain drop, this does not block, so it is allowed inside async code.
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(url: &str) -> HttpConfig {
        HttpConfig {
            base_url: url.into(),
            ..HttpConfig::default()
        }
    }

    #[test]
    fn builds_the_endpoint_from_the_base_url() {
        let e = HttpEngine::new(&config("http://127.0.0.1:9000/v1/")).unwrap();
        assert_eq!(e.url(), "http://127.0.0.1:9000/v1/audio/transcriptions");
        let e = HttpEngine::new(&config("https://api.openai.com/v1")).unwrap();
        assert_eq!(e.url(), "https://api.openai.com/v1/audio/transcriptions");
    }

    #[test]
    fn refuses_bad_configuration() {
        for url in ["", "not a url", "ftp://host/v1", "127.0.0.1:80"] {
            assert!(
                matches!(HttpEngine::new(&config(url)), Err(SttError::Config(_))),
                "accepted {url:?}"
            );
        }
        for timeout in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let c = HttpConfig {
                timeout_secs: timeout,
                ..HttpConfig::default()
            };
            assert!(matches!(HttpEngine::new(&c), Err(SttError::Config(_))));
        }
        let c = HttpConfig {
            model: " ".into(),
            ..HttpConfig::default()
        };
        assert!(matches!(HttpEngine::new(&c), Err(SttError::Config(_))));
    }
}
