//! The moderator's view: `/dashboard`, a page served by the Hub (no CDN, one small HTML, JS
//! and CSS file) that lists the sessions and shows one live: each participant's speaking
//! time and words in the moving window, turns, when they last spoke, whom the robot
//! addressed and why, the communities as a graph of who follows whom, and the per-turn
//! curves; a slider replays a past session from its log.
//!
//! Data: past turns come from the session logs (`session_log`), live turns from a
//! broadcast channel the turn path publishes to ([`LiveFeed`]), sent to the page as
//! Server-Sent Events. The page computes everything else from those records, so a replay
//! and a live view show the same numbers.
//!
//! Sites: the data routes need an `admin` token (the page is opened as
//! `/site/TOKEN/dashboard`, and its relative URLs carry the prefix); each shows only the
//! caller's site's sessions, live turns and profile names.

use std::convert::Infallible;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::sync::Arc;

use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::map_response;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream::{self, Stream};
use serde::Serialize;
use serde_json::Value;
use tokio::sync::broadcast;

use service_kit::ErrorBody;
use service_kit::auth::{Caller, Principal, Refusals};
use service_kit::openapi::{OpenApiRouter, routes};

use crate::{AppState, HubError};

/// Sessions listed at most (the newest first).
const MAX_LISTED_SESSIONS: usize = 500;
/// A log file larger than this is not served to the page.
const MAX_LOG_BYTES: u64 = 32 << 20;
/// Live turns buffered per slow page before it skips ahead (it then reloads the log).
const LIVE_BUFFER: usize = 256;

const PAGE: &str = include_str!("dashboard/index.html");
const SCRIPT: &str = include_str!("dashboard/app.js");
const STYLE: &str = include_str!("dashboard/style.css");

/// One turn as it happens, for the pages watching its session.
#[derive(Debug, Clone, Serialize)]
pub struct LiveTurn {
    /// The site of the session (pages of other sites never see it).
    #[serde(skip)]
    pub site: Arc<str>,
    pub session_id: String,
    /// The log records of the turn (`session_start` first on the session's first turn),
    /// exactly as written to the log.
    pub records: Vec<Value>,
}

/// The broadcast the turn path publishes to; cheap to clone.
#[derive(Debug, Clone)]
pub struct LiveFeed {
    sender: broadcast::Sender<Arc<LiveTurn>>,
}

impl Default for LiveFeed {
    fn default() -> Self {
        Self {
            sender: broadcast::channel(LIVE_BUFFER).0,
        }
    }
}

impl LiveFeed {
    /// Sends a turn to the pages watching; nobody watching costs nothing.
    pub fn publish(&self, turn: LiveTurn) {
        if self.sender.receiver_count() > 0 {
            let _ = self.sender.send(Arc::new(turn));
        }
    }

    /// Whether a page is watching (then turns are recorded even with logs off).
    pub fn watched(&self) -> bool {
        self.sender.receiver_count() > 0
    }

    fn subscribe(&self) -> broadcast::Receiver<Arc<LiveTurn>> {
        self.sender.subscribe()
    }
}

/// The page and its data. No answer is cached: `service_kit::protect` marks every answer
/// `Cache-Control: no-store` (names, transcripts and logs; in the `/site/TOKEN` form the request
/// has no `Authorization` header to keep shared caches off).
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(page))
        .routes(routes!(script))
        .routes(routes!(style))
        .routes(routes!(list_sessions))
        .routes(routes!(session))
        .routes(routes!(session_log_file))
        .routes(routes!(live))
        .layer(map_response(page_headers))
}

/// The page loads only its own script and style and is never framed; its address may hold
/// the admin token (`/site/TOKEN/dashboard`), so it is sent on as no `Referer`.
async fn page_headers(mut response: Response) -> Response {
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; object-src 'none'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
        ),
    );
    headers.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    response
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

/// The dashboard page (its data needs an `admin` token, given in the page).
#[utoipa::path(get, path = "/dashboard", tag = "dashboard",
    responses((status = 200, description = "The page", content_type = "text/html")))]
async fn page() -> Response {
    asset("text/html; charset=utf-8", PAGE)
}

/// The dashboard's script.
#[utoipa::path(get, path = "/dashboard/app.js", tag = "dashboard",
    responses((status = 200, description = "JavaScript", content_type = "text/javascript")))]
async fn script() -> Response {
    asset("text/javascript; charset=utf-8", SCRIPT)
}

/// The dashboard's style sheet.
#[utoipa::path(get, path = "/dashboard/style.css", tag = "dashboard",
    responses((status = 200, description = "CSS", content_type = "text/css")))]
async fn style() -> Response {
    asset("text/css; charset=utf-8", STYLE)
}

