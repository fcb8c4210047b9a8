//! The Registration service: voice profiles, enrollment and identification, in SQLite.
//!
//! Owns the speakers' profiles (name, gender, age and the accumulated voice embedding of
//! `speech::identify`) in `<data-dir>/registration.sqlite3` ([`store`]) and the HTTP API over them
//! ([`api`]):
//!
//! | call | body | answer |
//! |---|---|---|
//! | `POST /profiles` | JSON `{name, gender: "f"\|"m"\|"nb", age?}` | `201` profile (with `profile_id`, UUID v4) |
//! | `GET /profiles` | none | `{"profiles": [profile...]}` |
//! | `GET /profiles/{id}` | none | profile: metadata and enrollment status, no voice data |
//! | `PATCH /profiles/{id}` | JSON `{name?, gender?, age?}` | profile |
//! | `POST /profiles/{id}/enrollment` | WAV | `{profile_id, received_seconds, added_seconds, estimated_snr_db, speech_seconds, remaining_seconds, enough, message}` |
//! | `DELETE /profiles/{id}` | none | `{"deleted": 1}`; the voice data is erased from the file |
//! | `DELETE /profiles` | none | `{"deleted": n}` |
//! | `POST /identify` | WAV | `{profile_id, confidence, score, threshold, speech_seconds, estimated_snr_db, ranking: [{profile_id, score}]}` |
//! | `GET /audit?profile_id=&limit=` | none | `{"audit": [{at, site, actor, action, profile_id, detail}]}` |
//! | `GET /health` | none | `{"status": "ok", ...}` |
//!
//! Errors are `{"error", "detail"}` JSON: 404 unknown profile, 413 body over the limit (16 MiB by
//! default), 422 bad audio naming the problem (not a WAV, empty, zero channels or rate, rate out
//! of range, truncated, too long, no speech), 422 bad fields. An enrollment upload with less than
//! 1 s of speech (`too_little_speech`) or an estimated SNR below 12 dB (`too_noisy`) is refused with
//! 422 and a `detail` asking for more speech or a quieter recording; nothing is stored, so a weak
//! profile is never made silently. A stored upload answers the speech kept (`added_seconds`), its
//! estimated SNR and, until 20 s are held, how much more to record (`message`).
//!
//! Sites: with an auth file (`auth`, `service_kit::auth`) every call needs a token, whose site's
//! profiles are the only ones it sees, changes or is identified against; scopes per route in
//! [`api::access`]. Every change is written to the audit log ([`store`]).
//!
//! The threshold depends on the segment's estimated SNR and length
//! (`speech::identify::IdentifierConfig::threshold_for`); `--threshold` sets the one for 30 dB and
//! cleaner and moves the others by as much (`IdentifierConfig::with_threshold`).
//!
//! `confidence` maps the best cosine score onto 0..1 so that the calibrated threshold lands on
//! 0.3, the value above which the original recorder accepted a speaker: `0.3 * score /
//! threshold` below it, `0.3 + 0.7 * (score - threshold) / (1 - threshold)` above. Below the
//! threshold the answer's `profile_id` is the generic speaker.

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use speech::encoder::{EncoderError, VoiceEncoder};
use speech::identify::{IdentifierConfig, SpeakerIdentifier};

pub mod api;
mod error;
pub mod store;

pub use error::{RegistrationError, StoreError};
pub use store::{Gender, ProfileRecord, Store};

/// The generic (unknown) speaker's id.
pub const GENERIC_SPEAKER: &str = "00000000-0000-0000-0000-000000000000";

/// Largest accepted request body by default (16 MiB: over 3 minutes of 44.1 kHz 16-bit mono).
pub const DEFAULT_MAX_BODY_BYTES: usize = 16 << 20;

