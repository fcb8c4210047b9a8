use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// Everything an Audio Recorder request can fail with, each mapped to one status and JSON error.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// A query parameter is malformed or out of range.
    #[error("{0}")]
    InvalidParameter(String),
    /// The body could not be read (too large, connection cut).
    #[error("{detail}")]
    Body {
        /// The status axum chose (413 when over the limit).
        status: StatusCode,
        /// What went wrong.
        detail: String,
    },
    /// The body is not a WAV file we decode.
    #[error("{0}")]
    BadAudio(#[from] speech::audio::AudioError),
    /// Speech-to-text cannot serve the request (unknown language, no model for it).
    #[error("{0}")]
    SttUnavailable(speech_to_text::SttError),
    /// Speech-to-text failed on a segment.
    #[error("speech-to-text failed: {0}")]
    Stt(speech_to_text::SttError),
    /// The request's client went away; its work was stopped (nobody reads this answer).
    #[error("the client went away")]
    ClientGone,
    /// A blocking task panicked or was cancelled.
    #[error("internal task failed: {0}")]
    Task(String),
}

/// nginx's "client closed request": not an error of the service.
const CLIENT_CLOSED_REQUEST: u16 = 499;

impl From<speech_to_text::SttError> for RecorderError {
    fn from(e: speech_to_text::SttError) -> Self {
        use speech_to_text::SttError as S;
        match e {
            S::UnsupportedLanguage(_) | S::ModelMissing { .. } => Self::SttUnavailable(e),
            S::Stopped => Self::ClientGone,
            other => Self::Stt(other),
        }
    }
}

impl service_kit::ServiceError for RecorderError {
    fn status_code(&self) -> StatusCode {
        match self {
            Self::InvalidParameter(_) | Self::BadAudio(_) | Self::SttUnavailable(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            Self::Body { status, .. } => *status,
            Self::Stt(_) => StatusCode::BAD_GATEWAY,
            Self::ClientGone => {
                StatusCode::from_u16(CLIENT_CLOSED_REQUEST).unwrap_or(StatusCode::BAD_REQUEST)
            }
            Self::Task(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn name(&self) -> &str {
        match self {
            Self::InvalidParameter(_) => "invalid_parameter",
            Self::Body { status, .. } => service_kit::body_error_name(*status),
            Self::BadAudio(e) => e.code(),
            Self::SttUnavailable(_) => "language_unavailable",
            Self::Stt(_) => "speech_to_text_failed",
            Self::ClientGone => "client_gone",
            Self::Task(_) => "internal_error",
        }
    }
}

impl IntoResponse for RecorderError {
    fn into_response(self) -> Response {
        service_kit::service_error_response(&self)
    }
}