/// A session id names a file: letters, digits and `-` only.
fn checked_id(id: &str) -> Result<&str, HubError> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-');
    if ok {
        Ok(id)
    } else {
        Err(HubError::MissingOrInvalidField(format!(
            "session id {id:?} is not letters, digits and '-'"
        )))
    }
}

#[derive(Debug, Serialize, utoipa::ToSchema)]
struct SessionSummary {
    session_id: String,
    policy: Option<String>,
    started_at: Option<String>,
    simulated: bool,
    turns: usize,
    modified_unix_s: f64,
}

fn summarise(path: &Path) -> Option<SessionSummary> {
    let metadata = std::fs::metadata(path).ok()?;
    if metadata.len() > MAX_LOG_BYTES {
        return None;
    }
    let file = std::fs::File::open(path).ok()?;
    let mut summary = SessionSummary {
        session_id: path.file_stem()?.to_str()?.to_owned(),
        policy: None,
        started_at: None,
        simulated: false,
        turns: 0,
        modified_unix_s: metadata
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0.0, |d| d.as_secs_f64()),
    };
    for line in BufReader::new(file).lines().map_while(Result::ok) {
        let Ok(record) = serde_json::from_str::<Value>(&line) else {
            continue;
        };
        match record.get("kind").and_then(Value::as_str) {
            Some("session_start") => {
                summary.policy = record["policy"].as_str().map(str::to_owned);
                summary.started_at = record["started_at"].as_str().map(str::to_owned);
                summary.simulated = record["simulated"].as_bool().unwrap_or(false);
            }
            Some("turn") => summary.turns += 1,
            _ => {}
        }
    }
    Some(summary)
}

/// The caller's site's sessions, newest first. Scope `admin`.
#[utoipa::path(get, path = "/dashboard/api/sessions", tag = "dashboard",
    responses((status = 200, description = "One summary a session (none when session logs are off)", body = Vec<SessionSummary>), Refusals))]
async fn list_sessions(
    State(state): State<AppState>,
    Caller(caller): Caller,
) -> Result<Response, HubError> {
    let Some(dir) = state.log_dir(&caller.site) else {
        return Ok(axum::Json(Vec::<SessionSummary>::new()).into_response());
    };
    let sessions = tokio::task::spawn_blocking(move || {
        let mut sessions: Vec<SessionSummary> = crate::session_log::log_files(&dir)
            .unwrap_or_default()
            .iter()
            .filter_map(|p| summarise(p))
            .collect();
        sessions.sort_by(|a, b| b.modified_unix_s.total_cmp(&a.modified_unix_s));
        sessions.truncate(MAX_LISTED_SESSIONS);
        sessions
    })
    .await
    .map_err(|e| HubError::Internal(e.to_string()))?;
    Ok(axum::Json(sessions).into_response())
}

/// Where the caller's site's session logs are; a 404 when this server writes none.
fn log_dir(state: &AppState, caller: &Principal) -> Result<std::path::PathBuf, HubError> {
    state
        .log_dir(&caller.site)
        .ok_or_else(|| HubError::NotFound("session logs are off on this server".into()))
}

/// The session's log records, parsed; unreadable lines are skipped.
fn read_records(dir: &Path, id: &str) -> Result<Vec<Value>, HubError> {
    let path = dir.join(format!("{id}.jsonl"));
    let metadata =
        std::fs::metadata(&path).map_err(|_| HubError::NotFound(format!("no session {id}")))?;
    if metadata.len() > MAX_LOG_BYTES {
        return Err(HubError::MissingOrInvalidField(format!(
            "the log of session {id} is over {MAX_LOG_BYTES} bytes"
        )));
    }
    let file = std::fs::File::open(&path).map_err(|e| HubError::Internal(e.to_string()))?;
    Ok(BufReader::new(file)
        .lines()
        .map_while(Result::ok)
        .filter_map(|line| serde_json::from_str(&line).ok())
        .collect())
}

/// One session: its log records and the site's speakers' names. Scope `admin`.
#[utoipa::path(get, path = "/dashboard/api/sessions/{id}", tag = "dashboard", params(("id" = String, Path, description = "The session id (letters, digits, `-`)")),
    responses(
        (status = 200, description = "`{\"records\": [...], \"profiles\": {id: {\"name\", \"enrolled\"}}}`", content_type = "application/json"),
        (status = 404, description = "`not_found`: no such session of the caller's site, or session logs are off", body = ErrorBody),
        (status = 422, description = "`invalid_request`: the id is not letters, digits and `-`, or the log is too large", body = ErrorBody),
        Refusals))]
async fn session(
    State(state): State<AppState>,
    Caller(caller): Caller,
    UrlPath(id): UrlPath<String>,
) -> Result<Response, HubError> {
    let id = checked_id(&id)?.to_owned();
    let dir = log_dir(&state, &caller)?;
    let records = tokio::task::spawn_blocking(move || read_records(&dir, &id))
        .await
        .map_err(|e| HubError::Internal(e.to_string()))??;
    let profiles = profiles(&state, &caller).await;
    Ok(axum::Json(serde_json::json!({ "records": records, "profiles": profiles })).into_response())
}

