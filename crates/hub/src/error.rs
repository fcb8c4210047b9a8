use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use dialogue_state::DialogueError;
use service_kit::ErrorBody;

/// Everything a Hub request can fail with, each mapped to one status and JSON error.
#[derive(Debug, thiserror::Error)]
pub enum HubError {
    #[error("the body is larger than {limit} bytes")]
    BodyTooLarge { limit: usize },
    #[error(
        "the body is not zlib-compressed data ({0}); send zlib, or plain JSON with Content-Type: application/json"
    )]
    NotZlib(String),
    #[error("the body is not valid UTF-8 JSON: {0}")]
    BadJson(String),
    #[error("{0}")]
    MissingOrInvalidField(String),
    #[error("{0}")]
    Dialogue(#[from] DialogueError),
    /// A 4xx from a service behind the Hub: the client's input was at fault.
    #[error("{detail}")]
    Rejected {
        status: StatusCode,
        error: String,
        detail: String,
    },
    /// A turn over one of the limits of [`crate::limits::TurnLimits`].
    #[error("{detail} (limit {limit})")]
    LimitExceeded { limit: &'static str, detail: String },
    #[error(
        "the conversation's state has grown to {bytes} bytes, over the {limit} the Hub accepts back; start a new session"
    )]
    StateTooLarge { bytes: usize, limit: usize },
    /// A session whose seal does not match: not opened by this client (or for another site).
    #[error(
        "session {0} was not opened by this client for this site (its seal does not match); start a new session with GET /CAIR_hub"
    )]
    SessionNotYours(String),
    /// A site over one of its session-log caps.
    #[error(
        "the site {site} already keeps {have} {what}, its limit ({limit}); old logs expire with --retention-days"
    )]
    SiteQuota {
        site: String,
        what: &'static str,
        have: u64,
        limit: u64,
    },
    #[error("the Dialogue Manager is unavailable: {0}")]
    DialogueManagerUnavailable(String),
    #[error("{0}")]
    NotFound(String),
    /// Our own fault; the detail is logged, never sent.
    #[error("internal error: {0}")]
    Internal(String),
}

impl HubError {
    pub fn status_code(&self) -> StatusCode {
        match self {
            Self::BodyTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::NotZlib(_) | Self::BadJson(_) => StatusCode::BAD_REQUEST,
            Self::MissingOrInvalidField(_) | Self::Dialogue(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::Rejected { status, .. } => *status,
            Self::LimitExceeded { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::StateTooLarge { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            Self::SessionNotYours(_) => StatusCode::FORBIDDEN,
            Self::SiteQuota { .. } => StatusCode::TOO_MANY_REQUESTS,
            Self::DialogueManagerUnavailable(_) => StatusCode::SERVICE_UNAVAILABLE,
            Self::NotFound(_) => StatusCode::NOT_FOUND,
            Self::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn name(&self) -> &str {
        match self {
            Self::BodyTooLarge { .. } => "body_too_large",
            Self::NotZlib(_) => "not_zlib",
            Self::BadJson(_) => "bad_json",
            Self::MissingOrInvalidField(_) => "invalid_request",
            Self::Dialogue(DialogueError::UnknownSpeaker(_)) => "unknown_speaker",
            Self::Dialogue(DialogueError::SizeMismatch { .. }) => "size_mismatch",
            Self::Dialogue(
                DialogueError::Xml(_)
                | DialogueError::WrongRoot(_)
                | DialogueError::UnexpectedElement { .. }
                | DialogueError::MissingProfileId { .. }
                | DialogueError::MissingSpeakingTime { .. },
            ) => "bad_turn_xml",
            Self::Dialogue(_) => "invalid_dialogue",
            Self::Rejected { error, .. } => error,
            Self::LimitExceeded { .. } => "turn_too_large",
            Self::StateTooLarge { .. } => "state_too_large",
            Self::SessionNotYours(_) => "session_not_yours",
            Self::SiteQuota { .. } => "site_quota_exceeded",
            Self::DialogueManagerUnavailable(_) => "dialogue_manager_unavailable",
            Self::NotFound(_) => "not_found",
            Self::Internal(_) => "internal_error",
        }
    }
}

impl IntoResponse for HubError {
    fn into_response(self) -> Response {
        let status = self.status_code();
        if status.is_server_error() {
            tracing::error!(error = %self, "request failed");
        } else {
            service_kit::log_rejection(status, self.name(), &self);
        }
        let detail = match &self {
            Self::Internal(_) => "the server failed; the error is in its log".to_owned(),
            other => other.to_string(),
        };
        service_kit::error_response(status, self.name(), detail)
    }
}

/// The error answers of starting a session, for the OpenAPI document.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description: the answers are built by `HubError`
pub(crate) enum StartErrors {
    #[response(
        status = 400,
        description = "`unknown_language`, `unknown_policy`, `not_zlib`, `bad_json`"
    )]
    BadRequest(ErrorBody),
    #[response(
        status = 422,
        description = "`invalid_policy_params`, `invalid_request`"
    )]
    Invalid(ErrorBody),
    #[response(
        status = 429,
        description = "`site_quota_exceeded`: the site is at its cap of session logs"
    )]
    Quota(ErrorBody),
    #[response(status = 503, description = "`dialogue_manager_unavailable`")]
    Unavailable(ErrorBody),
}

/// The error answers of a turn (compatible or JSON), for the OpenAPI document.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a description: the answers are built by `HubError`
pub(crate) enum TurnErrors {
    #[response(status = 400, description = "`not_zlib`, `bad_json`")]
    BadRequest(ErrorBody),
    #[response(
        status = 401,
        description = "`token_required`, `bad_token` (with `--auth` only)"
    )]
    Unauthorized(ErrorBody),
    #[response(
        status = 403,
        description = "`session_not_yours`: the session id's seal is another site's; `scope_required`"
    )]
    Forbidden(ErrorBody),
    #[response(status = 413, description = "`body_too_large`, `turn_too_large`")]
    TooLarge(ErrorBody),
    #[response(
        status = 422,
        description = "`invalid_request` or `invalid_json_fields` (missing fields), `bad_turn_xml`, `unknown_speaker`, `size_mismatch`, `state_too_large`, `invalid_dialogue`"
    )]
    Invalid(ErrorBody),
    #[response(status = 429, description = "`site_quota_exceeded`")]
    Quota(ErrorBody),
    #[response(status = 500, description = "`internal_error`")]
    Internal(ErrorBody),
    #[response(status = 503, description = "`dialogue_manager_unavailable`")]
    Unavailable(ErrorBody),
}
