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
        (status = 400, description = "`unknown_language`, `unknown_policy`, `not_zlib`, `bad_json`", body = ErrorBody),
        (status = 422, description = "`invalid_policy_params`, `invalid_request`", body = ErrorBody),
        (status = 429, description = "`site_quota_exceeded`: the site is at its cap of session logs", body = ErrorBody),
        (status = 503, description = "`dialogue_manager_unavailable`", body = ErrorBody),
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
        (status = 400, description = "`not_zlib`, `bad_json`", body = ErrorBody),
        (status = 403, description = "`session_not_yours`: the session id's seal is another site's; or `scope_required`", body = ErrorBody),
        (status = 413, description = "`body_too_large`, `turn_too_large`", body = ErrorBody),
        (status = 422, description = "`invalid_request` or `invalid_json_fields` (missing fields), `bad_turn_xml`, `unknown_speaker`, `size_mismatch`, `state_too_large`, `invalid_dialogue`", body = ErrorBody),
        (status = 429, description = "`site_quota_exceeded`", body = ErrorBody),
        (status = 500, description = "`internal_error`", body = ErrorBody),
        (status = 503, description = "`dialogue_manager_unavailable`", body = ErrorBody),
        (status = 401, description = "`token_required`, `bad_token` (with `--auth` only)", body = ErrorBody)))]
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
