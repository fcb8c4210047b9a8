//! The Dialogue Manager service: chooses the robot's next sentence from the ontology and
//! whom to address, by the session's policy.
//!
//! - [`engine`]: the dialogue logic, pure (no I/O): topic, reply, question, addressing.
//! - this module: the thin HTTP layer (`POST /start`, `POST /turn`, `GET /health`),
//!   called by the Hub with the contracts of `service_api::dialogue`.

use std::future::Future;
use std::sync::Arc;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::post;
use service_api::dialogue::{StartRequest, StartResponse, TurnRequest, TurnResponse};
use service_kit::Json;
use tokio::net::TcpListener;

pub mod engine;

pub use engine::{DialogueEngine, EngineError};

/// The Dialogue Manager's shared state.
#[derive(Clone)]
pub struct AppState {
    /// Read-only: the ontology and the policy configuration.
    pub engine: Arc<DialogueEngine>,
}

impl IntoResponse for EngineError {
    fn into_response(self) -> Response {
        let (status, name) = match &self {
            EngineError::UnknownLanguage(_) => (StatusCode::BAD_REQUEST, "unknown_language"),
            EngineError::Policy(policies::PolicyError::UnknownPolicy(_)) => {
                (StatusCode::BAD_REQUEST, "unknown_policy")
            }
            EngineError::Policy(_) => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_policy_input"),
            EngineError::Dialogue(_) => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_dialogue"),
            EngineError::InvalidState(_) => {
                (StatusCode::UNPROCESSABLE_ENTITY, "invalid_dialogue_state")
            }
            EngineError::EmptyTurn => (StatusCode::UNPROCESSABLE_ENTITY, "empty_turn"),
        };
        tracing::info!(error = %self, "request rejected");
        service_kit::error_response(status, name, self.to_string())
    }
}

async fn start(
    State(state): State<AppState>,
    Json(request): Json<StartRequest>,
) -> Result<Json<StartResponse>, EngineError> {
    // A session without a seed gets a random one: its choices are then not reproducible,
    // which is what a live session wants.
    let seed = request.seed.unwrap_or_else(rand::random);
    Ok(Json(state.engine.start(
        &request.language,
        request.policy.as_deref(),
        seed,
    )?))
}

async fn turn(
    State(state): State<AppState>,
    Json(request): Json<TurnRequest>,
) -> Result<Json<TurnResponse>, EngineError> {
    Ok(Json(state.engine.turn(request)?))
}

/// The Dialogue Manager's routes.
pub fn app(state: AppState) -> Router {
    Router::new()
        .route("/start", post(start))
        .route("/turn", post(turn))
        .merge(service_kit::health_router("dialogue-manager"))
        .layer(DefaultBodyLimit::max(8 << 20))
        .with_state(state)
}

/// Serves the Dialogue Manager on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    tracing::info!(address = ?listener.local_addr().ok(), "dialogue manager listening");
    service_kit::serve(listener, app(state), shutdown).await
}
