//! A running service's `/openapi.json` checked against the service itself: every documented
//! operation is routed (not the router's bare 404 or 405) and answers a bodyless or `{}`
//! request with a status its description lists.

use std::time::Duration;

use serde_json::Value;

/// The value put in every `{parameter}` of a documented path: an id no test creates.
const UNKNOWN_ID: &str = "openapi-check-0000";

/// Fetches `base/openapi.json`, calls every documented operation once and fails the test
/// naming the first operation that is not routed or answers an undocumented status. Returns
/// the number of operations called.
pub async fn check_documented_routes(base: &str) -> usize {
    let http = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .build()
        .expect("HTTP client");
    let (status, document) = crate::http::get(&http, &format!("{base}/openapi.json")).await;
    assert_eq!(status, 200, "{base}/openapi.json: {document}");
    let version = document["openapi"].as_str().unwrap_or_default();
    assert!(version.starts_with("3."), "not OpenAPI 3: {version:?}");
    assert!(
        document["info"]["title"]
            .as_str()
            .is_some_and(|t| !t.is_empty()),
        "untitled document"
    );
    let paths = document["paths"]
        .as_object()
        .unwrap_or_else(|| panic!("{base}/openapi.json has no paths"));
    for operations in ["/health", "/ready", "/openapi.json"] {
        assert!(paths.contains_key(operations), "{operations} undocumented");
    }
    let mut called = 0;
    for (path, item) in paths {
        let item = item.as_object().expect("a path item is an object");
        for (method, operation) in item {
            let Ok(method) = reqwest::Method::from_bytes(method.to_uppercase().as_bytes()) else {
                continue;
            };
            if !matches!(
                method,
                reqwest::Method::GET
                    | reqwest::Method::POST
                    | reqwest::Method::PUT
                    | reqwest::Method::DELETE
                    | reqwest::Method::PATCH
            ) {
                continue;
            }
            let documented = documented_statuses(operation);
            assert!(
                !documented.is_empty(),
                "{method} {path}: no responses documented"
            );
            let url = format!("{base}{}", fill_parameters(path));
            let mut request = http.request(method.clone(), &url);
            if method != reqwest::Method::GET {
                request = request
                    .header("content-type", "application/json")
                    .body("{}");
            }
            let response = request
                .send()
                .await
                .unwrap_or_else(|e| panic!("{method} {url}: {e}"));
            let status = response.status().as_u16();
            let streaming = response
                .headers()
                .get("content-type")
                .and_then(|v| v.to_str().ok())
                .is_some_and(|v| v.starts_with("text/event-stream"));
            // An event stream never ends: its status and type are the answer.
            let text = if streaming {
                String::new()
            } else {
                response.text().await.unwrap_or_default()
            };
            assert_ne!(
                status, 405,
                "{method} {path}: the router refuses the method"
            );
            if status == 404 {
                let body: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
                assert!(
                    body["error"].is_string(),
                    "{method} {path}: 404 from the router, not from a handler: {text:?}"
                );
            }
            assert!(
                documented
                    .iter()
                    .any(|d| d == &status.to_string() || d == "default"),
                "{method} {path} answered {status} ({text:.200}), documented: {documented:?}"
            );
            called += 1;
        }
    }
    called
}

fn documented_statuses(operation: &Value) -> Vec<String> {
    operation["responses"]
        .as_object()
        .map(|responses| responses.keys().cloned().collect())
        .unwrap_or_default()
}

/// `/profiles/{id}` → `/profiles/openapi-check-0000`.
fn fill_parameters(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    let mut rest = path;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        match rest[open..].find('}') {
            Some(close) => {
                out.push_str(UNKNOWN_ID);
                rest = &rest[open + close + 1..];
            }
            None => {
                rest = &rest[open..];
                break;
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::fill_parameters;

    #[test]
    fn parameters_are_filled() {
        assert_eq!(
            fill_parameters("/profiles/{id}/enrollment"),
            "/profiles/openapi-check-0000/enrollment"
        );
        assert_eq!(fill_parameters("/health"), "/health");
        assert_eq!(
            fill_parameters("/a/{b}/{c}"),
            "/a/openapi-check-0000/openapi-check-0000"
        );
    }
}