/// How the service runs.
#[derive(Debug, Clone)]
pub struct RegistrationConfig {
    /// Directory of `registration.sqlite3`.
    pub data_dir: PathBuf,
    /// Voice encoder weights (`None`: `speech::encoder::default_model_path`).
    pub model_path: Option<PathBuf>,
    /// Identification parameters (threshold, enrollment length, ...).
    pub identifier: IdentifierConfig,
    /// Largest accepted request body.
    pub max_body_bytes: usize,
    /// The sites and their tokens; `None`: every caller is the local site.
    pub auth: Option<Arc<service_kit::auth::Auth>>,
}

impl RegistrationConfig {
    /// Defaults with the given data directory.
    pub fn new(data_dir: impl Into<PathBuf>) -> Self {
        Self {
            data_dir: data_dir.into(),
            model_path: None,
            identifier: IdentifierConfig::default(),
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
            auth: None,
        }
    }
}

/// Why the service could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The encoder weights are missing or invalid.
    #[error(transparent)]
    Encoder(#[from] EncoderError),
    /// The database could not be opened.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The service's shared state.
#[derive(Clone)]
pub struct AppState {
    /// The profile store.
    pub store: Arc<Store>,
    /// The loaded encoder and identification rules.
    pub identifier: Arc<SpeakerIdentifier>,
    /// The configuration.
    pub config: Arc<RegistrationConfig>,
}

impl AppState {
    /// Loads the encoder and opens the store.
    pub fn new(config: RegistrationConfig) -> Result<Self, StartError> {
        let encoder = VoiceEncoder::load(config.model_path.as_deref())?;
        let store = Store::open_dir(&config.data_dir)?;
        Ok(Self {
            store: Arc::new(store),
            identifier: Arc::new(SpeakerIdentifier::new(encoder, config.identifier)),
            config: Arc::new(config),
        })
    }
}

/// Reads an identification threshold flag: a cosine score, -1 to 1.
pub fn cosine_threshold(text: &str) -> Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(t) if (-1.0..=1.0).contains(&t) => Ok(t),
        _ => Err(format!("{text:?} is not a cosine score between -1 and 1")),
    }
}

/// The service's routes.
pub fn app(state: AppState) -> Router {
    let limit = state.config.max_body_bytes;
    let auth = state.config.auth.clone();
    let store = state.store.clone();
    let database = service_kit::ready::Check::new("database", move || {
        let store = store.clone();
        async move {
            tokio::task::spawn_blocking(move || store.check_writable())
                .await
                .map_err(|e| e.to_string())?
                .map_err(|e| e.to_string())
        }
    });
    let routes = service_kit::openapi::router()
        .merge(api::router())
        .merge(service_kit::health_router("registration"))
        .merge(service_kit::ready::ready_router(
            "registration",
            vec![database],
        ));
    let router = service_kit::openapi::serve_document(
        routes,
        "CAIR-rs Registration",
        "Voice profiles of a site's speakers: creation, enrollment, identification, deletion (biometric data), the audit log. With --auth, every route but /health, /ready and /openapi.json needs `Authorization: Bearer TOKEN` (or the /site/TOKEN path prefix) with the scope its description names.",
    )
    .layer(DefaultBodyLimit::max(limit))
    .with_state(state);
    service_kit::auth::require(router, auth, api::access)
}

/// Serves the service on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let listener = listener.into();
    tracing::info!(address = ?listener.local_addr().ok(), tls = listener.is_tls(), "registration listening");
    service_kit::serve(listener, app(state), shutdown).await
}

#[cfg(test)]
mod tests {
    use super::cosine_threshold;

    #[test]
    fn a_threshold_is_a_cosine_score() {
        assert_eq!(cosine_threshold(" 0.8 "), Ok(0.8));
        assert_eq!(cosine_threshold("-1"), Ok(-1.0));
        for bad in ["1.5", "-2", "NaN", "inf", "high", ""] {
            let err = cosine_threshold(bad).unwrap_err();
            assert!(err.contains("between -1 and 1"), "{bad}: {err}");
        }
    }
}
