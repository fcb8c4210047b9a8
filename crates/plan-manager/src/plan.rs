//! `POST /plan`: the requests carried by one turn's utterances.

use axum::extract::State;
use serde_json::Value;
use service_api::plan::{PlanRequest, PlanResponse};
use service_kit::openapi::{OpenApiRouter, routes};
use service_kit::{ErrorBody, Json};

use crate::AppState;
use crate::error::PlanError;
use crate::intent::Language;

pub(crate) fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(plan))
}

/// Reads the utterances from the last to the first and answers the first request found:
/// when several people ask for something in one turn, the latest request is the one the
/// robot answers (the client runs one plan per turn, and the latest is the freshest).
///
/// `plan` and `plan_sentence` are `""`, `action` and `profile_id` null and `parameters`
/// empty when no utterance asks for anything.
#[utoipa::path(post, path = "/plan", tag = "plans",
    request_body = PlanRequest,
    responses(
        (status = 200, description = "The plan of the latest request, or none", body = PlanResponse),
        (status = 400, description = "`bad_json`: not JSON", body = ErrorBody),
        (status = 413, description = "`body_too_large`", body = ErrorBody),
        (status = 415, description = "`not_json`: no JSON content type", body = ErrorBody),
        (status = 422, description = "`unknown_language`, `no_utterances`, `empty_profile_id`, `invalid_json_fields`", body = ErrorBody)))]
