//! What stands between a service and clients that are hostile, broken or too many.
//!
//! [`protect`] wraps a service's routes in one middleware that, for every request:
//! - gives it a request id (`x-request-id`, the client's own if it is a short token);
//! - refuses a `Host` that is neither an IP literal nor an allowed name (DNS rebinding: a
//!   page on `evil.example` whose name resolves to 127.0.0.1 sends `Host: evil.example`);
//! - refuses a browser's cross-origin call (`Origin` present and not allowed): no CORS
//!   unless origins are configured; robots and command-line clients send no `Origin`;
//! - answers 503 with `Retry-After` when the service already runs its maximum of
//!   concurrent requests, instead of queueing without bound;
//! - gives a request's body a deadline: a client that trickles its body (slowloris) would
//!   otherwise hold one of those requests for ever, and a few such clients would lock every
//!   other client out; past it the request is answered 408 `body_timeout`;
//! - marks every answer `Cache-Control: no-store` unless its route chose otherwise;
//! - makes every error answer JSON (`{"error", "detail", "request_id"}`), including axum's
//!   own plain-text and empty ones (404, 405, 413, query rejections), and hides the detail
//!   of 5xx answers (it goes to the log under the request id).
//!
//! [`serve_protected`] serves HTTP/1 with a header-read timeout (which also bounds how long
//! a kept-alive connection may sit idle) and a cap on open connections: at the cap the
//! connection idle the longest is closed to make room, so idle sockets cannot exhaust the
//! file descriptors and lock fresh clients out.
//!
//! Every limit is a [`Protection`] field with a default; [`Protection::from_env`] reads the
//! `CAIR_*` variables listed there.

use std::collections::HashMap;
use std::future::Future;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use hyper_util::rt::{TokioIo, TokioTimer};
use serde_json::{Map, Value};
use tokio::sync::{Notify, Semaphore, watch};
use tower::ServiceExt;

/// The request id header, on every answer.
pub const REQUEST_ID_HEADER: &str = "x-request-id";

/// The limits and policies of one service.
#[derive(Debug, Clone, PartialEq)]
pub struct Protection {
    /// Host names (lower case, no port) accepted in `Host` besides IP literals; `"*"`
    /// accepts any. Default: `localhost`. (An IP literal cannot be rebound, so robots
    /// configured with an address always pass.)
    pub allowed_hosts: Vec<String>,
    /// Browser origins (`https://app.example`) allowed to call cross-origin, with CORS
    /// headers on their answers; `"*"` allows any. Default: none.
    pub cors_origins: Vec<String>,
    /// Requests served at the same time; more are answered 503 at once.
    pub max_concurrent_requests: usize,
    /// The `Retry-After` of those 503 answers, in seconds.
    pub retry_after_s: u64,
    /// How long a connection may take to send a request's headers, and how long a
    /// kept-alive connection may sit idle between requests.
    pub header_read_timeout: Duration,
    /// How long a request's body may take to arrive, from the end of its headers.
    pub body_read_timeout: Duration,
    /// Open connections at most; at the cap the longest-idle one is closed.
    pub max_connections: usize,
    /// How long a graceful shutdown waits for requests in flight.
    pub shutdown_grace: Duration,
}

impl Default for Protection {
    fn default() -> Self {
        Self {
            allowed_hosts: vec!["localhost".into()],
            cors_origins: Vec::new(),
            max_concurrent_requests: 64,
            retry_after_s: 1,
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(60),
            max_connections: default_max_connections(),
            shutdown_grace: Duration::from_secs(10),
        }
    }
}

/// A configuration variable that does not parse.
#[derive(Debug, thiserror::Error)]
#[error("{variable}={value:?} is not valid: {expected}")]
pub struct ProtectionConfigError {
    pub variable: &'static str,
    pub value: String,
    pub expected: &'static str,
}

impl Protection {
    /// The defaults, overridden by `CAIR_ALLOWED_HOSTS` and `CAIR_CORS_ORIGINS` (comma
    /// separated), `CAIR_MAX_CONCURRENT_REQUESTS`, `CAIR_MAX_CONNECTIONS`,
    /// `CAIR_HEADER_READ_TIMEOUT_MS`, `CAIR_BODY_READ_TIMEOUT_MS` and `CAIR_RETRY_AFTER_S`.
    pub fn from_env() -> Result<Self, ProtectionConfigError> {
        Self::from_lookup(|name| std::env::var(name).ok())
    }

