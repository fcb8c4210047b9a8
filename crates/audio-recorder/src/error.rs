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
    /// A blocking task panicked or was cancelled.
    #[error("internal task failed: {0}")]
    Task(String),
}

impl From<speech_to_text::SttError> for RecorderError {
    fn from(e: speech_to_text::SttError) -> Self {
        use speech_to_text::SttError as S;
        match e {
            S::UnsupportedLanguage(_) | S::ModelMissing { .. } => Self::SttUnavailable(e),
            other => Self::Stt(other),
        }
    }
}

impl RecorderError {
    /// The HTTP status of the error.
    pub fn status_code(&self) -> StatusCode {
        match self {
            Self::InvalidParameter(_) | Self::BadAudio(_) | Self::SttUnavailable(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            Self::Body { status, .. } => *status,
            Self::Stt(_) => StatusCode::BAD_GATEWAY,
            Self::Task(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// A short, stable name of the problem.
    pub fn name(&self) -> &'static str {
        use speech::audio::AudioError as A;
        match self {
            Self::InvalidParameter(_) => "invalid_parameter",
            Self::Body { status, .. } if *status == StatusCode::PAYLOAD_TOO_LARGE => {
                "body_too_large"
            }
            Self::Body { .. } => "bad_body",
            Self::BadAudio(A::NotWav(_)) => "not_wav",
            Self::BadAudio(A::Unsupported(_)) => "unsupported_wav",
            Self::BadAudio(A::ZeroChannels) => "zero_channels",
            Self::BadAudio(A::ZeroSampleRate) => "zero_sample_rate",
            Self::BadAudio(A::SampleRateOutOfRange { .. }) => "sample_rate_out_of_range",
            Self::BadAudio(A::Empty) => "empty_audio",
            Self::BadAudio(A::Truncated { .. }) => "truncated_wav",
            Self::BadAudio(A::TooLong { .. }) => "audio_too_long",
            Self::BadAudio(A::Decode(_)) => "bad_wav_samples",
            Self::SttUnavailable(_) => "language_unavailable",
            Self::Stt(_) => "speech_to_text_failed",
            Self::Task(_) => "internal_error",
        }
    }
}

impl IntoResponse for RecorderError {
    fn into_response(self) -> Response {
        let status = self.status_code();
        if status.is_server_error() {
            tracing::error!(error = %self, "request failed");
        } else {
            tracing::info!(error = %self, "request rejected");
        }
        service_kit::error_response(status, self.name(), self.to_string())
    }
}
