//! What every CAIR-rs HTTP service shares, so each service stays a thin layer.
//!
//! - [`ErrorBody`] and [`error_response`]: the one JSON error shape `{"error", "detail"}`
//!   every service answers with; each service keeps its own error enum and converts.
//! - [`ServiceError`] and [`service_error_response`]: a service error enum's status and name
//!   answered in that shape, logged once (server errors as errors, rejections as info).
//! - [`body_error_name`]: the name of a body that could not be read (too large or cut).
//! - [`Json`]: a JSON extractor whose rejection uses that shape (axum's default answers
//!   plain text).
//! - [`health_router`]: `GET /health` (the process answers); [`ready::ready_router`]:
//!   `GET /ready` (the service's own checks: database writable, services it calls reachable).
//! - [`init_tracing`], [`shutdown_signal`] and [`serve`]: structured logs, graceful
//!   shutdown on SIGTERM or Ctrl-C, and serving an already-bound listener (tests bind
//!   `127.0.0.1:0` and call the same function as `main`).
//! - [`tls`]: optional TLS (`--tls-cert`, `--tls-key`) on any service's [`Listener`].
//! - [`ListenArgs`]: `--host`, `--insecure`, TLS and `--log-format`, flattened by every service
//!   binary, whose `bind` refuses a non-loopback address without authentication or `--insecure`.
//! - [`openapi`]: the OpenAPI document of a service, from its handlers, at `GET /openapi.json`.
//! - [`files::read_text_capped`]: an operator's text file, read to a bound.
//!
//! It owns no service logic.

use std::future::Future;

pub mod auth;
pub mod files;
pub mod openapi;
pub mod protect;
pub mod ready;
pub mod tls;

pub use tls::Listener;

use axum::Router;
use axum::extract::rejection::JsonRejection;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use openapi::OpenApiRouter;
use serde::{Deserialize, Serialize};

/// The body of every error answer of every service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// A short, stable, machine-readable name of the problem (`"bad_json"`, ...).
    pub error: String,
    /// A human-readable explanation naming what is wrong.
    pub detail: String,
}

/// An error answer with the shared JSON shape.
pub fn error_response(status: StatusCode, error: &str, detail: impl Into<String>) -> Response {
    let body = ErrorBody {
        error: error.to_owned(),
        detail: detail.into(),
    };
    (status, axum::Json(body)).into_response()
}

/// A service's error enum: each variant one HTTP status and one stable name.
pub trait ServiceError: std::fmt::Display {
    /// The HTTP status of the error.
    fn status_code(&self) -> StatusCode;
    /// A short, stable name of the problem (the JSON `error`).
    fn name(&self) -> &str;
}

/// The answer to a [`ServiceError`]: its status, `{"error": name, "detail": message}`; logged
/// as an error when the service is at fault (5xx), else as a rejected request.
pub fn service_error_response(error: &impl ServiceError) -> Response {
    let status = error.status_code();
    if status.is_server_error() {
        tracing::error!(error = %error, "request failed");
    } else {
        log_rejection(status, error.name(), error);
    }
    error_response(status, error.name(), error.to_string())
}

/// Logs a refused request: its status and error name at INFO, its detail (which may name a
/// speaker or quote a transcript) only at DEBUG, so INFO logs hold no personal data.
pub fn log_rejection(status: StatusCode, name: &str, detail: &dyn std::fmt::Display) {
    tracing::info!(status = status.as_u16(), error = name, "request rejected");
    tracing::debug!(error = name, %detail, "request rejected: detail");
}

/// The name of a request body that could not be read, by the status axum chose:
/// `body_too_large` over the limit (413), else `bad_body`.
pub fn body_error_name(status: StatusCode) -> &'static str {
    if status == StatusCode::PAYLOAD_TOO_LARGE {
        "body_too_large"
    } else {
        "bad_body"
    }
}

/// A JSON body extractor whose rejection answers with [`ErrorBody`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Json<T>(pub T);

impl<S, T> FromRequest<S> for Json<T>
where
    axum::Json<T>: FromRequest<S, Rejection = JsonRejection>,
    S: Send + Sync,
{
    type Rejection = Response;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        match axum::Json::<T>::from_request(req, state).await {
            Ok(axum::Json(value)) => Ok(Json(value)),
            Err(rejection) => Err(json_rejection_response(&rejection)),
        }
    }
}

