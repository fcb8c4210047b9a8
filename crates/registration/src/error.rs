use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// Why the profile store failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite itself failed (I/O, a locked or corrupt file, ...).
    #[error("profile database error: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// The database file's directory could not be created.
    #[error("cannot create the data directory {path}: {source}")]
    DataDir {
        /// The directory.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A stored row does not hold what this service writes.
    #[error("stored profile {id} is corrupt: {reason}")]
    Corrupt {
        /// The profile.
        id: String,
        /// What is wrong.
        reason: String,
    },
    /// The database file was deleted or replaced while the service ran: nothing written now
    /// would survive a restart.
    #[error(
        "the profile database {path} was deleted or replaced while the service ran; restart it"
    )]
    FileGone {
        /// The database file.
        path: String,
    },
    /// A thread panicked while holding the connection.
    #[error("the profile database connection was poisoned by a panic")]
    Poisoned,
    /// The database was written by a newer version of this service.
    #[error("the profile database has schema version {found}, this service knows up to {known}")]
    SchemaVersion {
        /// Version in the file.
        found: i64,
        /// Newest version this code knows.
        known: i64,
    },
}

/// Everything a Registration request can fail with, each mapped to one status and JSON error.
#[derive(Debug, thiserror::Error)]
pub enum RegistrationError {
    /// The path's id is not a UUID.
    #[error("{0:?} is not a profile id (a UUID)")]
    BadProfileId(String),
    /// No profile has this id.
    #[error("no profile {0}")]
    UnknownProfile(String),
    /// A request field is missing or out of range.
    #[error("{0}")]
    InvalidField(String),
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
    /// The audio decoded but holds no speech once silence is trimmed.
    #[error("the audio holds no speech once silence is trimmed ({seconds:.2} s of audio)")]
    NoSpeech {
        /// Duration of the decoded audio.
        seconds: f64,
    },
    /// The upload is unusable for enrollment (too little speech, too noisy); nothing was stored.
    #[error("{0}")]
    Refused(speech::identify::EnrollmentRefused),
    /// Concurrent enrollments of one profile kept colliding.
    #[error("profile {0} is being enrolled by another request; retry")]
    Busy(String),
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A blocking task panicked or was cancelled.
    #[error("internal task failed: {0}")]
    Task(String),
}

impl service_kit::ServiceError for RegistrationError {
    fn status_code(&self) -> StatusCode {
        match self {
            Self::BadProfileId(_) | Self::InvalidField(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::UnknownProfile(_) => StatusCode::NOT_FOUND,
            Self::Body { status, .. } => *status,
            Self::BadAudio(_) | Self::NoSpeech { .. } | Self::Refused(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            Self::Busy(_) => StatusCode::CONFLICT,
            Self::Store(_) | Self::Task(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn name(&self) -> &str {
        match self {
            Self::BadProfileId(_) => "bad_profile_id",
            Self::UnknownProfile(_) => "unknown_profile",
            Self::InvalidField(_) => "invalid_request",
            Self::Body { status, .. } => service_kit::body_error_name(*status),
            Self::BadAudio(e) => e.code(),
            Self::NoSpeech { .. } => "no_speech",
            Self::Refused(speech::identify::EnrollmentRefused::TooLittleSpeech { .. }) => {
                "too_little_speech"
            }
            Self::Refused(speech::identify::EnrollmentRefused::TooNoisy { .. }) => "too_noisy",
            Self::Busy(_) => "busy",
            Self::Store(_) => "store_error",
            Self::Task(_) => "internal_error",
        }
    }
}

impl IntoResponse for RegistrationError {
    fn into_response(self) -> Response {
        service_kit::service_error_response(&self)
    }
}