    /// [`Protection::from_env`] with another source of variables (tests).
    pub fn from_lookup(
        lookup: impl Fn(&str) -> Option<String>,
    ) -> Result<Self, ProtectionConfigError> {
        let mut protection = Self::default();
        let list = |value: String| {
            value
                .split(',')
                .map(|s| s.trim().to_ascii_lowercase())
                .filter(|s| !s.is_empty())
                .collect::<Vec<_>>()
        };
        if let Some(value) = lookup("CAIR_ALLOWED_HOSTS") {
            protection.allowed_hosts = list(value);
        }
        if let Some(value) = lookup("CAIR_CORS_ORIGINS") {
            protection.cors_origins = list(value);
        }
        let number = |variable: &'static str, min: u64| -> Result<Option<u64>, _> {
            match lookup(variable) {
                None => Ok(None),
                Some(value) => match value.trim().parse::<u64>() {
                    Ok(n) if n >= min => Ok(Some(n)),
                    _ => Err(ProtectionConfigError {
                        variable,
                        value,
                        expected: "a whole number, at least 1",
                    }),
                },
            }
        };
        if let Some(n) = number("CAIR_MAX_CONCURRENT_REQUESTS", 1)? {
            protection.max_concurrent_requests = n as usize;
        }
        if let Some(n) = number("CAIR_MAX_CONNECTIONS", 1)? {
            protection.max_connections = n as usize;
        }
        if let Some(n) = number("CAIR_HEADER_READ_TIMEOUT_MS", 1)? {
            protection.header_read_timeout = Duration::from_millis(n);
        }
        if let Some(n) = number("CAIR_BODY_READ_TIMEOUT_MS", 1)? {
            protection.body_read_timeout = Duration::from_millis(n);
        }
        if let Some(n) = number("CAIR_RETRY_AFTER_S", 0)? {
            protection.retry_after_s = n;
        }
        Ok(protection)
    }
}

/// Whether `host` (a name or an address, bracketed or not) is this machine's loopback.
pub fn is_loopback(host: &str) -> bool {
    host.eq_ignore_ascii_case("localhost")
        || host_name(host)
            .parse::<IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Refuses to listen on a non-loopback address unless the service checks tokens
/// (`authenticated`: an `--auth` file) or is told `insecure`: with no authentication,
/// anyone who can reach the port can read and delete voice profiles.
pub fn check_bind(host: &str, authenticated: bool, insecure: bool) -> Result<(), String> {
    let loopback = is_loopback(host);
    if loopback || authenticated || insecure {
        if !loopback && !authenticated {
            tracing::warn!(%host, "listening beyond loopback with no authentication (--insecure)");
        }
        return Ok(());
    }
    Err(format!(
        "refusing to listen on {host}: it is not a loopback address and no --auth file names the sites and their tokens; \
         pass --auth FILE (see `cair auth token`), or listen on 127.0.0.1, \
         or pass --insecure (CAIR_INSECURE=true) to accept that anyone on the network can use the services"
    ))
}

/// Three quarters of the process's open-file limit (Linux: `/proc/self/limits`), so the
/// cap is reached before `accept` fails; 768 when the limit cannot be read.
pub fn default_max_connections() -> usize {
    let soft = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("Max open files"))
                .and_then(|l| l.split_whitespace().nth(3).map(str::to_owned))
        })
        .and_then(|s| s.parse::<usize>().ok());
    match soft {
        Some(n) => (n / 4 * 3).clamp(16, 65_536),
        None => 768,
    }
}

/// A status's stable error name: `not_found`, `method_not_allowed`, ...
fn status_name(status: StatusCode) -> String {
    status
        .canonical_reason()
        .unwrap_or("error")
        .to_ascii_lowercase()
        .replace(['-', ' '], "_")
        .replace('\'', "")
}

/// Marks an error answer whose detail is safe to show even though it is a 5xx.
#[derive(Debug, Clone, Copy)]
struct PublicDetail;

fn refusal(status: StatusCode, error: &str, detail: String) -> Response {
    let mut response = crate::error_response(status, error, detail);
    response.extensions_mut().insert(PublicDetail);
    response
}