impl<T: Serialize> IntoResponse for Json<T> {
    fn into_response(self) -> Response {
        axum::Json(self.0).into_response()
    }
}

/// The answers of a [`Json`] body that cannot be read, for a handler's OpenAPI responses
/// (`responses(..., JsonBodyRejections)`); a body with missing or mistyped fields is the
/// handler's own 422 (`invalid_json_fields`), listed with its other 422s.
#[derive(utoipa::IntoResponses)]
pub enum JsonBodyRejections {
    /// Not JSON.
    #[response(status = 400, description = "`bad_json`: the body is not JSON")]
    BadJson(ErrorBody),
    /// Over the service's body limit.
    #[response(
        status = 413,
        description = "`body_too_large`: over the body size limit"
    )]
    TooLarge(ErrorBody),
    /// No JSON content type.
    #[response(
        status = 415,
        description = "`not_json`: the content type is not application/json"
    )]
    NotJson(ErrorBody),
}

/// Maps axum's JSON rejection to the shared shape, keeping its status and explanation.
pub fn json_rejection_response(rejection: &JsonRejection) -> Response {
    let error = match rejection {
        JsonRejection::JsonDataError(_) => "invalid_json_fields",
        JsonRejection::JsonSyntaxError(_) => "bad_json",
        JsonRejection::MissingJsonContentType(_) => "not_json",
        _ => "bad_body",
    };
    error_response(rejection.status(), error, rejection.body_text())
}

/// `GET /health`: `{"status": "ok", "service": NAME, "version": ...}`.
pub fn health_router<S: Clone + Send + Sync + 'static>(service: &'static str) -> OpenApiRouter<S> {
    health_router_with(service, serde_json::Map::new())
}

/// `GET /health` answering `{"status": "ok", "service": ..., "version": ..., ...details}`: a
/// service adds what an operator needs to know about it (e.g. its speech-to-text engine).
pub fn health_router_with<S: Clone + Send + Sync + 'static>(
    service: &'static str,
    details: serde_json::Map<String, serde_json::Value>,
) -> OpenApiRouter<S> {
    let mut body = serde_json::Map::new();
    body.insert("status".into(), "ok".into());
    body.insert("service".into(), service.into());
    body.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    body.extend(details);
    // Serialised once: the answer never changes (a map of JSON values always serialises).
    let body = HealthBody(axum::body::Bytes::from(
        serde_json::to_vec(&body).unwrap_or_else(|_| b"{}".to_vec()),
    ));
    use utoipa_axum::router::UtoipaMethodRouterExt;
    OpenApiRouter::new().routes(openapi::routes!(health).layer(axum::Extension(body)))
}

/// The fixed answer of `/health`, built once.
#[derive(Clone)]
struct HealthBody(axum::body::Bytes);

/// Liveness: the process answers, with its service name, version and engine details.
#[utoipa::path(get, path = "/health", tag = "operations",
    responses((status = 200, description = "`{\"status\": \"ok\", \"service\", \"version\", ...details}`", content_type = "application/json")))]
async fn health(axum::Extension(HealthBody(body)): axum::Extension<HealthBody>) -> Response {
    (
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        body,
    )
        .into_response()
}

/// How log events are written on stderr.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// One human-readable line an event.
    #[default]
    Text,
    /// One JSON object a line (timestamp, level, target, fields), for log collectors.
    Json,
}

/// The `--log-format` flag every binary flattens.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::Args)]
pub struct LogArgs {
    /// Log format on stderr: text or json (one object a line).
    #[arg(long, env = "CAIR_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

/// Sets up structured logs on stderr in `format`, filtered by `RUST_LOG` (default `info`).
/// Calling it twice is harmless (the second call keeps the first set-up).
pub fn init_tracing(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().try_init(),
    };
}

/// Resolves on SIGTERM (what `docker stop` sends) or Ctrl-C.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
    tracing::info!("shutdown signal received");
}

/// Where a service binary listens, beside its own `--port`: the flags every service flattens.
#[derive(Debug, Clone, clap::Args)]
pub struct ListenArgs {
    /// Address to listen on. Beyond loopback needs an `--auth` file (where the service has
    /// one) or `--insecure`.
    #[arg(long, env = "CAIR_HOST", default_value = "127.0.0.1")]
    pub host: String,
    /// Listen on a non-loopback address although no authentication protects the service.
    #[arg(
        long,
        env = "CAIR_INSECURE",
        action = clap::ArgAction::Set,
        num_args = 0..=1,
        require_equals = true,
        default_value_t = false,
        default_missing_value = "true",
        value_name = "BOOL",
        value_parser = clap::builder::BoolishValueParser::new()
    )]
    pub insecure: bool,
    /// Optional TLS on this service's port.
    #[command(flatten)]
    pub tls: tls::TlsArgs,
    #[command(flatten)]
    pub log: LogArgs,
}

