//! `GET /ready`: whether a service can do its work now, as opposed to `/health` (the process
//! answers). Each service names its checks (database writable, a service it calls
//! reachable); the checks run at once, each bounded by [`CHECK_TIMEOUT`], and each outcome
//! (a timeout too) is reused for [`CHECK_REUSE`], one run of a check at a time.
//! 200 `{"status": "ready", "checks": {name: "ok"}}`, or 503 `not_ready` naming the failing
//! checks. A check marked [`Check::optional`] (a service the work can go on without) is
//! reported, `"failing"`, but does not make the service unready. The reasons (addresses,
//! errors) go to the log, not to the caller: `/ready` needs no token.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::Mutex;

use axum::Extension;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use utoipa_axum::router::UtoipaMethodRouterExt;

use crate::openapi::{OpenApiRouter, routes};
use serde_json::{Map, Value, json};

/// The longest one check may take before it counts as failed.
pub const CHECK_TIMEOUT: Duration = Duration::from_secs(2);

/// How long a check's outcome is reused: `/ready` needs no token, so a flood of calls must not
/// become a flood of database transactions or calls to other services.
pub const CHECK_REUSE: Duration = Duration::from_secs(1);

type CheckFuture = Pin<Box<dyn Future<Output = Result<(), String>> + Send>>;

/// One named readiness check: `Ok`, or why not.
#[derive(Clone)]
pub struct Check {
    name: &'static str,
    required: bool,
    run: Arc<dyn Fn() -> CheckFuture + Send + Sync>,
}

impl std::fmt::Debug for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Check").field("name", &self.name).finish()
    }
}

impl Check {
    /// A check from an async function.
    pub fn new<F, Fut>(name: &'static str, run: F) -> Self
    where
        F: Fn() -> Fut + Send + Sync + 'static,
        Fut: Future<Output = Result<(), String>> + Send + 'static,
    {
        Self {
            name,
            required: true,
            run: Arc::new(move || Box::pin(run())),
        }
    }

    /// The same check, reported but not required: its failure leaves the service ready.
    pub fn optional(self) -> Self {
        Self {
            required: false,
            ..self
        }
    }

    /// The same check bounded by [`CHECK_TIMEOUT`], its outcome (a timeout too) reused for
    /// `ttl` after each run, and run by one caller at a time (the others wait for its outcome).
    pub fn reused_for(self, ttl: Duration) -> Self {
        type Last = Option<(Instant, Result<(), String>)>;
        let last: Arc<Mutex<Last>> = Arc::default();
        let run = self.run.clone();
        Self {
            run: Arc::new(move || {
                let (last, run) = (last.clone(), run.clone());
                Box::pin(async move {
                    let mut last = last.lock().await;
                    if let Some((at, outcome)) = last.as_ref()
                        && at.elapsed() < ttl
                    {
                        return outcome.clone();
                    }
                    let outcome = match tokio::time::timeout(CHECK_TIMEOUT, run()).await {
                        Ok(outcome) => outcome,
                        Err(_) => Err(format!("no answer within {CHECK_TIMEOUT:?}")),
                    };
                    *last = Some((Instant::now(), outcome.clone()));
                    outcome
                })
            }),
            ..self
        }
    }

    /// `GET {base_url}/health` answers 2xx.
    pub fn http_health(name: &'static str, client: reqwest::Client, base_url: &str) -> Self {
        let url = format!("{}/health", base_url.trim_end_matches('/'));
        Self::new(name, move || {
            let (client, url) = (client.clone(), url.clone());
            async move {
                let response = client
                    .get(&url)
                    .timeout(CHECK_TIMEOUT)
                    .send()
                    .await
                    .map_err(|e| format!("{url} unreachable: {e}"))?;
                if response.status().is_success() {
                    Ok(())
                } else {
                    Err(format!("{url} answered {}", response.status()))
                }
            }
        })
    }
}

/// `GET /ready` running `checks` (none: ready as soon as it answers).
pub fn ready_router<S: Clone + Send + Sync + 'static>(
    service: &'static str,
    checks: Vec<Check>,
) -> OpenApiRouter<S> {
    let checks = ServiceChecks {
        service,
        checks: Arc::new(
            checks
                .into_iter()
                .map(|c| c.reused_for(CHECK_REUSE))
                .collect(),
        ),
    };
    OpenApiRouter::new().routes(routes!(ready).layer(Extension(checks)))
}

/// The checks `/ready` runs, and whose they are.
#[derive(Clone)]
struct ServiceChecks {
    service: &'static str,
    checks: Arc<Vec<Check>>,
}

