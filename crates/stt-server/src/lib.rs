//! An OpenAI-compatible `POST /v1/audio/transcriptions` endpoint on top of any
//! [`speech_to_text`] engine, so that one machine's offline engine serves several Audio
//! Recorders (their `--stt-engine http`) or any OpenAI client. The `stt-server` binary serves it;
//! `stt-bench` measures every engine, the `http` one through this router.
//!
//! Errors answer in OpenAI's shape, `{"error": {"message", "type", "param", "code"}}`, rather than
//! the house `{"error", "detail"}`, because the clients of this endpoint are OpenAI clients.

use std::sync::Arc;

use axum::Router;
use axum::extract::multipart::MultipartRejection;
use axum::extract::{DefaultBodyLimit, Multipart, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use service_kit::openapi::routes;

use speech_to_text::{Language, LanguageChoice, SpeechToText, StopOnDrop, SttError};

/// The route, as OpenAI names it.
pub const TRANSCRIPTIONS_PATH: &str = "/v1/audio/transcriptions";

/// OpenAI's own upload limit: 25 MB, about 4.5 minutes of 44.1 kHz 16-bit mono.
const MAX_UPLOAD_BYTES: usize = 25 * 1024 * 1024;

/// A router serving [`TRANSCRIPTIONS_PATH`] with `engine`, and `/health`, `/ready` and
/// `/openapi.json`.
///
/// Multipart fields: `file` (a WAV, required), `language` (`en`, `it`, `en-US`, ..., or `auto`;
/// when absent or `auto` the engine detects Italian or English, English when it cannot tell),
/// `response_format` (`json`, the default, `text`, or `verbose_json`, which adds the language
/// heard as OpenAI names it: `"italian"`, `"english"`); `model`, `prompt`, `temperature` and
/// any other field are accepted and ignored. The answer is `{"text": "..."}` with the
/// normalised transcript.
pub fn openai_compatible_router(engine: Arc<dyn SpeechToText>) -> Router {
    let mut details = serde_json::Map::new();
    details.insert("engine".into(), engine.name().into());
    details.insert("compute_type".into(), engine.compute_type().into());
    let routes = service_kit::openapi::router()
        .routes(routes!(transcribe))
        .merge(service_kit::health_router_with("stt-server", details))
        // The engine is loaded before the router exists: ready once it answers.
        .merge(service_kit::ready::ready_router("stt-server", Vec::new()));
    service_kit::openapi::serve_document(
        routes,
        "CAIR-rs speech-to-text server",
        "OpenAI's POST /v1/audio/transcriptions on an offline engine (Whisper, pocketsphinx). Errors answer in OpenAI's shape, {\"error\": {\"message\", \"type\", \"param\", \"code\"}}.",
    )
    .layer(DefaultBodyLimit::max(MAX_UPLOAD_BYTES))
    .with_state(engine)
}

/// An error answer.
struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    fn bad_request(message: impl Into<String>) -> Self {
        Self {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
        }
    }
}

