//! The compatible API of `shared/protocol.md`, exactly as the existing clients call it.

use axum::Extension;
use axum::body::Bytes;
use axum::extract::{Query, State};
use axum::http::HeaderMap;
use axum::response::{IntoResponse, Response};
use dialogue_state::{
    ClientSentence, DialogueState, DialogueStatistics, GENERIC_SPEAKER, Piece, Turn,
};
use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Value, json};
use service_api::SpeakerTraits;
use service_api::dialogue::StartRequest;
use service_api::state_keys;

use service_api::dialogue::StartResponse;
use service_kit::auth::{Caller, Principal, Refusals};
use service_kit::openapi::{Binary, OpenApiRouter, routes};

use crate::error::{StartErrors, TurnErrors};
use crate::session_log::SessionInfo;
use crate::turn::{Counting, TurnInput, hub_counts};
use crate::{AppState, HubError, codec, turn, upstream};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(start_default, put_turn))
        .routes(routes!(start_with_language))
}

/// Options of a new session, from the body of `GET /CAIR_hub/start` or the query string.
#[derive(Debug, Default, Deserialize, utoipa::ToSchema, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct StartOptions {
    /// `it-IT`, `en-US`, `it`, `en_US.UTF-8`, ...; the server's when absent.
    #[serde(default)]
    pub language: Option<String>,
    /// `N`, `BH`, `BS`, `CH`, `CS`; the server's when absent.
    #[serde(default)]
    pub policy: Option<String>,
    /// Seeds the policy's random choices (reproducible sessions).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Marks the session's log as simulated (the group-conversation simulator sets it).
    #[serde(default)]
    pub simulated: Option<bool>,
    /// The session's policy parameters: a preset (`paper`, `deployment`)...
    #[serde(default)]
    pub preset: Option<String>,
    /// ...and fields over it (a JSON object, body only; `gamma_time`, `gamma_words`,
    /// `window_s`, `community_graph`, `resolution`, `max_asks`, `silence_repeats`); the
    /// Dialogue Manager checks them.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    #[param(value_type = Option<String>)]
    pub policy_params: Option<Value>,
}

/// The 2023 client's `prev_speaker_info`.
#[derive(Debug, Default, Deserialize, utoipa::ToSchema)]
pub struct PrevSpeakerInfo {
    #[serde(default)]
    pub id: String,
    #[serde(default)]
    pub topic: String,
}

/// The 2024 client's `req_type`: it asks each turn in two requests, the reply first and
/// then, while the robot says it, the rest (see ARCHITECTURE.md, "The two protocols").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequestKind {
    /// `1` (newer clients: `"reply"`): the turn itself, decided, counted and logged.
    Reply,
    /// `2` (`"continuation"`): what follows the reply of the same turn; nothing is decided,
    /// counted or logged again.
    Continuation,
}

fn request_kind<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<RequestKind>, D::Error> {
    let value = Option::<Value>::deserialize(deserializer)?;
    let kind = match &value {
        None | Some(Value::Null) => return Ok(None),
        Some(Value::Number(n)) if n.as_u64() == Some(1) => RequestKind::Reply,
        Some(Value::Number(n)) if n.as_u64() == Some(2) => RequestKind::Continuation,
        Some(Value::String(s)) if s == "1" || s == "reply" => RequestKind::Reply,
        Some(Value::String(s)) if s == "2" || s == "continuation" => RequestKind::Continuation,
        Some(other) => {
            return Err(serde::de::Error::custom(format!(
                "req_type {other} is not 1 (reply) or 2 (continuation)"
            )));
        }
    };
    Ok(Some(kind))
}

/// What a `req_type` 1 gets on a port. The 2024 client picks its port by its `openai` flag
/// (5005 when on, 5000 when off) and sends `req_type: 1` either way, but asks for the rest of
/// the turn (`req_type: 2`) only with `openai` on; with it off it says answer 1 alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReplyMode {
    /// The whole turn, reply and question (the main port: a client there asks once).
    #[default]
    WholeTurn,
    /// The reply alone; the question waits for `req_type` 2 (the 2024 client's `openai` port).
    ReplyThenRest,
}