/// Readiness: every check of this service, named `ok` or `failing`.
#[utoipa::path(get, path = "/ready", tag = "operations",
    responses(
        (status = 200, description = "`{\"status\": \"ready\", \"checks\": {name: \"ok\" | \"failing\"}}` (a failing check is optional)", content_type = "application/json"),
        (status = 503, description = "`not_ready`: a required check fails (named in `checks`; the reasons are in the log)", body = crate::ErrorBody)))]
async fn ready(Extension(checks): Extension<ServiceChecks>) -> Response {
    readiness(checks.service, &checks.checks).await
}

async fn readiness(service: &'static str, checks: &[Check]) -> Response {
    // Each check is bounded by `reused_for` (`ready_router` wraps every one).
    let outcomes = futures_util::future::join_all(
        checks
            .iter()
            .map(|check| async move { (check, (check.run)().await) }),
    )
    .await;
    let mut states = Map::new();
    let mut failures = Vec::new();
    for (check, outcome) in outcomes {
        match outcome {
            Ok(()) => {
                states.insert(check.name.into(), "ok".into());
            }
            Err(reason) => {
                tracing::warn!(service, check = check.name, %reason, required = check.required, "readiness check failing");
                states.insert(check.name.into(), "failing".into());
                if check.required {
                    failures.push(check.name);
                }
            }
        }
    }
    if failures.is_empty() {
        return axum::Json(json!({"status": "ready", "service": service, "checks": states}))
            .into_response();
    }
    let body = json!({
        "error": "not_ready",
        "detail": format!("failing: {} (the reasons are in the service's log)", failures.join(", ")),
        "service": service,
        "checks": Value::Object(states),
    });
    (StatusCode::SERVICE_UNAVAILABLE, axum::Json(body)).into_response()
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::Request;
    use tower::ServiceExt;

    async fn call(checks: Vec<Check>) -> (StatusCode, Value) {
        let app: axum::Router = ready_router("test", checks).into();
        let response = app
            .oneshot(Request::get("/ready").body(Body::empty()).unwrap())
            .await
            .unwrap();
        let status = response.status();
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        (status, serde_json::from_slice(&bytes).unwrap())
    }

    #[tokio::test]
    async fn every_check_is_named_and_one_failure_is_not_ready() {
        let ok = Check::new("database", || async { Ok(()) });
        let (status, body) = call(vec![ok.clone()]).await;
        assert_eq!(status, StatusCode::OK);
        assert_eq!(body["checks"]["database"], "ok");

        let down = Check::new("registration", || async { Err("refused".to_owned()) });
        let (status, body) = call(vec![ok, down]).await;
        assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(body["error"], "not_ready");
        assert_eq!(body["checks"]["database"], "ok");
        assert_eq!(body["checks"]["registration"], "failing");
        let detail = body["detail"].as_str().unwrap();
        assert!(detail.contains("registration"), "{body}");
        assert!(
            !detail.contains("refused"),
            "reasons stay in the log: {body}"
        );
    }

    #[tokio::test]
    async fn an_optional_check_is_reported_but_not_required() {
        let ok = Check::new("dialogue_manager", || async { Ok(()) });
        let down = Check::new("plan_manager", || async { Err("refused".to_owned()) }).optional();
        let (status, body) = call(vec![ok.clone(), down.clone()]).await;
        assert_eq!(status, StatusCode::OK, "{body}");
        assert_eq!(body["checks"]["plan_manager"], "failing", "{body}");
        let required_down = Check::new("dialogue_manager", || async { Err("x".to_owned()) });
        let (status, body) = call(vec![required_down, down]).await;
        assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{body}");
        assert_eq!(
            body["detail"],
            "failing: dialogue_manager (the reasons are in the service's log)"
        );
    }

    #[tokio::test]
    async fn a_check_that_hangs_fails_at_the_timeout() {
        let hangs = Check::new("slow", std::future::pending);
        let started = std::time::Instant::now();
        let (status, body) = call(vec![hangs]).await;
        assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(body["checks"]["slow"], "failing");
        assert!(started.elapsed() < CHECK_TIMEOUT * 2);
    }

    #[tokio::test]
    async fn an_outcome_is_reused_for_a_second() {
        let runs = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let counted = runs.clone();
        let check = Check::new("database", move || {
            counted.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            async { Ok(()) }
        });
        let app: axum::Router = ready_router("test", vec![check]).into();
        for _ in 0..20 {
            let response = app
                .clone()
                .oneshot(Request::get("/ready").body(Body::empty()).unwrap())
                .await
                .unwrap();
            assert_eq!(response.status(), StatusCode::OK);
        }
        assert_eq!(runs.load(std::sync::atomic::Ordering::SeqCst), 1);
        tokio::time::sleep(CHECK_REUSE + Duration::from_millis(50)).await;
        let response = app
            .oneshot(Request::get("/ready").body(Body::empty()).unwrap())
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK);
        assert_eq!(runs.load(std::sync::atomic::Ordering::SeqCst), 2);
    }
}
