//! `GET /ready`: whether a service can do its work now, as opposed to `/health` (the process
//! answers). Each service names its checks (database writable, a service it calls
//! reachable); every check runs on each call, at once, each bounded by [`CHECK_TIMEOUT`].
//! 200 `{"status": "ready", "checks": {name: "ok"}}`, or 503 `not_ready` naming the failing
//! checks (the reasons go to the log, not to the caller).

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde_json::{Map, Value, json};

/// The longest one check may take before it counts as failed.
pub const CHECK_TIMEOUT: Duration = Duration::from_secs(2);

type CheckFuture = Pin<Box<dyn Future<Output = Result<(), String>> + Send>>;

/// One named readiness check: `Ok`, or why not.
#[derive(Clone)]
pub struct Check {
    name: &'static str,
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
            run: Arc::new(move || Box::pin(run())),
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
) -> Router<S> {
    let checks = Arc::new(checks);
    Router::new().route(
        "/ready",
        get(move || {
            let checks = checks.clone();
            async move { readiness(service, &checks).await }
        }),
    )
}

async fn readiness(service: &'static str, checks: &[Check]) -> Response {
    let outcomes = futures_util::future::join_all(checks.iter().map(|check| async move {
        let outcome = match tokio::time::timeout(CHECK_TIMEOUT, (check.run)()).await {
            Ok(outcome) => outcome,
            Err(_) => Err(format!("no answer within {CHECK_TIMEOUT:?}")),
        };
        (check.name, outcome)
    }))
    .await;
    let mut states = Map::new();
    let mut failures = Vec::new();
    for (name, outcome) in outcomes {
        match outcome {
            Ok(()) => {
                states.insert(name.into(), "ok".into());
            }
            Err(reason) => {
                states.insert(name.into(), "failing".into());
                failures.push(format!("{name}: {reason}"));
            }
        }
    }
    if failures.is_empty() {
        return axum::Json(json!({"status": "ready", "service": service, "checks": states}))
            .into_response();
    }
    let body = json!({
        "error": "not_ready",
        "detail": failures.join("; "),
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
        let app: Router = ready_router("test", checks);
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
        assert!(
            body["detail"].as_str().unwrap().contains("refused"),
            "{body}"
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
}