/// The body of `PUT /CAIR_hub` (zlib-compressed JSON as the robot clients send it, or plain
/// JSON with `Content-Type: application/json`).
#[derive(Debug, Deserialize, utoipa::ToSchema)]
pub struct PutRequest {
    /// The turn XML `<response><profile_id value=...>text<speaking_time>s</speaking_time></profile_id>...</response>`, or plain text for single-user clients.
    pub client_sentence: String,
    /// Send back what the last answer returned.
    #[schema(value_type = Object)]
    pub dialogue_state: DialogueState,
    /// The multi-party client's statistics (see the protocol; index 0 is the generic speaker).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub dialogue_statistics: Option<DialogueStatistics>,
    #[serde(default)]
    pub prev_speaker_info: Option<PrevSpeakerInfo>,
    /// 2024 client: absent for the 2023 one.
    /// `1` (or `"reply"`): the reply; `2` (or `"continuation"`): what follows it.
    #[serde(default, deserialize_with = "request_kind")]
    #[schema(value_type = Option<u8>)]
    pub req_type: Option<RequestKind>,
    /// 2024 client: gender and age of each registered speaker (no names).
    #[serde(default)]
    pub speakers_info: Option<BTreeMap<String, SpeakerTraits>>,
    // The 2024 client's `dense_cap_result` (camera captions) is not read: serde skips it,
    // bounded like the rest by the body limits.
}

/// The answer to a multi-party client's PUT (a single-user client's `dialogue_sentence` is
/// a string).
#[derive(Debug, Serialize, utoipa::ToSchema)]
struct MultiPartyAnswer {
    #[schema(value_type = Object)]
    dialogue_state: DialogueState,
    #[schema(value_type = Option<Object>)]
    dialogue_statistics: Option<DialogueStatistics>,
    plan_sentence: String,
    plan: String,
    dialogue_sentence: Vec<service_api::SentencePiece>,
}

pub(crate) async fn start_session(
    state: &AppState,
    caller: &Principal,
    options: StartOptions,
) -> Result<service_api::dialogue::StartResponse, HubError> {
    // A site at its cap of session logs gets no new session (it would have no log).
    if let Some(dir) = state.log_dir(&caller.site) {
        turn::check_site_quota(state, &dir, &caller.site, true).await?;
    }
    // A client that names no language gets the server's: the operator's `--language` as set,
    // or the default until the first turns' words say otherwise.
    let source = if options.language.is_some() {
        "client"
    } else if state.config.detect_language {
        "default"
    } else {
        "server"
    };
    let request = StartRequest {
        language: options
            .language
            .unwrap_or_else(|| state.config.default_language.bcp47().to_owned()),
        policy: options
            .policy
            .or_else(|| state.config.default_policy.clone()),
        seed: options.seed,
        preset: options.preset,
        policy_params: options.policy_params,
    };
    let mut start = upstream::start_session(state, &request).await?;
    start
        .dialogue_state
        .extra
        .insert(state_keys::LANGUAGE_SOURCE.into(), Value::from(source));
    SessionInfo::sealed(
        options.simulated.unwrap_or(false),
        options.seed,
        &state.session_key,
        &caller.site,
    )
    .store(&mut start.dialogue_state);
    Ok(start)
}

/// Starts a session in the server's default language and policy (the 2023 and 2024 clients).
#[utoipa::path(get, path = "/CAIR_hub", tag = "compatible", params(StartOptions),
    responses(
        (status = 200, description = "The first sentence and the initial dialogue state", body = StartResponse),
        StartErrors,
        Refusals))]
async fn start_default(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Query(query): Query<StartOptions>,
) -> Result<Response, HubError> {
    Ok(axum::Json(start_session(&state, &caller, query).await?).into_response())
}

#[utoipa::path(get, path = "/CAIR_hub/start", tag = "compatible", params(StartOptions),
    request_body(content = StartOptions, description = "Optional: the options as JSON (plain or zlib)", content_type = "application/json"),
    responses(
        (status = 200, description = "The first sentence and the initial dialogue state", body = StartResponse),
        StartErrors,
        Refusals))]