impl ListenArgs {
    /// Binds `port` on `--host`, refusing an address beyond loopback unless the service is
    /// `authenticated` (it was given an auth file) or `--insecure` was passed.
    pub async fn bind(&self, port: u16, authenticated: bool) -> std::io::Result<Listener> {
        self.check(authenticated)?;
        bind(&self.host, port, &self.tls).await
    }

    /// The address rule of [`bind`](Self::bind) alone, for a service that loads models first:
    /// a refused address then fails before the seconds of loading.
    pub fn check(&self, authenticated: bool) -> std::io::Result<()> {
        protect::check_bind(&self.host, authenticated, self.insecure)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    }
}

/// A service binary's listener: `host:port` bound, with TLS when `tls` names a certificate
/// (checked first, so a bad certificate fails before the port is taken).
pub async fn bind(host: &str, port: u16, tls: &tls::TlsArgs) -> std::io::Result<Listener> {
    let acceptor = tls
        .acceptor()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let listener = tokio::net::TcpListener::bind((host, port))
        .await
        .map_err(|e| {
            std::io::Error::new(e.kind(), format!("cannot listen on {host}:{port}: {e}"))
        })?;
    Ok(Listener::new(listener, acceptor))
}

/// A service binary's exit status: `result`'s error, if any, on stderr after the service's
/// name (`{:#}`, so an `anyhow` error shows its causes).
pub fn exit_code<E>(service: &str, result: Result<(), E>) -> std::process::ExitCode
where
    E: AsRef<dyn std::error::Error + Send + Sync + 'static>,
{
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("{service}: {}", error_text(error.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

/// An error and its causes, `outer: inner: ...`, each said once: many messages quote their
/// cause already (`cannot read FILE: {source}`), which printed the OS error twice.
pub fn error_text(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(inner) = cause {
        let part = inner.to_string();
        if !text.ends_with(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        cause = inner.source();
    }
    text
}

/// Serves `router` on an already-bound listener (plain, or TLS) until `shutdown` resolves,
/// then lets requests in flight finish; with the limits of [`protect::Protection::from_env`].
pub async fn serve(
    listener: impl Into<Listener>,
    router: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let protection = protect::Protection::from_env()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    protect::serve_protected(listener.into(), router, protection, shutdown).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_chain_says_each_cause_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("cannot read sites.toml: {source}")]
        struct Quoting {
            source: std::io::Error,
        }
        #[derive(Debug, thiserror::Error)]
        #[error("starting the hub")]
        struct Outer(#[source] Quoting);
        let missing = || std::io::Error::from(std::io::ErrorKind::NotFound);
        let text = error_text(&Outer(Quoting { source: missing() }));
        assert_eq!(
            text,
            format!("starting the hub: cannot read sites.toml: {}", missing())
        );
        // A cause its message does not quote is added.
        #[derive(Debug, thiserror::Error)]
        #[error("cannot read sites.toml")]
        struct Plain(#[source] std::io::Error);
        assert_eq!(
            error_text(&Plain(missing())),
            format!("cannot read sites.toml: {}", missing())
        );
    }
    use axum::body::Body;
    use axum::routing::post;
    use tower::ServiceExt;

    #[tokio::test]
    async fn health_answers_ok() {
        let app: Router = health_router("test-service").into();
        let response = app
            .oneshot(Request::get("/health").body(Body::empty()).unwrap())
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK);
    }

    #[tokio::test]
    async fn json_rejection_uses_the_shared_shape() {
        async fn echo(Json(v): Json<serde_json::Value>) -> Json<serde_json::Value> {
            Json(v)
        }
        let app = Router::new().route("/", post(echo));
        let response = app
            .oneshot(
                Request::post("/")
                    .header("content-type", "application/json")
                    .body(Body::from("{not json"))
                    .unwrap(),
            )
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::BAD_REQUEST);
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        let body: ErrorBody = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(body.error, "bad_json");
        assert!(!body.detail.is_empty());
    }
}
