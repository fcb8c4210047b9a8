//! The Hub: the robot client's entry point.
//!
//! It owns the client-facing APIs and nothing of the dialogue itself:
//! - the compatible API of `shared/protocol.md` (`GET /CAIR_hub`, `GET /CAIR_hub/start`,
//!   `PUT /CAIR_hub` with zlib-compressed JSON), for the 2023 multi-party client, thin
//!   clients and CAIR's single-user clients ([`compat`]);
//! - our own JSON API, described at `GET /openapi.json` ([`json_api`]);
//! - the fan-out of each turn to the Dialogue Manager and the Plan Manager, concurrently,
//!   and the merge of their answers ([`turn`]);
//! - the statistics update for clients that do not count turns themselves, and the
//!   `average_topic_distance` update for every client.
//!
//! The Dialogue Manager is required (without it the client gets a 503 JSON error); the
//! Plan Manager is not (without it the dialogue still answers, with no plan).
//!
//! Sites: with an auth file every route but `/health`, `/openapi.json` and the dashboard's
//! static files needs a token ([`access`]); a session belongs to the site that opened it
//! (sealed, [`session_log`]), its log is in that site's folder, and the dashboard shows
//! and the Registration service answers only that site's data.

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use dialogue_state::{Language, StatisticsConfig};

pub mod codec;
pub mod compat;
pub mod dashboard;
mod error;
pub mod json_api;
pub mod limits;
pub mod session_log;
mod site_args;
pub mod turn;
mod upstream;

pub use error::HubError;
pub use site_args::SiteArgs;

/// How the Hub runs.
#[derive(Debug, Clone)]
pub struct HubConfig {
    /// Base URL of the Dialogue Manager (`http://127.0.0.1:5001`).
    pub dialogue_manager_url: String,
    /// Base URL of the Plan Manager (`http://127.0.0.1:5002`).
    pub plan_manager_url: String,
    /// The language of a session whose client names none (until its words say otherwise).
    pub default_language: Language,
    /// Whether a session whose client names no language may follow its first turns' words
    /// (false when the operator set the language explicitly).
    pub detect_language: bool,
    /// The policy of a session that names none (`None`: the Dialogue Manager's default).
    pub default_policy: Option<String>,
    /// How long one call to a service behind the Hub may take.
    pub upstream_timeout: Duration,
    /// Largest accepted request body, as sent (compressed).
    pub max_body_bytes: usize,
    /// Largest accepted request body once inflated.
    pub max_inflated_bytes: usize,
    /// The statistics rules for clients whose turns the Hub counts.
    pub statistics: StatisticsConfig,
    /// Where session logs go (one JSON Lines file per session); `None` turns logging off.
    pub session_log_dir: Option<PathBuf>,
    /// Speakers, pieces, words and state size of a turn.
    pub limits: limits::TurnLimits,
    /// The Registration service, whose profiles give the dashboard names and enrolment.
    pub registration_url: Option<String>,
    /// The sites and their tokens; `None`: every caller is the local site.
    pub auth: Option<Arc<service_kit::auth::Auth>>,
    /// Each site's session-log caps (a site of the auth file may set its own).
    pub site_limits: session_log::SiteLimits,
    /// Session logs older than this are deleted ([`retention`]); `None`: kept.
    pub retention: Option<Duration>,
}

impl HubConfig {
    /// The caps of `site`: the auth file's own values, else the defaults.
    pub fn limits_of(&self, site: &str) -> session_log::SiteLimits {
        let own = self.auth.as_ref().and_then(|a| a.site(site));
        session_log::SiteLimits {
            max_sessions: own
                .and_then(|s| s.max_sessions)
                .unwrap_or(self.site_limits.max_sessions),
            max_log_bytes: own
                .and_then(|s| s.max_log_bytes)
                .unwrap_or(self.site_limits.max_log_bytes),
        }
    }
}

impl Default for HubConfig {
    fn default() -> Self {
        Self {
            dialogue_manager_url: "http://127.0.0.1:5001".into(),
            plan_manager_url: "http://127.0.0.1:5002".into(),
            default_language: Language::It,
            detect_language: true,
            default_policy: None,
            upstream_timeout: Duration::from_secs(10),
            max_body_bytes: 1 << 20,
            max_inflated_bytes: 8 << 20,
            statistics: StatisticsConfig::default(),
            session_log_dir: None,
            limits: limits::TurnLimits::default(),
            registration_url: None,
            auth: None,
            site_limits: session_log::SiteLimits::default(),
            retention: None,
        }
    }
}

/// The Hub's shared state: configuration and one HTTP client for all upstream calls.
#[derive(Clone)]
pub struct AppState {
    pub config: Arc<HubConfig>,
    /// One connection pool for every call to the services behind the Hub.
    pub http: reqwest::Client,
    /// Turns as they happen, for the dashboard.
    pub live: dashboard::LiveFeed,
    /// Seals session ids (kept beside the logs, so sessions outlive a restart).
    pub session_key: Arc<session_log::SessionKey>,
    /// Each site's session-log usage, for the caps.
    pub usage: Arc<session_log::Usage>,
}

