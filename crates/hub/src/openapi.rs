//! `GET /openapi.json`: the OpenAPI 3.1 description of the Hub's HTTP API.

use axum::Router;
use axum::routing::get;
use serde_json::{Value, json};

use crate::AppState;

pub(crate) fn router() -> Router<AppState> {
    Router::new().route("/openapi.json", get(|| async { axum::Json(document()) }))
}

fn error_response(description: &str) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}})
}

/// The document, built once per request (it is small and rarely fetched).
pub(crate) fn document() -> Value {
    json!({
        "openapi": "3.1.0",
        "info": {
            "title": "CAIR-rs Hub",
            "version": env!("CARGO_PKG_VERSION"),
            "description": "The robot client's entry point. The compatible API (/CAIR_hub) takes zlib-compressed JSON exactly as the existing CAIR clients send it (plain JSON with Content-Type: application/json also works); the /api/v1 API takes plain JSON.",
            "license": {"name": "MIT OR Apache-2.0"}
        },
        "paths": {
            "/CAIR_hub": {
                "get": {"summary": "Start a session with the server's default language and policy",
                    "parameters": [
                        {"name": "language", "in": "query", "schema": {"type": "string"}, "example": "en-US"},
                        {"name": "policy", "in": "query", "schema": {"$ref": "#/components/schemas/Policy"}}],
                    "responses": {"200": {"description": "First sentence and initial state", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Start"}}}},
                        "503": error_response("The Dialogue Manager is unavailable")}},
                "put": {"summary": "One turn of the compatible API",
                    "requestBody": {"required": true, "content": {
                        "application/octet-stream": {"schema": {"type": "string", "format": "binary", "description": "zlib (RFC 1950) of the UTF-8 JSON of CompatTurn"}},
                        "application/json": {"schema": {"$ref": "#/components/schemas/CompatTurn"}}}},
                    "responses": {"200": {"description": "The robot's answer", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CompatAnswer"}}}},
                        "400": error_response("Not zlib, not JSON"),
                        "413": error_response("Body over the size limit"),
                        "422": error_response("Missing fields, bad turn XML, unknown speaker, matrices of the wrong size"),
                        "503": error_response("The Dialogue Manager is unavailable")}}
            },
            "/CAIR_hub/start": {
                "get": {"summary": "Start a session in a language, optionally with a policy",
                    "requestBody": {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/StartOptions"}}}},
                    "responses": {"200": {"description": "First sentence and initial state", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Start"}}}},
                        "400": error_response("Unknown policy or language")}}
            },
            "/api/v1/sessions": {
                "post": {"summary": "Start a session",
                    "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/StartOptions"}}}},
                    "responses": {"200": {"description": "First sentence and initial state", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Start"}}}},
                        "400": error_response("Unknown policy or language")}}
            },
            "/api/v1/turns": {
                "post": {"summary": "One turn, plain JSON; the Hub counts it into the statistics unless update_statistics is false",
                    "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiTurn"}}}},
                    "responses": {"200": {"description": "The robot's answer", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ApiAnswer"}}}},
                        "422": error_response("Invalid turn or statistics"),
                        "503": error_response("The Dialogue Manager is unavailable")}}
            },
            "/health": {"get": {"summary": "Liveness", "responses": {"200": {"description": "ok"}}}},
            "/ready": {"get": {"summary": "Readiness: the Dialogue Manager, the Plan Manager and the Registration service answer",
                "responses": {"200": {"description": "ready; each check named"}, "503": error_response("A check fails (named in checks)")}}},
            "/openapi.json": {"get": {"summary": "This document", "responses": {"200": {"description": "OpenAPI 3.1"}}}}
        },
        "components": {"schemas": {
            "Policy": {"type": "string", "enum": ["N", "BH", "BS", "CH", "CS"], "description": "Neutral, Balancing hard/soft, Community hard/soft"},
            "Error": {"type": "object", "required": ["error", "detail"], "properties": {"error": {"type": "string"}, "detail": {"type": "string"}}},
            "StartOptions": {"type": "object", "properties": {"language": {"type": "string", "example": "it-IT"}, "policy": {"$ref": "#/components/schemas/Policy"}, "seed": {"type": "integer", "minimum": 0}, "preset": {"type": "string", "enum": ["paper", "deployment"], "description": "the session's policy parameters (default: the server's)"}, "policy_params": {"type": "object", "description": "policy parameters over the preset's: gamma_time, gamma_words, window_s, community_graph, resolution, max_asks, silence_repeats"}}},
            "Start": {"type": "object", "required": ["first_sentence", "dialogue_state"], "properties": {"first_sentence": {"type": "string"}, "dialogue_state": {"$ref": "#/components/schemas/DialogueState"}}},
            "DialogueState": {"type": "object", "description": "Opaque to the client: send back what the last answer returned", "additionalProperties": true},
            "DialogueStatistics": {"type": "object", "description": "See shared/protocol.md; index 0 is the generic speaker", "additionalProperties": true,
                "properties": {"mapping_index_speaker": {"type": "array", "items": {"type": "string"}}, "same_turn": {"type": "array"}, "successive_turn": {"type": "array"}, "average_topic_distance": {"type": "array"}, "speakers_turns": {"type": "array"}, "a_priori_prob": {"type": "array"}, "moving_window": {"type": "array"}, "latest_turns": {"type": "array"}}},
            "SentencePiece": {"type": "array", "prefixItems": [{"type": "string", "description": "sentence type"}, {"type": "string", "description": "text; $<profile_id> stands for that speaker's name"}, {"type": "string", "description": "profile id"}], "minItems": 3, "maxItems": 3},
            "CompatTurn": {"type": "object", "required": ["client_sentence", "dialogue_state"], "properties": {
                "client_sentence": {"type": "string", "description": "The turn XML <response><profile_id value=...>text<speaking_time>s</speaking_time></profile_id>...</response>, or plain text for single-user clients"},
                "dialogue_state": {"$ref": "#/components/schemas/DialogueState"},
                "dialogue_statistics": {"$ref": "#/components/schemas/DialogueStatistics"},
                "prev_speaker_info": {"type": "object", "properties": {"id": {"type": "string"}, "topic": {"type": "string"}}}}},
            "CompatAnswer": {"type": "object", "properties": {"dialogue_state": {"$ref": "#/components/schemas/DialogueState"}, "dialogue_statistics": {"$ref": "#/components/schemas/DialogueStatistics"}, "plan_sentence": {"type": "string"}, "plan": {"type": "string", "example": "#action=volume level=up"},
                "dialogue_sentence": {"oneOf": [{"type": "array", "items": {"$ref": "#/components/schemas/SentencePiece"}}, {"type": "string", "description": "single-user clients"}]}}},
            "ApiTurn": {"type": "object", "required": ["pieces", "dialogue_state"], "properties": {
                "pieces": {"type": "array", "minItems": 1, "items": {"type": "object", "required": ["profile_id", "text", "speaking_time"], "properties": {"profile_id": {"type": "string"}, "text": {"type": "string"}, "speaking_time": {"type": "number", "minimum": 0}}}},
                "dialogue_state": {"$ref": "#/components/schemas/DialogueState"},
                "dialogue_statistics": {"$ref": "#/components/schemas/DialogueStatistics"},
                "update_statistics": {"type": "boolean", "default": true},
                "prev_speaker": {"type": "string"}, "prev_topic": {"type": "string"}}},
            "ApiAnswer": {"type": "object", "properties": {"robot_sentence": {"type": "string"}, "dialogue_sentence": {"type": "array", "items": {"$ref": "#/components/schemas/SentencePiece"}}, "plan": {"type": "string"}, "plan_sentence": {"type": "string"}, "addressed_speaker": {"type": "string"}, "dialogue_state": {"$ref": "#/components/schemas/DialogueState"}, "dialogue_statistics": {"$ref": "#/components/schemas/DialogueStatistics"}}}
        }}
    })
}
