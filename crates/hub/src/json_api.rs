//! Our own JSON API, beside the compatible one: plain JSON, explicit fields, documented
//! at `GET /openapi.json`. Thin clients use it and say whether the Hub counts their turns.

use axum::extract::State;
use dialogue_state::{DialogueState, DialogueStatistics, Piece, Turn};
use serde::{Deserialize, Serialize};
use service_api::SentencePiece;
use service_api::dialogue::StartResponse;
use service_kit::auth::{Caller, Refusals};
use service_kit::openapi::{OpenApiRouter, routes};
use service_kit::{ErrorBody, Json};

use crate::compat::{StartOptions, start_session};
use crate::error::{StartErrors, TurnErrors};
use crate::turn::{Counting, TurnInput};
use crate::{AppState, HubError, turn};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_session))
        .routes(routes!(take_turn))
}

/// One piece of speech in our JSON API.
#[derive(Debug, Clone, Deserialize, Serialize, utoipa::ToSchema)]
pub struct ApiPiece {
    pub profile_id: String,
    pub text: String,
    /// Seconds.
    pub speaking_time: f64,
}

/// `POST /api/v1/turns`.
#[derive(Debug, Deserialize, utoipa::ToSchema)]
pub struct ApiTurnRequest {
    pub pieces: Vec<ApiPiece>,
    /// Send back what the last answer returned.
    #[schema(value_type = Object)]
    pub dialogue_state: DialogueState,
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub dialogue_statistics: Option<DialogueStatistics>,
    /// `true`: the Hub counts the turn into the statistics (a thin client); `false`: the
    /// client already has.
    #[serde(default = "default_true")]
    pub update_statistics: bool,
    #[serde(default)]
    pub prev_speaker: Option<String>,
    #[serde(default)]
    pub prev_topic: Option<String>,
}

fn default_true() -> bool {
    true
}

/// The answer to `POST /api/v1/turns`.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ApiTurnResponse {
    /// What the robot says, pieces joined with single spaces (names not substituted).
    pub robot_sentence: String,
    pub dialogue_sentence: Vec<SentencePiece>,
    pub plan: String,
    pub plan_sentence: String,
    pub addressed_speaker: String,
    #[schema(value_type = Object)]
    pub dialogue_state: DialogueState,
    #[schema(value_type = Option<Object>)]
    pub dialogue_statistics: Option<DialogueStatistics>,
}

/// Starts a session.
#[utoipa::path(post, path = "/api/v1/sessions", tag = "json", request_body = StartOptions,
    responses(
        (status = 200, description = "The first sentence and the initial dialogue state", body = StartResponse),
        StartErrors,
        (status = 413, description = "`body_too_large`", body = ErrorBody),
        (status = 415, description = "`not_json`", body = ErrorBody),
        Refusals))]
async fn create_session(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Json(options): Json<StartOptions>,
) -> Result<Json<StartResponse>, HubError> {
    Ok(Json(start_session(&state, &caller, options).await?))
}

/// One turn, plain JSON; the Hub counts it into the statistics unless `update_statistics`
/// is false.
#[utoipa::path(post, path = "/api/v1/turns", tag = "json", request_body = ApiTurnRequest,
    responses(
        (status = 200, description = "The robot's answer", body = ApiTurnResponse),
        (status = 415, description = "`not_json`", body = ErrorBody),
        TurnErrors))]
async fn take_turn(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Json(request): Json<ApiTurnRequest>,
) -> Result<Json<ApiTurnResponse>, HubError> {
    let pieces = request
        .pieces
        .into_iter()
        .map(|p| Piece::from_seconds(p.profile_id, p.text, p.speaking_time))
        .collect::<Result<Vec<_>, _>>()?;
    let input = TurnInput {
        turn: Turn { pieces },
        counting: if request.update_statistics {
            Counting::ByHub
        } else {
            Counting::ByClient
        },
        dialogue_state: request.dialogue_state,
        statistics: request.dialogue_statistics,
        prev_speaker: request.prev_speaker,
        prev_topic: request.prev_topic,
        two_part: false,
        speakers: Default::default(),
    };
    let output = turn::process(&state, &caller, input).await?;
    Ok(Json(ApiTurnResponse {
        robot_sentence: service_api::join_texts(&output.dialogue_sentence),
        addressed_speaker: output.dialogue_state.addressed_speaker.clone(),
        dialogue_sentence: output.dialogue_sentence,
        plan: output.plan,
        plan_sentence: output.plan_sentence,
        dialogue_state: output.dialogue_state,
        dialogue_statistics: output.statistics,
    }))
}
