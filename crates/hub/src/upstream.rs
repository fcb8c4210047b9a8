//! Calls to the services behind the Hub.

use reqwest::StatusCode;
use serde::Serialize;
use serde::de::DeserializeOwned;
use service_api::dialogue::{
    ContinueRequest, ContinueResponse, StartRequest, StartResponse, TurnRequest, TurnResponse,
};
use service_api::plan::{PlanRequest, PlanResponse};
use service_kit::ErrorBody;

use crate::{AppState, HubError};

/// What went wrong calling a service: its own 4xx verdict on our input, or that it is
/// not usable (down, timed out, 5xx, garbage).
enum CallError {
    Rejected(StatusCode, ErrorBody),
    Unavailable(String),
}

async fn post_json<Req: Serialize, Resp: DeserializeOwned>(
    state: &AppState,
    url: String,
    body: &Req,
) -> Result<Resp, CallError> {
    let response = state
        .http
        .post(&url)
        .json(body)
        .send()
        .await
        .map_err(|e| CallError::Unavailable(format!("{url}: {e}")))?;
    let status = response.status();
    let bytes = response
        .bytes()
        .await
        .map_err(|e| CallError::Unavailable(format!("{url}: {e}")))?;
    if status.is_client_error() {
        let body = serde_json::from_slice::<ErrorBody>(&bytes).unwrap_or_else(|_| ErrorBody {
            error: "rejected".into(),
            detail: String::from_utf8_lossy(&bytes).chars().take(500).collect(),
        });
        return Err(CallError::Rejected(status, body));
    }
    if !status.is_success() {
        return Err(CallError::Unavailable(format!("{url}: status {status}")));
    }
    serde_json::from_slice(&bytes)
        .map_err(|e| CallError::Unavailable(format!("{url}: unreadable answer: {e}")))
}

fn dialogue_error(error: CallError) -> HubError {
    match error {
        CallError::Rejected(status, body) => HubError::Rejected {
            status: axum::http::StatusCode::from_u16(status.as_u16())
                .unwrap_or(axum::http::StatusCode::BAD_REQUEST),
            error: body.error,
            detail: body.detail,
        },
        CallError::Unavailable(detail) => HubError::DialogueManagerUnavailable(detail),
    }
}

pub(crate) async fn start_session(
    state: &AppState,
    request: &StartRequest,
) -> Result<StartResponse, HubError> {
    let url = format!("{}/start", state.config.dialogue_manager_url);
    post_json(state, url, request).await.map_err(dialogue_error)
}

pub(crate) async fn dialogue_turn(
    state: &AppState,
    request: &TurnRequest,
) -> Result<TurnResponse, HubError> {
    let url = format!("{}/turn", state.config.dialogue_manager_url);
    post_json(state, url, request).await.map_err(dialogue_error)
}

pub(crate) async fn continue_turn(
    state: &AppState,
    request: &ContinueRequest,
) -> Result<ContinueResponse, HubError> {
    let url = format!("{}/continue", state.config.dialogue_manager_url);
    post_json(state, url, request).await.map_err(dialogue_error)
}

/// The plan for a turn; any failure of the Plan Manager degrades to "no plan", logged,
/// because the conversation must go on without it.
pub(crate) async fn plan(state: &AppState, request: &PlanRequest) -> PlanResponse {
    let url = format!("{}/plan", state.config.plan_manager_url);
    match post_json(state, url, request).await {
        Ok(plan) => plan,
        Err(CallError::Rejected(status, body)) => {
            tracing::warn!(%status, error = %body.error, detail = %body.detail, "plan manager rejected the turn");
            PlanResponse::default()
        }
        Err(CallError::Unavailable(detail)) => {
            tracing::warn!(%detail, "plan manager unavailable; answering without a plan");
            PlanResponse::default()
        }
    }
}