/// `GET /CAIR_hub/start`: the language (and our optional `policy`, `seed`, `preset`,
/// `policy_params`) in a JSON body
/// (plain or zlib-compressed) or in the query string.
async fn start_with_language(
    State(state): State<AppState>,
    Caller(caller): Caller,
    Query(query): Query<StartOptions>,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, HubError> {
    let mut options = query;
    if !body.is_empty() {
        let from_body: StartOptions = if body.first() == Some(&b'{') {
            serde_json::from_slice(&body).map_err(|e| HubError::BadJson(e.to_string()))?
        } else {
            codec::decode(&headers, &body, state.config.max_inflated_bytes)?
        };
        options.language = from_body.language.or(options.language);
        options.policy = from_body.policy.or(options.policy);
        options.seed = from_body.seed.or(options.seed);
        options.simulated = from_body.simulated.or(options.simulated);
        options.preset = from_body.preset.or(options.preset);
        options.policy_params = from_body.policy_params.or(options.policy_params);
    }
    Ok(axum::Json(start_session(&state, &caller, options).await?).into_response())
}

/// One turn of the compatible API: the robot's answer, the next state and statistics, and a
/// plan when someone asked for an action.
#[utoipa::path(put, path = "/CAIR_hub", tag = "compatible",
    request_body(description = "zlib (RFC 1950) of the UTF-8 JSON of PutRequest (application/octet-stream), or that JSON", content(
        (inline(Binary) = "application/octet-stream"),
        (PutRequest = "application/json"))),
    responses(
        (status = 200, description = "The robot's answer", body = MultiPartyAnswer),
        TurnErrors))]
async fn put_turn(
    State(state): State<AppState>,
    Caller(caller): Caller,
    mode: Option<Extension<ReplyMode>>,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, HubError> {
    let request: PutRequest = codec::decode(&headers, &body, state.config.max_inflated_bytes)?;
    let speakers = request.speakers_info.clone().unwrap_or_default();
    if request.req_type == Some(RequestKind::Continuation) {
        // The rest of a turn already decided, counted and logged by its `req_type` 1.
        let statistics = request.dialogue_statistics;
        let output = turn::continuation(&state, request.dialogue_state, speakers).await?;
        return Ok(axum::Json(MultiPartyAnswer {
            dialogue_state: output.dialogue_state,
            dialogue_statistics: statistics,
            plan_sentence: String::new(),
            plan: String::new(),
            dialogue_sentence: output.dialogue_sentence,
        })
        .into_response());
    }
    let mode = mode.map(|Extension(mode)| mode).unwrap_or_default();
    let two_part = request.req_type == Some(RequestKind::Reply) && mode == ReplyMode::ReplyThenRest;
    let prev = request.prev_speaker_info.unwrap_or_default();
    match ClientSentence::parse(&request.client_sentence)? {
        ClientSentence::PlainText(text) => {
            // CAIR's single-user clients: no statistics, the answer as one string.
            let input = TurnInput {
                turn: Turn {
                    pieces: vec![Piece::new(GENERIC_SPEAKER, text, "0")],
                },
                counting: Counting::NoStatistics,
                dialogue_state: request.dialogue_state,
                statistics: request.dialogue_statistics,
                prev_speaker: None,
                prev_topic: None,
                two_part: false,
                speakers: BTreeMap::new(),
            };
            let output = turn::process(&state, &caller, input).await?;
            let (plan, plan_sentence, sentence) = turn::for_single_user(&output);
            let mut answer = json!({
                "dialogue_state": output.dialogue_state,
                "plan_sentence": plan_sentence,
                "plan": plan,
                "dialogue_sentence": sentence,
            });
            if let Some(stats) = output.statistics {
                answer["dialogue_statistics"] = serde_json::to_value(stats).unwrap_or(Value::Null);
            }
            Ok(axum::Json(answer).into_response())
        }
        ClientSentence::Turn(turn) => {
            let counting =
                if request.dialogue_statistics.is_none() || hub_counts(&request.dialogue_state) {
                    Counting::ByHub
                } else {
                    Counting::ByClient
                };
            let input = TurnInput {
                turn,
                counting,
                dialogue_state: request.dialogue_state,
                statistics: request.dialogue_statistics,
                prev_speaker: Some(prev.id).filter(|id| !id.is_empty()),
                prev_topic: Some(prev.topic).filter(|t| !t.is_empty()),
                two_part,
                speakers,
            };
            let output = turn::process(&state, &caller, input).await?;
            let mut dialogue_sentence = output.dialogue_sentence;
            if request.req_type.is_some() && !two_part {
                turn::shape_as_second_answer(&mut dialogue_sentence);
            }
            Ok(axum::Json(MultiPartyAnswer {
                dialogue_state: output.dialogue_state,
                dialogue_statistics: output.statistics,
                plan_sentence: output.plan_sentence,
                plan: output.plan,
                dialogue_sentence,
            })
            .into_response())
        }
    }
}
