//! The Dialogue Manager service: chooses the robot's next sentence from the ontology and
//! whom to address, by the session's policy.
//!
//! - [`engine`]: the dialogue logic, pure (no I/O): topic, reply, question, addressing.
//! - [`llm`]: the optional OpenAI-compatible LLM that phrases replies and questions, with
//!   the ontology's sentence as the fall-back.
//! - this module: the thin HTTP layer (`POST /start`, `POST /turn`, `POST /continue`,
//!   `GET /health`), called by the Hub with the contracts of `service_api::dialogue`.

use std::future::Future;
use std::sync::Arc;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use dialogue_state::{DialogueState, Language};
use service_api::SentencePiece;
use service_api::dialogue::{
    ContinueRequest, ContinueResponse, StartRequest, StartResponse, TurnRequest, TurnResponse,
};
use service_api::state_keys;
use service_kit::openapi::routes;
use service_kit::{ErrorBody, Json, JsonBodyRejections};

pub mod engine;
pub mod llm;
pub mod phrases;

pub use engine::{DialogueEngine, EngineError};
pub use llm::{LlmClient, LlmConfig};
pub use phrases::{Phrases, PhrasesError};

/// The Dialogue Manager's shared state.
#[derive(Clone)]
pub struct AppState {
    /// Read-only: the ontology and the policy configuration.
    pub engine: Arc<DialogueEngine>,
    /// The LLM that phrases the sentences, when configured.
    pub llm: Option<Arc<LlmClient>>,
}

/// The session's language as the engine wrote it into the state.
fn session_language(state: &DialogueState) -> Language {
    state
        .extra
        .get(state_keys::LANGUAGE)
        .and_then(|v| v.as_str())
        .and_then(Language::from_tag)
        .unwrap_or(Language::En)
}

/// `$<id>, question` → (`<id>`, `question`); a question addressed to nobody → (None, text).
fn split_addressee(text: &str) -> (Option<&str>, &str) {
    if let Some(rest) = text.strip_prefix('$')
        && let Some((id, question)) = rest.split_once(", ")
        && !id.contains(' ')
    {
        return (Some(id), question);
    }
    (None, text)
}

/// The LLM's version of `piece` (a question), or `piece` itself when the LLM fails.
async fn phrase_question(
    llm: &LlmClient,
    phrases: &Phrases,
    state: &DialogueState,
    piece: &SentencePiece,
) -> SentencePiece {
    let (addressee, question) = split_addressee(piece.text());
    let messages = llm::question_prompt(
        phrases,
        session_language(state),
        &state.topic,
        &llm::history(state),
        question,
    );
    match llm.complete(&messages).await {
        Ok(text) => {
            let text = match addressee {
                Some(id) => format!("${id}, {text}"),
                None => text,
            };
            SentencePiece::new(piece.sentence_type(), text, piece.profile_id())
        }
        Err(error) => {
            tracing::warn!(%error, "LLM unavailable; the ontology's question is used");
            piece.clone()
        }
    }
}

impl IntoResponse for EngineError {
    fn into_response(self) -> Response {
        let (status, name) = match &self {
            EngineError::UnknownLanguage(_) => (StatusCode::BAD_REQUEST, "unknown_language"),
            EngineError::Policy(policies::PolicyError::UnknownPolicy(_)) => {
                (StatusCode::BAD_REQUEST, "unknown_policy")
            }
            EngineError::Policy(policies::PolicyError::InvalidConfig { .. }) => {
                (StatusCode::UNPROCESSABLE_ENTITY, "invalid_policy_params")
            }
            EngineError::Policy(_) => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_policy_input"),
            EngineError::Dialogue(_) => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_dialogue"),
            EngineError::InvalidState(_) => {
                (StatusCode::UNPROCESSABLE_ENTITY, "invalid_dialogue_state")
            }
            EngineError::EmptyTurn => (StatusCode::UNPROCESSABLE_ENTITY, "empty_turn"),
            // Found at start, before serving; here only for completeness.
            EngineError::Phrases(_) => (StatusCode::INTERNAL_SERVER_ERROR, "internal_error"),
        };
        service_kit::log_rejection(status, name, &self);
        service_kit::error_response(status, name, self.to_string())
    }
}

/// A new session: its first sentence and dialogue state.
#[utoipa::path(post, path = "/start", tag = "dialogue",
    request_body = StartRequest,
    responses(
        (status = 200, description = "The first sentence and the initial dialogue state", body = StartResponse),
        (status = 400, description = "`unknown_language`, `unknown_policy`, `bad_json`", body = ErrorBody),
        (status = 422, description = "`invalid_policy_params`, `invalid_json_fields`", body = ErrorBody),
        JsonBodyRejections))]