/// Name and enrolment of each profile, from the Registration service when there is one:
/// `{profile_id: {"name", "enrolled"}}`; empty when it is not configured or not answering
/// (the page then shows short ids).
async fn profiles(state: &AppState, caller: &Principal) -> serde_json::Map<String, Value> {
    let mut out = serde_json::Map::new();
    let Some(url) = &state.config.registration_url else {
        return out;
    };
    // On the caller's behalf: the Registration service answers its site's profiles only.
    let request = caller.on_behalf(state.http.get(format!("{url}/profiles")));
    let answer = request
        .timeout(std::time::Duration::from_secs(2))
        .send()
        .await;
    let body: Option<Value> = match answer {
        Ok(response) if response.status().is_success() => response.json().await.ok(),
        _ => None,
    };
    for profile in body
        .as_ref()
        .and_then(|b| b["profiles"].as_array())
        .into_iter()
        .flatten()
    {
        if let Some(id) = profile["profile_id"].as_str() {
            out.insert(
                id.to_owned(),
                serde_json::json!({
                    "name": profile["name"],
                    "enrolled": profile["enrollment"]["enough"].as_bool().unwrap_or(false),
                }),
            );
        }
    }
    out
}

/// The session's log file as written (JSON Lines). Scope `admin`.
#[utoipa::path(get, path = "/dashboard/api/sessions/{id}/log", tag = "dashboard", params(("id" = String, Path, description = "The session id (letters, digits, `-`)")),
    responses(
        (status = 200, description = "The log, one JSON record a line", content_type = "application/x-ndjson"),
        (status = 404, description = "`not_found`: no such session of the caller's site, or session logs are off", body = ErrorBody),
        (status = 422, description = "`invalid_request`: the id is not letters, digits and `-`, or the log is too large", body = ErrorBody),
        Refusals))]
async fn session_log_file(
    State(state): State<AppState>,
    Caller(caller): Caller,
    UrlPath(id): UrlPath<String>,
) -> Result<Response, HubError> {
    let id = checked_id(&id)?.to_owned();
    let dir = log_dir(&state, &caller)?;
    let path = dir.join(format!("{id}.jsonl"));
    let metadata = tokio::fs::metadata(&path)
        .await
        .map_err(|_| HubError::NotFound(format!("no session {id}")))?;
    // Read whole into memory below: bounded as the page's own read is (`read_records`).
    if metadata.len() > MAX_LOG_BYTES {
        return Err(HubError::MissingOrInvalidField(format!(
            "the log of session {id} is over {MAX_LOG_BYTES} bytes"
        )));
    }
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|_| HubError::NotFound(format!("no session {id}")))?;
    Ok((
        StatusCode::OK,
        [
            (header::CONTENT_TYPE, "application/x-ndjson".to_owned()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{id}.jsonl\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

/// Server-Sent Events: each turn of the session as it happens (`event: turn`, data: the
/// [`LiveTurn`]); `event: lagged` when the page fell behind and should reload the log.
#[utoipa::path(get, path = "/dashboard/api/sessions/{id}/live", tag = "dashboard", params(("id" = String, Path, description = "The session id (letters, digits, `-`)")),
    responses(
        (status = 200, description = "Server-Sent Events: `turn` (a live turn), `lagged`", content_type = "text/event-stream"),
        (status = 422, description = "`invalid_request`: the id is not letters, digits and `-`", body = ErrorBody),
        Refusals))]
async fn live(
    State(state): State<AppState>,
    Caller(caller): Caller,
    UrlPath(id): UrlPath<String>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, HubError> {
    let id = checked_id(&id)?.to_owned();
    let receiver = state.live.subscribe();
    let site = caller.site.clone();
    let events = stream::unfold((receiver, id), move |(mut receiver, id)| {
        let site = site.clone();
        async move {
            loop {
                match receiver.recv().await {
                    Ok(turn) if turn.session_id == id && turn.site == site => {
                        let event = Event::default()
                            .event("turn")
                            .json_data(&*turn)
                            .unwrap_or_else(|_| Event::default().event("lagged"));
                        return Some((Ok(event), (receiver, id)));
                    }
                    Ok(_) => continue,
                    Err(broadcast::error::RecvError::Lagged(_)) => {
                        return Some((
                            Ok(Event::default().event("lagged").data("")),
                            (receiver, id),
                        ));
                    }
                    Err(broadcast::error::RecvError::Closed) => return None,
                }
            }
        }
    });
    Ok(Sse::new(events).keep_alive(KeepAlive::default()))
}
