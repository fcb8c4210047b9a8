//! The Audio Recorder service: cuts a turn's audio into speech segments, transcribes and
//! identifies each.
//!
//! Owns the recorder side of a dialogue turn: the segmenter rules of `shared/protocol.md`
//! (`speech::segmenter`), speech-to-text per segment (`speech-to-text`, in blocking tasks), the
//! speaker of each segment (asked of the Registration service over HTTP, `POST /identify`, so the
//! two stay separate services and the voice data stays in one place), the acceptance rule
//! (confidence above 0.3, else the generic speaker), the merge of consecutive pieces of one
//! speaker and the turn XML. It owns no audio device: `cair mic` records and calls it.
//!
//! | call | body | answer |
//! |---|---|---|
//! | `POST /turn?threshold=&pre_roll_chunks=&segment_end_silence=&max_segment=&turn_end_silence=&language=&min_confidence=` | WAV of one turn | [`turn::TurnAnswer`] |
//! | `GET /stream?rate=44100&...` (WebSocket) | binary frames of 16-bit little-endian mono PCM; text `{"event":"end"}` to flush | JSON messages, see [`stream`] |
//! | `GET /health` | none | `{"status": "ok", ..., "speech_to_text": {"engine": "whisper", "compute_type": "int8"}}` |
//!
//! `language` is `it-IT`, `en-US` or `auto` (Whisper transcribes whichever of the two is spoken;
//! each piece says which); without it, the service's default (`auto`; `cair serve --language`
//! pins it). Every other query parameter has the original recorder's default (adaptive threshold instead of the
//! fixed 40, see `speech::segmenter`). `POST /turn` treats the whole body as one turn: segments
//! after a turn-ending silence are kept in it. A turn with no speech (no segment, or nothing
//! recognised) answers `200` with `client_sentence: ""` and no pieces: no error, since silence is
//! a normal outcome of listening, and the caller decides whether to listen again.
//!
//! If the Registration service cannot be reached, every segment gets the generic speaker and the
//! answer's `warnings` says why: the conversation goes on without speaker identification.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use speech_to_text::{Language, LanguageChoice, SpeechToText};

mod error;
pub mod http;
pub mod stream;
pub mod turn;

pub use error::RecorderError;

/// Largest accepted WAV body by default (16 MiB: over 3 minutes of 44.1 kHz 16-bit mono).
pub const DEFAULT_MAX_BODY_BYTES: usize = 16 << 20;

/// Longest accepted turn by default: four maximal segments (a turn ends after 2 s of silence).
pub const DEFAULT_MAX_AUDIO_SECONDS: f64 = 120.0;

/// How the service runs.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// Base URL of the Registration service (`http://127.0.0.1:5003`).
    pub registration_url: String,
    /// Language of requests that name none (`language=auto` asks for detection).
    pub default_language: LanguageChoice,
    /// Largest accepted request body.
    pub max_body_bytes: usize,
    /// Longest accepted turn of `POST /turn`, in seconds of audio: a longer WAV is refused
    /// at once, before any speech-to-text work.
    pub max_audio_seconds: f64,
    /// The sites and their tokens; `None`: every caller is the local site. The caller's
    /// token is passed on to the Registration service, which identifies against that
    /// site's profiles only.
    pub auth: Option<Arc<service_kit::auth::Auth>>,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            registration_url: "http://127.0.0.1:5003".into(),
            default_language: LanguageChoice::Detect {
                fallback: Language::En,
            },
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
            max_audio_seconds: DEFAULT_MAX_AUDIO_SECONDS,
            auth: None,
        }
    }
}

/// The service's shared state.
#[derive(Clone)]
pub struct AppState {
    /// The configuration.
    pub config: Arc<RecorderConfig>,
    /// The speech-to-text engine.
    pub stt: Arc<dyn SpeechToText>,
    /// One connection pool for the Registration service.
    pub http: reqwest::Client,
}

impl AppState {
    /// State around an engine.
    pub fn new(config: RecorderConfig, stt: Arc<dyn SpeechToText>) -> Result<Self, reqwest::Error> {
        let http = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(2))
            .tcp_nodelay(true)
            .build()?;
        Ok(Self {
            config: Arc::new(config),
            stt,
            http,
        })
    }
}

/// The service's routes.
pub fn app(state: AppState) -> Router {
    let limit = state.config.max_body_bytes;
    let mut stt = serde_json::Map::new();
    stt.insert("engine".into(), state.stt.name().into());
    stt.insert("compute_type".into(), state.stt.compute_type().into());
    let mut details = serde_json::Map::new();
    details.insert("speech_to_text".into(), stt.into());
    let auth = state.config.auth.clone();
    let registration = service_kit::ready::Check::http_health(
        "registration",
        state.http.clone(),
        &state.config.registration_url,
    );
    let routes = service_kit::openapi::router()
        .merge(http::router())
        .merge(stream::router())
        .merge(service_kit::health_router_with("audio-recorder", details))
        .merge(service_kit::ready::ready_router(
            "audio-recorder",
            vec![registration],
        ));
    let router = service_kit::openapi::serve_document(
        routes,
        "CAIR-rs Audio Recorder",
        "A turn's audio segmented, transcribed and its speakers identified, answered as the turn the robot sends the Hub. With --auth, /turn and /stream need a token with the `robot` scope (`Authorization: Bearer TOKEN` or the /site/TOKEN path prefix).",
    )
    .layer(DefaultBodyLimit::max(limit))
    .with_state(state);
    service_kit::auth::require(router, auth, access)
}

/// Every route of the recorder is the robot's (`service_kit::auth`; `/health`, `/ready` and
/// `/openapi.json` are public in every service, `auth::KIT_ROUTES`).
pub fn access(_: &axum::http::Method, _: &str) -> service_kit::auth::Access {
    service_kit::auth::Access::Needs(service_kit::auth::Scope::Robot)
}

/// Serves the service on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let listener = listener.into();
    tracing::info!(address = ?listener.local_addr().ok(), tls = listener.is_tls(), "audio recorder listening");
    service_kit::serve(listener, app(state), shutdown).await
}