async fn start(
    State(state): State<AppState>,
    Json(request): Json<StartRequest>,
) -> Result<Json<StartResponse>, EngineError> {
    // A session without a seed gets a random one: its choices are then not reproducible,
    // which is what a live session wants.
    let seed = request.seed.unwrap_or_else(rand::random);
    let config = state
        .engine
        .session_config(request.preset.as_deref(), request.policy_params.as_ref())?;
    Ok(Json(state.engine.start(
        &request.language,
        request.policy.as_deref(),
        &config,
        seed,
    )?))
}

/// The answer to a user's turn, addressed by the session's policy.
#[utoipa::path(post, path = "/turn", tag = "dialogue",
    request_body = TurnRequest,
    responses(
        (status = 200, description = "What the robot says and the next dialogue state", body = TurnResponse),
        (status = 400, description = "`unknown_language`, `unknown_policy` (in the state), `bad_json`", body = ErrorBody),
        (status = 422, description = "`invalid_dialogue_state`, `invalid_dialogue`, `invalid_policy_input`, `empty_turn`, `invalid_json_fields`", body = ErrorBody),
        (status = 500, description = "`internal_error`", body = ErrorBody),
        JsonBodyRejections))]
async fn turn(
    State(state): State<AppState>,
    Json(request): Json<TurnRequest>,
) -> Result<Json<TurnResponse>, EngineError> {
    let user_turn = request
        .pieces
        .iter()
        .map(|p| p.text.as_str())
        .collect::<Vec<_>>()
        .join(" ");
    let mut response = state.engine.turn(request)?;
    let Some(llm) = &state.llm else {
        return Ok(Json(response));
    };
    // The reply (the answer's leading statement) is the LLM's when it answers in time.
    if let Some(reply) = response
        .dialogue_sentence
        .first_mut()
        .filter(|p| p.sentence_type() == "s")
    {
        let messages = llm::reply_prompt(
            state.engine.phrases(),
            session_language(&response.dialogue_state),
            &response.dialogue_state.topic,
            &llm::history(&response.dialogue_state),
            &user_turn,
            reply.text(),
        );
        match llm.complete(&messages).await {
            Ok(text) => {
                reply.1 = text;
                if let Some(first) = response.dialogue_state.dialogue_sentence.first_mut()
                    && first.len() == 3
                {
                    first[1] = reply.1.clone();
                }
            }
            Err(error) => tracing::warn!(%error, "LLM unavailable; the ontology's reply is used"),
        }
    }
    Ok(Json(response))
}

/// What follows the reply for a 2024 client that asked in two requests (`req_type` 2).
#[utoipa::path(post, path = "/continue", tag = "dialogue",
    request_body = ContinueRequest,
    responses(
        (status = 200, description = "`dialogue_sentence[1..]`: what the robot says after the reply", body = ContinueResponse),
        (status = 400, description = "`unknown_language`, `bad_json`", body = ErrorBody),
        (status = 422, description = "`invalid_dialogue_state`, `invalid_json_fields`", body = ErrorBody),
        JsonBodyRejections))]
async fn continuation(
    State(state): State<AppState>,
    Json(request): Json<ContinueRequest>,
) -> Result<Json<ContinueResponse>, EngineError> {
    let mut response = state.engine.continuation(request.dialogue_state)?;
    if let Some(llm) = &state.llm {
        for i in 1..response.dialogue_sentence.len() {
            if response.dialogue_sentence[i].sentence_type() == "q" {
                let phrased = phrase_question(
                    llm,
                    state.engine.phrases(),
                    &response.dialogue_state,
                    &response.dialogue_sentence[i],
                )
                .await;
                response.dialogue_sentence[i] = phrased;
            }
        }
        // What the state says was said is what the robot says.
        let lead_len = response
            .dialogue_state
            .dialogue_sentence
            .len()
            .saturating_sub(response.dialogue_sentence.len() - 1);
        for (slot, piece) in response.dialogue_state.dialogue_sentence[lead_len..]
            .iter_mut()
            .zip(&response.dialogue_sentence[1..])
        {
            *slot = vec![piece.0.clone(), piece.1.clone(), piece.2.clone()];
        }
    }
    Ok(Json(response))
}

/// The Dialogue Manager's routes.
pub fn app(state: AppState) -> Router {
    let routes = service_kit::openapi::router()
        .routes(routes!(start))
        .routes(routes!(turn))
        .routes(routes!(continuation))
        .merge(service_kit::health_router("dialogue-manager"))
        // Everything it needs is loaded before it serves: ready once it answers.
        .merge(service_kit::ready::ready_router(
            "dialogue-manager",
            Vec::new(),
        ));
    service_kit::openapi::serve_document(
        routes,
        "CAIR-rs Dialogue Manager",
        "The next sentence from the ontology (or an LLM) and whom to address, by the session's policy.",
    )
    .layer(DefaultBodyLimit::max(8 << 20))
    .with_state(state)
}

/// Serves the Dialogue Manager on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let listener = listener.into();
    tracing::info!(address = ?listener.local_addr().ok(), tls = listener.is_tls(), "dialogue manager listening");
    service_kit::serve(listener, app(state), shutdown).await
}
