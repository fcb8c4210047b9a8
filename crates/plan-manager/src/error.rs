//! The Plan Manager's errors and how they are answered.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use dialogue_state::UnknownLanguage;

/// Everything `POST /plan` can refuse. Malformed JSON, missing fields and wrong types
/// are answered by [`service_kit::Json`]'s rejection, with the same body shape.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    UnknownLanguage(#[from] UnknownLanguage),
    #[error("`utterances` is empty: a turn has at least one utterance")]
    NoUtterances,
    #[error(
        "`utterances[{0}].profile_id` is empty: give the speaker's id (the generic id when unknown)"
    )]
    EmptyProfileId(usize),
}

impl PlanError {
    /// The HTTP status of the answer.
    pub fn status_code(&self) -> StatusCode {
        match self {
            Self::UnknownLanguage(_) | Self::NoUtterances | Self::EmptyProfileId(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
        }
    }

    /// The stable name in the `error` field.
    pub fn name(&self) -> &'static str {
        match self {
            Self::UnknownLanguage(_) => "unknown_language",
            Self::NoUtterances => "no_utterances",
            Self::EmptyProfileId(_) => "empty_profile_id",
        }
    }
}

impl IntoResponse for PlanError {
    fn into_response(self) -> Response {
        tracing::debug!(error = %self, "plan request refused");
        service_kit::error_response(self.status_code(), self.name(), self.to_string())
    }
}
