use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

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
    /// Other fields of the 2023 client's state, kept as they came.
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