async fn plan(
    State(state): State<AppState>,
    Json(body): Json<PlanRequest>,
) -> Result<Json<PlanResponse>, PlanError> {
    let language: Language = body.language.parse()?;
    if body.utterances.is_empty() {
        return Err(PlanError::NoUtterances);
    }
    if let Some(index) = body
        .utterances
        .iter()
        .position(|u| u.profile_id.trim().is_empty())
    {
        return Err(PlanError::EmptyProfileId(index));
    }
    let found = body.utterances.iter().rev().find_map(|utterance| {
        state
            .recognizer
            .recognize_in_session(&utterance.text, language)
            .map(|request| (utterance, request))
    });
    let Some((utterance, request)) = found else {
        return Ok(Json(PlanResponse::default()));
    };
    // Speaker ids (and words) only at DEBUG: INFO logs hold no personal data.
    tracing::info!(action = %request.action, "request recognised");
    tracing::debug!(plan = %request.plan, "request recognised: plan");
    tracing::debug!(speaker = %utterance.profile_id, "request recognised from");
    let parameters = request
        .parameters
        .into_iter()
        .map(|(key, value)| (key.to_owned(), Value::String(value)))
        .collect();
    Ok(Json(PlanResponse {
        plan: request.plan,
        plan_sentence: request.plan_sentence,
        action: Some(request.action.name().to_owned()),
        parameters,
        profile_id: Some(utterance.profile_id.clone()),
    }))
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::{Request, StatusCode, header};
    use serde_json::json;
    use service_kit::ErrorBody;
    use tower::ServiceExt;

    use super::*;
    use crate::{AppState, MAX_BODY_BYTES, app};

    const GENERIC: &str = "00000000-0000-0000-0000-000000000000";

    async fn post_raw(body: impl Into<Body>, content_type: Option<&str>) -> (StatusCode, Vec<u8>) {
        let mut request = Request::post("/plan");
        if let Some(content_type) = content_type {
            request = request.header(header::CONTENT_TYPE, content_type);
        }
        let response = app(AppState::new())
            .oneshot(request.body(body.into()).unwrap())
            .await
            .unwrap();
        let status = response.status();
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 20)
            .await
            .unwrap();
        (status, bytes.to_vec())
    }

    async fn post(body: Value) -> (StatusCode, Vec<u8>) {
        post_raw(body.to_string(), Some("application/json")).await
    }

    async fn answer(body: Value) -> PlanResponse {
        let (status, bytes) = post(body).await;
        assert_eq!(
            status,
            StatusCode::OK,
            "{}",
            String::from_utf8_lossy(&bytes)
        );
        serde_json::from_slice(&bytes).unwrap()
    }

    /// Asserts a refusal with the shared shape, its `error` name, and a detail naming
    /// `mentions`.
    fn refused(result: (StatusCode, Vec<u8>), status: StatusCode, error: &str, mentions: &str) {
        let (got, bytes) = result;
        assert_eq!(got, status, "{}", String::from_utf8_lossy(&bytes));
        let body: ErrorBody = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(body.error, error);
        assert!(
            body.detail.contains(mentions),
            "detail {:?} should mention {mentions:?}",
            body.detail
        );
    }

    #[tokio::test]
    async fn a_request_is_answered_with_the_speaker() {
        let got = answer(json!({
            "language": "en-US",
            "utterances": [
                {"profile_id": "alice", "text": "i like this robot"},
                {"profile_id": "bob", "text": "turn the volume up"},
                {"profile_id": "carol", "text": "yes please"},
            ],
        }))
        .await;
        assert_eq!(got.plan, "#action=volume level=louder");
        assert_eq!(got.plan_sentence, "Sure, I'm turning the volume up.");
        assert_eq!(got.action.as_deref(), Some("volume"));
        assert_eq!(got.parameters.get("level"), Some(&json!("louder")));
        assert_eq!(got.profile_id.as_deref(), Some("bob"));
    }

    #[tokio::test]
    async fn the_latest_request_wins() {
        let got = answer(json!({
            "language": "it-IT",
            "utterances": [
                {"profile_id": "alice", "text": "che ore sono"},
                {"profile_id": "bob", "text": "che tempo fa a genova"},
            ],
        }))
        .await;
        assert_eq!(got.plan, "#action=weather city=genova");
        assert_eq!(got.plan_sentence, "Vediamo che tempo fa a genova.");
        assert_eq!(got.parameters.get("city"), Some(&json!("genova")));
        assert_eq!(got.profile_id.as_deref(), Some("bob"));
    }

    #[tokio::test]
    async fn nothing_requested_is_an_empty_plan() {
        let (status, bytes) = post(json!({
            "language": "en",
            "utterances": [{"profile_id": GENERIC, "text": "i like to play football"}],
        }))
        .await;
        assert_eq!(status, StatusCode::OK);
        let raw: Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(
            raw,
            json!({"plan": "", "plan_sentence": "", "action": null, "parameters": {}, "profile_id": null})
        );
    }

    #[tokio::test]
    async fn unknown_language_is_refused() {
        refused(
            post(json!({"language": "fr-FR", "utterances": [{"profile_id": GENERIC, "text": "bonjour"}]})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "unknown_language",
            "fr-FR",
        );
    }

    #[tokio::test]
    async fn empty_utterances_are_refused() {
        refused(
            post(json!({"language": "en-US", "utterances": []})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "no_utterances",
            "utterances",
        );
    }

    #[tokio::test]
    async fn empty_profile_id_is_refused() {
        refused(
            post(json!({"language": "en", "utterances": [
                {"profile_id": GENERIC, "text": "hi"},
                {"profile_id": " ", "text": "hug me"},
            ]}))
            .await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "empty_profile_id",
            "utterances[1]",
        );
    }

    #[tokio::test]
    async fn missing_fields_are_named() {
        refused(
            post(json!({"utterances": [{"profile_id": GENERIC, "text": "hi"}]})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "language",
        );
        refused(
            post(json!({"language": "en"})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "utterances",
        );
        refused(
            post(json!({"language": "en", "utterances": [{"profile_id": GENERIC}]})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "text",
        );
    }

    #[tokio::test]
    async fn wrong_types_are_named() {
        refused(
            post(json!({"language": 7, "utterances": []})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "language",
        );
        refused(
            post(json!({"language": "en", "utterances": "hug me"})).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "utterances",
        );
        refused(
            post(
                json!({"language": "en", "utterances": [{"profile_id": GENERIC, "text": ["hug"]}]}),
            )
            .await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_json_fields",
            "text",
        );
    }

    #[tokio::test]
    async fn bad_json_and_non_json_are_refused() {
        refused(
            post_raw("{\"language\": ", Some("application/json")).await,
            StatusCode::BAD_REQUEST,
            "bad_json",
            "",
        );
        refused(
            post_raw("{}", None).await,
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "not_json",
            "",
        );
    }

    #[tokio::test]
    async fn oversized_bodies_are_refused() {
        let text = "a".repeat(MAX_BODY_BYTES);
        let body = json!({"language": "en", "utterances": [{"profile_id": GENERIC, "text": text}]});
        let (status, bytes) = post(body).await;
        assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
        let error: ErrorBody = serde_json::from_slice(&bytes).unwrap();
        assert!(!error.error.is_empty() && !error.detail.is_empty());
    }

    #[tokio::test]
    async fn health_answers() {
        let response = app(AppState::new())
            .oneshot(Request::get("/health").body(Body::empty()).unwrap())
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK);
        let bytes = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        let body: Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(body["service"], "plan-manager");
    }
}
