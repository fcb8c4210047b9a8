use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::DialogueError;

/// The dialogue state, carried by the client from answer to request.
///
/// The server keeps no per-conversation memory: everything it must remember between
/// turns (the topic, what was said, the policy's pending question) lives here. Fields
/// the client sends that we do not model survive a round trip in `extra`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DialogueState {
    /// The last answer's sentence pieces, `[sentence_type, text, profile_id]`.
    #[serde(default)]
    pub dialogue_sentence: Vec<Vec<String>>,
    /// The speaker the robot addressed last, or `""` when nobody in particular.
    #[serde(default)]
    pub addressed_speaker: String,
    /// The topic the conversation is on (ontology id), or `""`.
    #[serde(default)]
    pub topic: String,
    /// The type of the robot's last sentence; the client hands it to the recorder
    /// (`"w"`: wait for a long answer).
    #[serde(default)]
    pub sentence_type: String,
    /// Other fields of the 2023 client's state, kept as they came (a `null` one is written
    /// back absent: the client treats the state as opaque, so the two mean the same).
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub pattern: Value,
    #[serde(default, rename = "bool", skip_serializing_if = "Value::is_null")]
    pub bool_: Value,
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub likelinesses: Value,
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub flags: Value,
    /// The profile ids of the community the robot addressed last (CH/CS), else empty.
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub addressed_community: Value,
    /// Our own fields (session policy, moderation state, sentences said) and any field of
    /// newer clients we do not model, kept as they came.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Fields the 2024 client (CAIRclient_multiparty, `libs/cairlib/DialogueState.py`) reads or
/// changes in place, with the empty value of their type: it replaces its whole state with
/// the server's and then appends to `conversation_history`, sets `prev_dialogue_sentence`,
/// `prev_topic` and `dialogue_nuances`, so each must exist, with its type, in every answer.
fn client_fields() -> [(&'static str, Value); 4] {
    [
        ("prev_dialogue_sentence", Value::Array(Vec::new())),
        ("prev_topic", Value::String(String::new())),
        (
            "dialogue_nuances",
            serde_json::json!({"flags": {}, "values": {}}),
        ),
        ("conversation_history", Value::Array(Vec::new())),
    ]
}

impl DialogueState {
    /// A new session's state: every field a client touches present, with its type.
    pub fn new_session() -> Self {
        let mut state = Self::default();
        state.fill_client_fields();
        state
    }

    /// Adds each field a client touches that is absent or `null` (a client never sends it
    /// `null` on purpose: its own code would crash on it next turn). Present values are kept.
    pub fn fill_client_fields(&mut self) {
        for (key, empty) in client_fields() {
            let slot = self.extra.entry(key).or_insert(Value::Null);
            if slot.is_null() {
                *slot = empty;
            }
        }
    }

    /// Parses the wire JSON of a dialogue state.
    pub fn from_json(json: &str) -> Result<Self, DialogueError> {
        Ok(serde_json::from_str(json)?)
    }

    /// Parses a JSON value (e.g. the `dialogue_state` of a PUT).
    pub fn from_value(value: Value) -> Result<Self, DialogueError> {
        Ok(serde_json::from_value(value)?)
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    /// Parses `input` and compares its serialisation with `expected`.
    fn check(input: Value, expected: Value) {
        let state = DialogueState::from_value(input.clone()).expect("a valid state");
        assert_eq!(
            serde_json::to_value(&state).expect("serialises"),
            expected,
            "{input}"
        );
    }

    #[test]
    fn the_state_round_trips_with_unmodelled_fields_at_every_level() {
        let full = json!({
            "dialogue_sentence": [["s", "ciao", "00000000-0000-0000-0000-000000000000"]],
            "addressed_speaker": "52e6b438-f2a7-4269-8651-0c5ca6a3a450",
            "topic": "Football",
            "sentence_type": "w",
            "pattern": {"p": ["a", {"deep": 1.5}]},
            "bool": false,
            "likelinesses": [0.25, 1],
            "flags": {"x": true},
            "addressed_community": ["52e6b438-f2a7-4269-8651-0c5ca6a3a450"],
            "prev_topic": "Music",
            "dialogue_nuances": {"flags": [], "values": {"n": [1, 2]}},
            "conversation_history": [{"role": "user", "content": "hi"}],
            "session_policy": {"name": "equal_speaking_time"}
        });
        check(full.clone(), full);
        // Missing modelled strings and lists default to empty; missing opaque fields stay out.
        check(
            json!({"topic": "x", "our_own": 1}),
            json!({"dialogue_sentence": [], "addressed_speaker": "", "topic": "x", "sentence_type": "", "our_own": 1}),
        );
    }

    #[test]
    fn a_new_session_has_every_field_the_2024_client_touches() {
        let state = serde_json::to_value(DialogueState::new_session()).unwrap();
        assert_eq!(state["conversation_history"], json!([]));
        assert_eq!(state["prev_dialogue_sentence"], json!([]));
        assert_eq!(state["prev_topic"], json!(""));
        assert!(state["dialogue_nuances"].is_object());
        assert_eq!(state["sentence_type"], json!(""));
        assert_eq!(state["topic"], json!(""));
        // What the client put there survives; a null is repaired.
        let mut kept = DialogueState::from_value(json!({
            "conversation_history": [{"role": "user", "content": "ciao"}],
            "prev_topic": null
        }))
        .unwrap();
        kept.fill_client_fields();
        let kept = serde_json::to_value(kept).unwrap();
        assert_eq!(kept["conversation_history"][0]["content"], json!("ciao"));
        assert_eq!(kept["prev_topic"], json!(""));
    }

    #[test]
    fn a_state_of_the_wrong_shape_is_an_error() {
        for bad in ["", "[]", "{\"topic\": 3}", "{\"dialogue_sentence\": \"x\"}"] {
            assert!(
                matches!(DialogueState::from_json(bad), Err(DialogueError::Json(_))),
                "{bad:?} accepted"
            );
        }
    }
}