struct Guard {
    protection: Protection,
    slots: Arc<Semaphore>,
}

/// Wraps `router` in the middleware described in the module documentation.
pub fn protect(router: Router, protection: &Protection) -> Router {
    let guard = Arc::new(Guard {
        protection: protection.clone(),
        slots: Arc::new(Semaphore::new(protection.max_concurrent_requests.max(1))),
    });
    router.layer(axum::middleware::from_fn_with_state(guard, guard_request))
}

fn request_id(headers: &HeaderMap) -> String {
    headers
        .get(REQUEST_ID_HEADER)
        .and_then(|v| v.to_str().ok())
        .filter(|id| {
            !id.is_empty()
                && id.len() <= 64
                && id
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        })
        .map(str::to_owned)
        .unwrap_or_else(|| uuid::Uuid::new_v4().simple().to_string())
}

/// The host part of a `Host` value, without port or IPv6 brackets.
fn host_name(host: &str) -> &str {
    let host = host.trim();
    if host.parse::<IpAddr>().is_ok() {
        return host;
    }
    if let Some(rest) = host.strip_prefix('[') {
        return rest.split(']').next().unwrap_or(rest);
    }
    match host.rsplit_once(':') {
        Some((name, port)) if port.chars().all(|c| c.is_ascii_digit()) => name,
        _ => host,
    }
}

fn host_allowed(protection: &Protection, host: &str) -> bool {
    let name = host_name(host).trim_end_matches('.').to_ascii_lowercase();
    name.parse::<IpAddr>().is_ok()
        || protection
            .allowed_hosts
            .iter()
            .any(|allowed| allowed == "*" || *allowed == name)
}

/// Whether a browser origin may call: a configured one, or the service's own origin.
fn origin_allowed(protection: &Protection, origin: &str, host: Option<&str>) -> bool {
    let origin = origin.trim().to_ascii_lowercase();
    if protection
        .cors_origins
        .iter()
        .any(|allowed| allowed == "*" || *allowed == origin)
    {
        return true;
    }
    let authority = origin.split_once("://").map(|(_, rest)| rest);
    matches!((authority, host), (Some(a), Some(h)) if a == h.trim().to_ascii_lowercase())
}

fn cors_configured(protection: &Protection, origin: &str) -> bool {
    let origin = origin.trim().to_ascii_lowercase();
    protection
        .cors_origins
        .iter()
        .any(|allowed| allowed == "*" || *allowed == origin)
}

