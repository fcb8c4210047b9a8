//! The JSON contracts between CAIR-rs services, in one place so both ends of every call
//! compile against the same types.
//!
//! - [`dialogue`]: Hub → Dialogue Manager (`POST /start`, `POST /turn`).
//! - [`plan`]: Hub → Plan Manager (`POST /plan`).
//! - [`SentencePiece`]: one `[sentence_type, text, profile_id]` triple of the robot's answer.
//!
//! **API Boundary:** the robot client's own wire format (dialogue state, statistics, turn
//! XML) is `dialogue-state`'s; this crate only adds what our services say to each other.
//! Types only: no I/O, no logic beyond (de)serialisation.

use serde::{Deserialize, Serialize};

/// One piece of the robot's answer: `[sentence_type, text, profile_id]` on the wire.
///
/// `text` may contain `$<profile_id>`, which the client replaces by that speaker's name;
/// `profile_id` is the speaker the piece is for (the generic id when nobody in particular).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SentencePiece(pub String, pub String, pub String);

impl SentencePiece {
    pub fn new(
        sentence_type: impl Into<String>,
        text: impl Into<String>,
        profile_id: impl Into<String>,
    ) -> Self {
        Self(sentence_type.into(), text.into(), profile_id.into())
    }
    pub fn sentence_type(&self) -> &str {
        &self.0
    }
    pub fn text(&self) -> &str {
        &self.1
    }
    pub fn profile_id(&self) -> &str {
        &self.2
    }
}

/// Joins the texts of an answer as the client says them: single spaces between pieces.
pub fn join_texts(pieces: &[SentencePiece]) -> String {
    pieces
        .iter()
        .map(SentencePiece::text)
        .filter(|t| !t.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Keys of the fields our services keep in the dialogue state (`DialogueState.extra`): the
/// client carries them from answer to request without reading them.
pub mod state_keys {
    /// The session's language (`it`, `en`).
    pub const LANGUAGE: &str = "language";
    /// Where the language came from: `client` (it said), `default` (the server's, until the
    /// first turns' words say otherwise) or `detected`.
    pub const LANGUAGE_SOURCE: &str = "language_source";
    /// Turns whose words were checked for the language while its source is `default`.
    pub const LANGUAGE_CHECKS: &str = "language_checks";
    /// The session's policy code.
    pub const POLICY: &str = "policy";
    /// Ids of the sentences said in this session.
    pub const SAID: &str = "said";
    /// What the robot says after the reply when a 2024 client asks for it with
    /// `req_type: 2`: `[[type, text, profile_id], ...]`, empty once said.
    pub const CONTINUATION: &str = "continuation";
    /// The 2024 client's chat history: `[{"role": "user"|"assistant", "content": ...}]`.
    pub const CONVERSATION_HISTORY: &str = "conversation_history";
}

/// What a 2024 client tells about a registered speaker (`speakers_info`, names left out).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SpeakerTraits {
    /// `f`, `m` or `nb`, as the client's registration wrote it.
    #[serde(default)]
    pub gender: String,
    /// The age as the person said it (digits, or `nd` when unknown).
    #[serde(default, deserialize_with = "age_as_text")]
    pub age: String,
}

/// The client sends the age as it was heard: a string, or a number from other clients.
fn age_as_text<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<String, D::Error> {
    let value = serde_json::Value::deserialize(deserializer)?;
    Ok(match value {
        serde_json::Value::String(text) => text,
        serde_json::Value::Number(n) => n.to_string(),
        _ => String::new(),
    })
}

/// Hub ↔ Dialogue Manager.
pub mod dialogue {
    use std::collections::BTreeMap;

    use dialogue_state::{DialogueState, DialogueStatistics};
    use serde::{Deserialize, Serialize};

    use crate::{SentencePiece, SpeakerTraits};

    /// `POST /start`: a new session.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct StartRequest {
        /// The client's language code (`en-US`, `it-IT`, `en`, `it`).
        pub language: String,
        /// The session's policy code (`N`, `BH`, `BS`, `CH`, `CS`); the server default
        /// when absent.
        #[serde(default)]
        pub policy: Option<String>,
        /// Seeds the policy's random choices, for reproducible simulated sessions.
        #[serde(default)]
        pub seed: Option<u64>,
        /// The session's policy parameters: a preset (`paper`, `deployment`); the
        /// server's when absent.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub preset: Option<String>,
        /// Policy parameters over the preset's (a JSON object of `PolicyConfig` fields,
        /// e.g. `{"max_asks": 5}`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schema(value_type = Option<Object>)]
        pub policy_params: Option<serde_json::Value>,
    }

    /// The answer to `POST /start`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct StartResponse {
        pub first_sentence: String,
        /// The dialogue state (see the protocol): send back what the last answer returned.
        #[schema(value_type = Object)]
        pub dialogue_state: DialogueState,
    }

    /// One piece of the user's turn, as the Dialogue Manager needs it.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct UserPiece {
        pub profile_id: String,
        pub text: String,
        /// Seconds.
        pub speaking_time: f64,
    }

    /// `POST /turn`: the user's turn, to be answered.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct TurnRequest {
        pub pieces: Vec<UserPiece>,
        /// The dialogue state (see the protocol): send back what the last answer returned.
        #[schema(value_type = Object)]
        pub dialogue_state: DialogueState,
        /// Absent for single-user clients, which keep no statistics.
        #[serde(default)]
        #[schema(value_type = Option<Object>)]
        pub dialogue_statistics: Option<DialogueStatistics>,
        /// The topic of the previous turn, for the topic distance (`prev_speaker_info.topic`).
        #[serde(default)]
        pub prev_topic: Option<String>,
        /// A 2024 client (`req_type` 1): answer only the reply now and keep what follows
        /// (the policy's question) in the state for its `req_type` 2 request.
        #[serde(default)]
        pub two_part: bool,
        /// Gender and age of the registered speakers, when the client says them.
        #[serde(default)]
        pub speakers: BTreeMap<String, SpeakerTraits>,
    }

    /// `POST /continue`: the rest of a turn a 2024 client asked in two requests.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct ContinueRequest {
        /// The dialogue state (see the protocol): send back what the last answer returned.
        #[schema(value_type = Object)]
        pub dialogue_state: DialogueState,
        #[serde(default)]
        pub speakers: BTreeMap<String, SpeakerTraits>,
    }

    /// The answer to `POST /continue`: `dialogue_sentence[1..]` is what the robot says
    /// after the reply (`dialogue_sentence[0]` repeats the reply, as the client skips it).
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct ContinueResponse {
        pub dialogue_sentence: Vec<SentencePiece>,
        /// The dialogue state (see the protocol): send back what the last answer returned.
        #[schema(value_type = Object)]
        pub dialogue_state: DialogueState,
    }

    /// The answer to `POST /turn`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct TurnResponse {
        pub dialogue_sentence: Vec<SentencePiece>,
        /// The dialogue state (see the protocol): send back what the last answer returned.
        #[schema(value_type = Object)]
        pub dialogue_state: DialogueState,
        /// The topic of this turn (ontology id), `""` when none.
        pub topic: String,
        /// Ontology distance between `prev_topic` and `topic`, when both are known.
        #[serde(default)]
        pub topic_distance: Option<f64>,
    }
}