impl From<SttError> for ApiError {
    fn from(e: SttError) -> Self {
        match e {
            SttError::Stopped => {
                // Nobody reads this answer: the client has gone.
                tracing::info!("transcription stopped: the client went away");
                Self {
                    status: StatusCode::from_u16(499).unwrap_or(StatusCode::BAD_REQUEST),
                    message: "the client closed the request".into(),
                }
            }
            SttError::UnsupportedLanguage(_)
            | SttError::ModelMissing { .. }
            | SttError::InvalidAudio(_)
            | SttError::Wav(_) => Self::bad_request(e.to_string()),
            other => {
                // The engine's own failure: logged, its text kept from the client.
                tracing::error!(error = %other, "transcription failed");
                Self {
                    status: StatusCode::INTERNAL_SERVER_ERROR,
                    message: "transcription failed".into(),
                }
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let kind = if self.status.is_client_error() {
            "invalid_request_error"
        } else {
            "server_error"
        };
        let body = OpenAiError {
            error: OpenAiErrorDetail {
                message: self.message,
                r#type: kind,
                param: None,
                code: None,
            },
        };
        (self.status, axum::Json(body)).into_response()
    }
}

/// OpenAI's error shape.
#[derive(serde::Serialize, utoipa::ToSchema)]
struct OpenAiError {
    error: OpenAiErrorDetail,
}

#[derive(serde::Serialize, utoipa::ToSchema)]
struct OpenAiErrorDetail {
    message: String,
    /// `invalid_request_error` or `server_error`.
    r#type: &'static str,
    param: Option<String>,
    code: Option<String>,
}

/// The multipart form of a transcription request.
#[derive(utoipa::ToSchema)]
#[allow(dead_code)]
struct TranscriptionForm {
    /// A WAV recording.
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
    /// `it`, `en`, `it-IT`, ..., or `auto` (the default: the engine detects it).
    language: Option<String>,
    /// `json` (default), `text` or `verbose_json`.
    response_format: Option<String>,
    /// Accepted and ignored (the server has one model).
    model: Option<String>,
}

/// A `json` or `verbose_json` answer.
#[derive(serde::Serialize, utoipa::ToSchema)]
struct TranscriptionAnswer {
    /// The normalised transcript (lower case, no punctuation).
    text: String,
    /// `verbose_json` only: the language transcribed, as OpenAI names it (`italian`, `english`).
    #[serde(skip_serializing_if = "Option::is_none")]
    language: Option<String>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Json,
    Text,
    VerboseJson,
}

/// Transcribes a WAV recording, as OpenAI's endpoint does.
#[utoipa::path(post, path = "/v1/audio/transcriptions", tag = "transcription",
    request_body(content = TranscriptionForm, content_type = "multipart/form-data"),
    responses(
        (status = 200, description = "The transcript (`text/plain` under `response_format=text`)", body = TranscriptionAnswer),
        (status = 400, description = "Not multipart, no `file`, not a WAV, an unsupported language or format", body = OpenAiError),
        (status = 413, description = "Over 25 MB", body = OpenAiError),
        (status = 499, description = "The client closed the request (logged only)", body = OpenAiError),
        (status = 500, description = "The engine failed", body = OpenAiError)))]
async fn transcribe(
    State(engine): State<Arc<dyn SpeechToText>>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    let mut multipart = multipart.map_err(|e| ApiError::bad_request(e.body_text()))?;
    let mut file = None;
    // As OpenAI's API: no `language` field, the engine detects it.
    let mut language = LanguageChoice::Detect {
        fallback: Language::En,
    };
    let mut format = Format::Json;
    while let Some(field) = multipart.next_field().await.map_err(|e| ApiError {
        status: e.status(),
        message: format!("malformed multipart body: {}", e.body_text()),
    })? {
        let name = field.name().unwrap_or_default().to_owned();
        // 413 for a field over the upload limit, as documented; 400 for the rest.
        let read_error = |e: axum::extract::multipart::MultipartError| ApiError {
            status: e.status(),
            message: format!("cannot read field {name:?}: {}", e.body_text()),
        };
        match name.as_str() {
            "file" => file = Some(field.bytes().await.map_err(read_error)?),
            "language" => {
                let text = field.text().await.map_err(read_error)?;
                language = LanguageChoice::parse(&text, Language::En).map_err(SttError::from)?;
            }
            "response_format" => {
                format = match field.text().await.map_err(read_error)?.trim() {
                    "json" | "" => Format::Json,
                    "text" => Format::Text,
                    "verbose_json" => Format::VerboseJson,
                    other => {
                        return Err(ApiError::bad_request(format!(
                            "response_format {other:?} is not supported (json, text or verbose_json)"
                        )));
                    }
                }
            }
            // Drained so that the next field can be read.
            _ => drop(field.bytes().await.map_err(read_error)?),
        }
    }
    let file =
        file.ok_or_else(|| ApiError::bad_request("the multipart field `file` is missing"))?;
    let audio = speech::audio::load_wav(&file).map_err(SttError::from)?;
    // Dropped with this future when the client disconnects: the engine then stops.
    let client_gone = StopOnDrop::default();
    let stop = client_gone.flag();
    let transcript =
        tokio::task::spawn_blocking(move || engine.transcribe_until(&audio, language, &stop))
            .await
            .map_err(|e| {
                tracing::error!(error = %e, "transcription task failed");
                ApiError {
                    status: StatusCode::INTERNAL_SERVER_ERROR,
                    message: "transcription failed".into(),
                }
            })??;
    Ok(match format {
        Format::Text => transcript.text.into_response(),
        Format::Json | Format::VerboseJson => axum::Json(TranscriptionAnswer {
            language: (format == Format::VerboseJson)
                .then(|| transcript.language.english_name().to_lowercase()),
            text: transcript.text,
        })
        .into_response(),
    })
}