async fn guard_request(State(guard): State<Arc<Guard>>, request: Request, next: Next) -> Response {
    let id = request_id(request.headers());
    let protection = &guard.protection;
    let host = request
        .headers()
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned)
        .or_else(|| request.uri().authority().map(|a| a.to_string()));
    let origin = request
        .headers()
        .get(header::ORIGIN)
        .map(|v| v.to_str().unwrap_or("null").to_owned());

    let response = if let Some(host) = host.as_deref().filter(|h| !host_allowed(protection, h)) {
        refusal(
            StatusCode::MISDIRECTED_REQUEST,
            "host_not_allowed",
            format!(
                "Host {:?} is not one this service answers to; an operator adds names with CAIR_ALLOWED_HOSTS",
                host_name(host)
            ),
        )
    } else if let Some(origin) = origin
        .as_deref()
        .filter(|o| !origin_allowed(protection, o, host.as_deref()))
    {
        refusal(
            StatusCode::FORBIDDEN,
            "origin_not_allowed",
            format!(
                "cross-origin calls from {origin:?} are not allowed; an operator allows origins with CAIR_CORS_ORIGINS"
            ),
        )
    } else if request.method() == Method::OPTIONS
        && request
            .headers()
            .contains_key(header::ACCESS_CONTROL_REQUEST_METHOD)
    {
        // A CORS preflight from an allowed origin.
        let mut response = StatusCode::NO_CONTENT.into_response();
        let headers = response.headers_mut();
        headers.insert(
            header::ACCESS_CONTROL_ALLOW_METHODS,
            HeaderValue::from_static("GET, POST, PUT, DELETE"),
        );
        headers.insert(
            header::ACCESS_CONTROL_ALLOW_HEADERS,
            HeaderValue::from_static("authorization, content-type, x-request-id"),
        );
        headers.insert(
            header::ACCESS_CONTROL_MAX_AGE,
            HeaderValue::from_static("600"),
        );
        response
    } else {
        let permit = if request.uri().path() == "/health" {
            None
        } else {
            match guard.slots.clone().try_acquire_owned() {
                Ok(permit) => Some(permit),
                Err(_) => {
                    let mut response = refusal(
                        StatusCode::SERVICE_UNAVAILABLE,
                        "too_many_requests_in_flight",
                        format!(
                            "the service already serves its maximum of {} requests (CAIR_MAX_CONCURRENT_REQUESTS); retry after {} s",
                            protection.max_concurrent_requests, protection.retry_after_s
                        ),
                    );
                    if let Ok(value) = HeaderValue::from_str(&protection.retry_after_s.to_string())
                    {
                        response.headers_mut().insert(header::RETRY_AFTER, value);
                    }
                    return finish(response, &id).await;
                }
            }
        };
        let expired = Arc::new(AtomicBool::new(false));
        let request = with_body_deadline(request, protection.body_read_timeout, &expired);
        let response = next.run(request).await;
        drop(permit);
        if expired.load(Ordering::Relaxed) {
            // Whatever the handler made of the failed read (axum: 400), say what happened.
            refusal(
                StatusCode::REQUEST_TIMEOUT,
                "body_timeout",
                format!(
                    "the request's body did not arrive within {} ms (CAIR_BODY_READ_TIMEOUT_MS)",
                    protection.body_read_timeout.as_millis()
                ),
            )
        } else {
            response
        }
    };
    let mut response = finish(response, &id).await;
    if let Some(origin) = origin.filter(|o| cors_configured(protection, o))
        && let Ok(value) = HeaderValue::from_str(&origin)
    {
        let headers = response.headers_mut();
        headers.insert(header::ACCESS_CONTROL_ALLOW_ORIGIN, value);
        headers.insert(header::VARY, HeaderValue::from_static("origin"));
    }
    response
}

/// The error a body read fails with past its deadline.
#[derive(Debug, thiserror::Error)]
#[error("the request's body did not arrive in time")]
struct BodyTimeout;

/// `request` with a body that fails (and sets `expired`) once `timeout` has passed before
/// all of it arrived. A request that declares no body is left as it is.
fn with_body_deadline(request: Request, timeout: Duration, expired: &Arc<AtomicBool>) -> Request {
    let headers = request.headers();
    let declares_body = headers.contains_key(header::TRANSFER_ENCODING)
        || headers
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.trim() != "0");
    if !declares_body {
        return request;
    }
    let deadline = tokio::time::Instant::now() + timeout;
    let expired = expired.clone();
    let (parts, body) = request.into_parts();
    let chunks = futures_util::stream::unfold(Some(body.into_data_stream()), move |stream| {
        let expired = expired.clone();
        async move {
            let mut stream = stream?;
            match tokio::time::timeout_at(deadline, futures_util::StreamExt::next(&mut stream))
                .await
            {
                Ok(Some(chunk)) => Some((chunk, Some(stream))),
                Ok(None) => None,
                Err(_) => {
                    expired.store(true, Ordering::Relaxed);
                    Some((Err(axum::Error::new(BodyTimeout)), None))
                }
            }
        }
    });
    Request::from_parts(parts, Body::from_stream(chunks))
}

/// Largest error body that is rewritten; a larger one is replaced. Error details may quote
/// what the client sent (a name, a language), so this is about the largest JSON body.
const MAX_ERROR_BODY: usize = 4 << 20;

/// Longest text kept in an error answer's fields: a quoted megabyte would otherwise go back
/// to the client (and into the debug log) whole.
const MAX_ERROR_TEXT_CHARS: usize = 1000;

/// Cuts every text in an error answer to [`MAX_ERROR_TEXT_CHARS`], saying how long it was.
fn shorten_texts(value: &mut Value) {
    match value {
        Value::String(text) => {
            let chars = text.chars().count();
            if chars > MAX_ERROR_TEXT_CHARS {
                let kept: String = text.chars().take(MAX_ERROR_TEXT_CHARS).collect();
                *text = format!("{kept}... (cut: {chars} characters in all)");
            }
        }
        Value::Array(items) => items.iter_mut().for_each(shorten_texts),
        Value::Object(map) => map.values_mut().for_each(shorten_texts),
        _ => {}
    }
}

