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

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use dialogue_state::{Language, StatisticsConfig};
use tokio::net::TcpListener;

pub mod codec;
pub mod compat;
pub mod dashboard;
mod error;
pub mod json_api;
pub mod limits;
mod openapi;
pub mod session_log;
pub mod turn;
mod upstream;

pub use error::HubError;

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
}

impl AppState {
    pub fn new(config: HubConfig) -> Result<Self, reqwest::Error> {
        let http = reqwest::Client::builder()
            .timeout(config.upstream_timeout)
            .connect_timeout(config.upstream_timeout.min(Duration::from_secs(2)))
            .pool_max_idle_per_host(32)
            .tcp_nodelay(true)
            .build()?;
        Ok(Self {
            config: Arc::new(config),
            http,
            live: dashboard::LiveFeed::default(),
        })
    }
}

/// The Hub's routes.
pub fn app(state: AppState) -> Router {
    let limit = state.config.max_body_bytes;
    Router::new()
        .merge(compat::router())
        .merge(json_api::router())
        .merge(openapi::router())
        .merge(dashboard::router())
        .merge(service_kit::health_router("hub"))
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
}

/// Serves the Hub on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    tracing::info!(address = ?listener.local_addr().ok(), "hub listening");
    service_kit::serve(listener, app(state), shutdown).await
}