/// Hub ↔ Plan Manager.
pub mod plan {
    use serde::{Deserialize, Serialize};
    use serde_json::{Map, Value};

    /// What one speaker said, as the Plan Manager reads it.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct Utterance {
        pub profile_id: String,
        pub text: String,
    }

    /// `POST /plan`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct PlanRequest {
        pub language: String,
        pub utterances: Vec<Utterance>,
    }

    /// The answer to `POST /plan`: `plan` and `plan_sentence` are `""` when nothing was
    /// requested.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, utoipa::ToSchema)]
    pub struct PlanResponse {
        pub plan: String,
        pub plan_sentence: String,
        #[serde(default)]
        pub action: Option<String>,
        #[serde(default)]
        #[schema(value_type = Object)]
        pub parameters: Map<String, Value>,
        #[serde(default)]
        pub profile_id: Option<String>,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sentence_piece_is_a_triple_on_the_wire() {
        let piece = SentencePiece::new("q", "$abc, do you like pizza?", "abc");
        let json = serde_json::to_string(&piece).unwrap();
        assert_eq!(json, r#"["q","$abc, do you like pizza?","abc"]"#);
        let back: SentencePiece = serde_json::from_str(&json).unwrap();
        assert_eq!(back, piece);
        assert!(serde_json::from_str::<SentencePiece>(r#"["q","x"]"#).is_err());
    }

    #[test]
    fn join_texts_uses_single_spaces() {
        let pieces = [
            SentencePiece::new("s", "Nice.", "a"),
            SentencePiece::new("q", "", "a"),
            SentencePiece::new("q", "And you?", "b"),
        ];
        assert_eq!(join_texts(&pieces), "Nice. And you?");
    }
}