/// Adds the request id, makes error answers JSON and hides the detail of 5xx ones.
async fn finish(response: Response, id: &str) -> Response {
    let status = response.status();
    let mut response = if status.is_client_error() || status.is_server_error() {
        let (mut parts, body) = response.into_parts();
        let bytes = axum::body::to_bytes(body, MAX_ERROR_BODY).await;
        let too_long = bytes.is_err();
        let bytes = bytes.unwrap_or_default();
        let is_json = parts
            .headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.starts_with("application/json"));
        let mut object = is_json
            .then(|| serde_json::from_slice::<Value>(&bytes).ok())
            .flatten()
            .and_then(|v| match v {
                Value::Object(map) if map.contains_key("error") => Some(map),
                _ => None,
            })
            .unwrap_or_else(|| {
                let text = String::from_utf8_lossy(&bytes);
                let text: String = text.trim().chars().take(500).collect();
                let detail = if too_long {
                    format!(
                        "{} (the detail was too long to send)",
                        status.canonical_reason().unwrap_or("error")
                    )
                } else if text.is_empty() {
                    match status {
                        StatusCode::NOT_FOUND => "no such route".to_owned(),
                        StatusCode::METHOD_NOT_ALLOWED => {
                            let allow = parts
                                .headers
                                .get(header::ALLOW)
                                .and_then(|v| v.to_str().ok())
                                .unwrap_or("");
                            format!("this route does not take this method; it takes: {allow}")
                        }
                        _ => status.canonical_reason().unwrap_or("error").to_owned(),
                    }
                } else {
                    text
                };
                let mut map = Map::new();
                map.insert("error".into(), Value::from(status_name(status)));
                map.insert("detail".into(), Value::from(detail));
                map
            });
        object.values_mut().for_each(shorten_texts);
        if status.is_server_error() && parts.extensions.get::<PublicDetail>().is_none() {
            let hidden = object.get("detail").cloned().unwrap_or(Value::Null);
            tracing::error!(request_id = %id, %status, detail = %hidden, "request failed");
            object.insert(
                "detail".into(),
                Value::from(format!(
                    "the service could not answer; the server's log has the details under request id {id}"
                )),
            );
        }
        object.insert("request_id".into(), Value::from(id));
        let body = serde_json::to_vec(&Value::Object(object)).unwrap_or_default();
        parts.headers.remove(header::CONTENT_LENGTH);
        parts.headers.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        );
        Response::from_parts(parts, Body::from(body))
    } else {
        response
    };
    if let Ok(value) = HeaderValue::from_str(id) {
        response.headers_mut().insert(REQUEST_ID_HEADER, value);
    }
    // Answers hold names, transcripts and dialogue states: no cache keeps them unless a route
    // says otherwise (robots behind a school's proxy; the `/site/TOKEN` form has no
    // `Authorization` header, which is what keeps shared caches from storing an answer).
    response
        .headers_mut()
        .entry(header::CACHE_CONTROL)
        .or_insert(HeaderValue::from_static("no-store"));
    response
}

/// The open connections, to close the longest-idle one at the cap.
#[derive(Default)]
struct Connections {
    next_id: AtomicU64,
    open: Mutex<HashMap<u64, ConnectionEntry>>,
}

struct ConnectionEntry {
    in_flight: usize,
    idle_since: Instant,
    close: Arc<Notify>,
}