/// Why the Hub cannot start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot build the HTTP client: {0}")]
    Http(#[from] reqwest::Error),
    #[error("cannot read or create the session key: {0}")]
    SessionKey(#[from] std::io::Error),
}

impl AppState {
    pub fn new(config: HubConfig) -> Result<Self, StartError> {
        let http = reqwest::Client::builder()
            .timeout(config.upstream_timeout)
            .connect_timeout(config.upstream_timeout.min(Duration::from_secs(2)))
            .pool_max_idle_per_host(32)
            .tcp_nodelay(true)
            .build()?;
        let session_key = match &config.session_log_dir {
            Some(dir) => session_log::SessionKey::load_or_create(dir)?,
            None => session_log::SessionKey::random(),
        };
        Ok(Self {
            config: Arc::new(config),
            http,
            live: dashboard::LiveFeed::default(),
            session_key: Arc::new(session_key),
            usage: Arc::default(),
        })
    }

    /// The folder of a site's session logs, when logs are on.
    pub fn log_dir(&self, site: &str) -> Option<PathBuf> {
        self.config
            .session_log_dir
            .as_deref()
            .map(|base| session_log::site_dir(base, site))
    }
}

/// Which scope each route needs (`service_kit::auth`): the robot's compatible endpoints
/// and the JSON API need `robot`; the dashboard's data (session logs, names) `admin`;
/// health, the API description and the dashboard's static files nothing. Anything else
/// needs `admin`.
pub fn access(_: &axum::http::Method, path: &str) -> service_kit::auth::Access {
    use service_kit::auth::{Access, Scope};
    match path {
        // `/health`, `/ready` and `/openapi.json` are public in every service
        // (`service_kit::auth::KIT_ROUTES`).
        "/dashboard" | "/dashboard/app.js" | "/dashboard/style.css" => Access::Public,
        "/CAIR_hub" | "/CAIR_hub/start" => Access::Needs(Scope::Robot),
        p if p.starts_with("/api/v1/") => Access::Needs(Scope::Robot),
        _ => Access::Needs(Scope::Admin),
    }
}

/// Deletes the session logs older than the configured retention, now and every hour,
/// until `shutdown` resolves; nothing when no retention or no logs are configured.
pub async fn retention(state: AppState, shutdown: impl Future<Output = ()>) {
    let (Some(max_age), Some(dir)) = (state.config.retention, state.config.session_log_dir.clone())
    else {
        return;
    };
    tokio::pin!(shutdown);
    loop {
        let swept = {
            let dir = dir.clone();
            tokio::task::spawn_blocking(move || session_log::sweep(&dir, max_age)).await
        };
        match swept {
            Ok(Ok(0)) => {}
            Ok(Ok(n)) => {
                state.usage.forget();
                tracing::info!(deleted = n, "session logs past the retention deleted");
            }
            Ok(Err(error)) => tracing::error!(%error, "retention sweep failed"),
            Err(error) => tracing::error!(%error, "retention task failed"),
        }
        tokio::select! {
            () = &mut shutdown => return,
            () = tokio::time::sleep(Duration::from_secs(3600)) => {}
        }
    }
}

/// The description of the Hub's OpenAPI document.
const DESCRIPTION: &str = "The robot client's entry point. The compatible API (/CAIR_hub) takes zlib-compressed JSON exactly as the existing CAIR clients send it (plain JSON with Content-Type: application/json also works); the /api/v1 API takes plain JSON. With --auth, routes need `Authorization: Bearer TOKEN` or the /site/TOKEN path prefix (for robot clients, whose configuration holds only an address) with the scope their description names; /health, /ready, /openapi.json and the dashboard's page are public.";

/// The Hub's routes.
pub fn app(state: AppState) -> Router {
    let limit = state.config.max_body_bytes;
    let auth = state.config.auth.clone();
    let http = state.http.clone();
    let config = &state.config;
    let mut checks = vec![
        service_kit::ready::Check::http_health(
            "dialogue_manager",
            http.clone(),
            &config.dialogue_manager_url,
        ),
        // Turns go on without plans (no robot actions) and without Registration (the
        // dashboard shows ids for names): reported, not required.
        service_kit::ready::Check::http_health(
            "plan_manager",
            http.clone(),
            &config.plan_manager_url,
        )
        .optional(),
    ];
    if let Some(url) = &config.registration_url {
        checks.push(service_kit::ready::Check::http_health("registration", http, url).optional());
    }
    let routes = service_kit::openapi::router()
        .merge(compat::router())
        .merge(json_api::router())
        .merge(dashboard::router())
        .merge(service_kit::health_router("hub"))
        .merge(service_kit::ready::ready_router("hub", checks));
    let router = service_kit::openapi::serve_document(routes, "CAIR-rs Hub", DESCRIPTION)
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state);
    service_kit::auth::require(router, auth, access)
}

/// Serves the Hub on an already-bound listener until `shutdown` resolves; a `req_type` 1 gets
/// the whole turn (the main port).
pub async fn run(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    run_with(listener, state, compat::ReplyMode::WholeTurn, shutdown).await
}

/// The same, with what a `req_type` 1 gets on this listener (`ReplyThenRest` on the 2024
/// client's `openai` port, 5005).
pub async fn run_with(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    mode: compat::ReplyMode,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let listener = listener.into();
    tracing::info!(address = ?listener.local_addr().ok(), tls = listener.is_tls(), ?mode, "hub listening");
    service_kit::serve(listener, app(state).layer(axum::Extension(mode)), shutdown).await
}
