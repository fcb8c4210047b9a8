//! Our own JSON API, beside the compatible one: plain JSON, explicit fields, documented
//! at `GET /openapi.json`. Thin clients use it and say whether the Hub counts their turns.

use axum::Router;
use axum::extract::State;
use axum::routing::post;
use dialogue_state::{DialogueState, DialogueStatistics, Piece, Turn};
use serde::{Deserialize, Serialize};
use service_api::SentencePiece;
use service_api::dialogue::StartResponse;
use service_kit::Json;
use service_kit::auth::Caller;

use crate::compat::{StartOptions, start_session};
use crate::turn::{Counting, TurnInput};
use crate::{AppState, HubError, turn};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/v1/sessions", post(create_session))
        .route("/api/v1/turns", post(take_turn))
}

/// One piece of speech in our JSON API.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct ApiPiece {
    pub profile_id: String,
    pub text: String,
    /// Seconds.
    pub speaking_time: f64,
}

/// `POST /api/v1/turns`.
#[derive(Debug, Deserialize)]
pub struct ApiTurnRequest {
    pub pieces: Vec<ApiPiece>,
    pub dialogue_state: DialogueState,
    #[serde(default)]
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
#[derive(Debug, Serialize)]
pub struct ApiTurnResponse {
    /// What the robot says, pieces joined with single spaces (names not substituted).
    pub robot_sentence: String,
    pub dialogue_sentence: Vec<SentencePiece>,
    pub plan: String,
    pub plan_sentence: String,
    pub addressed_speaker: String,
    pub dialogue_state: DialogueState,
    pub dialogue_statistics: Option<DialogueStatistics>,
}

async fn create_session(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Json(options): Json<StartOptions>,
) -> Result<Json<StartResponse>, HubError> {
    Ok(Json(start_session(&state, &caller, options).await?))
}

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