impl Connections {
    fn open(&self) -> (u64, Arc<Notify>) {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let close = Arc::new(Notify::new());
        let entry = ConnectionEntry {
            in_flight: 0,
            idle_since: Instant::now(),
            close: close.clone(),
        };
        self.lock().insert(id, entry);
        (id, close)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, ConnectionEntry>> {
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn len(&self) -> usize {
        self.lock().len()
    }

    fn busy(&self, id: u64) {
        if let Some(entry) = self.lock().get_mut(&id) {
            entry.in_flight += 1;
        }
    }

    fn idle(&self, id: u64) {
        if let Some(entry) = self.lock().get_mut(&id) {
            entry.in_flight = entry.in_flight.saturating_sub(1);
            entry.idle_since = Instant::now();
        }
    }

    fn closed(&self, id: u64) {
        self.lock().remove(&id);
    }

    /// Tells the connection idle the longest to close; false when every one is busy.
    fn close_longest_idle(&self) -> bool {
        let mut open = self.lock();
        let oldest = open
            .iter()
            .filter(|(_, e)| e.in_flight == 0)
            .min_by_key(|(_, e)| e.idle_since)
            .map(|(id, _)| *id);
        match oldest.and_then(|id| open.remove(&id)) {
            Some(entry) => {
                entry.close.notify_one();
                true
            }
            None => false,
        }
    }
}

/// Serves `router`, wrapped by [`protect`], on an already-bound listener until `shutdown`
/// resolves, then lets requests in flight finish (at most `shutdown_grace`). On a TLS
/// listener the handshake is bounded by the header-read timeout too.
pub async fn serve_protected(
    listener: impl Into<crate::Listener>,
    router: Router,
    protection: Protection,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let listener = listener.into();
    let app = protect(router, &protection);
    let connections = Arc::new(Connections::default());
    let (stop, stop_rx) = watch::channel(false);
    let mut tasks = tokio::task::JoinSet::new();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(protection.header_read_timeout)
        .keep_alive(true);
    tokio::pin!(shutdown);
    loop {
        while tasks.try_join_next().is_some() {}
        let accepted = tokio::select! {
            () = &mut shutdown => break,
            accepted = listener.tcp.accept() => accepted,
        };
        let stream = match accepted {
            Ok((stream, _)) => stream,
            Err(error) => {
                // Out of file descriptors (or a connection reset before accept): make room
                // and go on rather than stop serving.
                tracing::warn!(%error, "accept failed");
                if !connections.close_longest_idle() {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
                continue;
            }
        };
        if connections.len() >= protection.max_connections && !connections.close_longest_idle() {
            tracing::warn!(
                max = protection.max_connections,
                "every connection is busy; refusing a new one"
            );
            drop(stream);
            continue;
        }
        let _ = stream.set_nodelay(true);
        let (id, close) = connections.open();
        let service = {
            let (app, connections) = (app.clone(), connections.clone());
            tower::service_fn(move |request: hyper::Request<hyper::body::Incoming>| {
                let (app, connections) = (app.clone(), connections.clone());
                async move {
                    connections.busy(id);
                    let response = app.oneshot(request.map(Body::new)).await;
                    connections.idle(id);
                    response
                }
            })
        };
        let (connections, stop_rx, http) = (connections.clone(), stop_rx.clone(), http.clone());
        let tls = listener.tls.clone();
        let handshake_timeout = protection.header_read_timeout;
        tasks.spawn(async move {
            match tls {
                None => {
                    serve_connection(&http, TokioIo::new(stream), service, &close, stop_rx).await
                }
                Some(tls) => {
                    match tokio::time::timeout(handshake_timeout, tls.accept(stream)).await {
                        Ok(Ok(stream)) => {
                            serve_connection(&http, TokioIo::new(stream), service, &close, stop_rx)
                                .await;
                        }
                        Ok(Err(error)) => tracing::debug!(%error, "TLS handshake failed"),
                        Err(_) => tracing::debug!("TLS handshake timed out"),
                    }
                }
            }
            connections.closed(id);
        });
    }
    let _ = stop.send(true);
    let drained = tokio::time::timeout(protection.shutdown_grace, async {
        while tasks.join_next().await.is_some() {}
    })
    .await;
    if drained.is_err() {
        tracing::warn!("requests still in flight at the end of the shutdown grace; dropped");
    }
    Ok(())
}

/// Serves HTTP/1 on one accepted connection until it ends, is closed to make room
/// (`close`), or the service stops (then gracefully).
async fn serve_connection<I, S>(
    http: &hyper::server::conn::http1::Builder,
    io: I,
    service: S,
    close: &Notify,
    mut stop_rx: watch::Receiver<bool>,
) where
    I: hyper::rt::Read + hyper::rt::Write + Unpin + Send + 'static,
    S: tower::Service<hyper::Request<hyper::body::Incoming>, Response = Response>
        + Clone
        + Send
        + 'static,
    S::Future: Send + 'static,
    S::Error: std::error::Error + Send + Sync + 'static,
{
    let connection = http
        .serve_connection(io, hyper_util::service::TowerToHyperService::new(service))
        .with_upgrades();
    let stopped = async move {
        let _ = stop_rx.wait_for(|stop| *stop).await;
    };
    tokio::pin!(connection);
    tokio::select! {
        _ = connection.as_mut() => {}
        () = close.notified() => {}
        () = stopped => {
            connection.as_mut().graceful_shutdown();
            let _ = connection.as_mut().await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_texts_in_error_answers_are_cut_at_any_depth() {
        // Our shape, and OpenAI's (`{"error": {"message"}}`, as stt-server answers).
        let mut answer = serde_json::json!({
            "error": "bad_name",
            "detail": "é".repeat(5000),
            "nested": {"error": {"message": "x".repeat(1001), "code": 7}},
            "short": "as it was",
        });
        shorten_texts(&mut answer);
        let detail = answer["detail"].as_str().unwrap();
        assert_eq!(
            detail.chars().filter(|&c| c == 'é').count(),
            MAX_ERROR_TEXT_CHARS
        );
        assert!(
            detail.ends_with("(cut: 5000 characters in all)"),
            "{detail:.40}"
        );
        let message = answer["nested"]["error"]["message"].as_str().unwrap();
        assert!(message.ends_with("(cut: 1001 characters in all)"));
        assert_eq!(answer["nested"]["error"]["code"], 7);
        assert_eq!(answer["short"], "as it was");
        assert_eq!(answer["error"], "bad_name");
    }

    #[test]
    fn hosts_ip_literals_and_allowed_names_pass() {
        let p = Protection::default();
        for host in [
            "127.0.0.1:5000",
            "localhost:5000",
            "LOCALHOST",
            "[::1]:5000",
            "10.0.0.7",
        ] {
            assert!(host_allowed(&p, host), "{host}");
        }
        for host in ["evil.example:5000", "localhost.evil.example", "hub"] {
            assert!(!host_allowed(&p, host), "{host}");
        }
    }

    #[test]
    fn origins_need_configuration_or_the_same_host() {
        let mut p = Protection::default();
        assert!(!origin_allowed(
            &p,
            "http://evil.example",
            Some("127.0.0.1:5000")
        ));
        assert!(!origin_allowed(&p, "null", Some("127.0.0.1:5000")));
        assert!(origin_allowed(
            &p,
            "http://127.0.0.1:5000",
            Some("127.0.0.1:5000")
        ));
        p.cors_origins = vec!["https://app.example".into()];
        assert!(origin_allowed(&p, "https://app.example", None));
    }

    #[test]
    fn env_values_are_validated() {
        let p = Protection::from_lookup(|name| match name {
            "CAIR_ALLOWED_HOSTS" => Some("hub, Registration".into()),
            "CAIR_MAX_CONCURRENT_REQUESTS" => Some("8".into()),
            _ => None,
        })
        .unwrap();
        assert_eq!(p.allowed_hosts, ["hub", "registration"]);
        assert_eq!(p.max_concurrent_requests, 8);
        let err = Protection::from_lookup(|name| {
            (name == "CAIR_MAX_CONNECTIONS").then(|| "lots".to_owned())
        })
        .unwrap_err();
        assert!(err.to_string().contains("CAIR_MAX_CONNECTIONS"));
    }

    #[test]
    fn only_loopback_binds_without_insecure() {
        for host in ["127.0.0.1", "::1", "localhost", "127.0.0.2"] {
            assert!(check_bind(host, false, false).is_ok(), "{host}");
        }
        for host in ["0.0.0.0", "::", "192.168.1.4"] {
            let err = check_bind(host, false, false).unwrap_err();
            assert!(
                err.contains("--insecure") && err.contains("--auth"),
                "{err}"
            );
            assert!(check_bind(host, false, true).is_ok());
            assert!(check_bind(host, true, false).is_ok());
        }
    }

    #[test]
    fn status_names_are_snake_case() {
        assert_eq!(status_name(StatusCode::NOT_FOUND), "not_found");
        assert_eq!(
            status_name(StatusCode::PAYLOAD_TOO_LARGE),
            "payload_too_large"
        );
    }
}
