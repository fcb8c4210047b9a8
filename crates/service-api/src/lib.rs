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
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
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

/// Hub ↔ Dialogue Manager.
pub mod dialogue {
    use dialogue_state::{DialogueState, DialogueStatistics};
    use serde::{Deserialize, Serialize};

    use crate::SentencePiece;

    /// `POST /start`: a new session.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    }

    /// The answer to `POST /start`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct StartResponse {
        pub first_sentence: String,
        pub dialogue_state: DialogueState,
    }

    /// One piece of the user's turn, as the Dialogue Manager needs it.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct UserPiece {
        pub profile_id: String,
        pub text: String,
        /// Seconds.
        pub speaking_time: f64,
    }

    /// `POST /turn`: the user's turn, to be answered.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct TurnRequest {
        pub pieces: Vec<UserPiece>,
        pub dialogue_state: DialogueState,
        /// Absent for single-user clients, which keep no statistics.
        #[serde(default)]
        pub dialogue_statistics: Option<DialogueStatistics>,
        /// The topic of the previous turn, for the topic distance (`prev_speaker_info.topic`).
        #[serde(default)]
        pub prev_topic: Option<String>,
    }

    /// The answer to `POST /turn`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct TurnResponse {
        pub dialogue_sentence: Vec<SentencePiece>,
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
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct Utterance {
        pub profile_id: String,
        pub text: String,
    }

    /// `POST /plan`.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct PlanRequest {
        pub language: String,
        pub utterances: Vec<Utterance>,
    }

    /// The answer to `POST /plan`: `plan` and `plan_sentence` are `""` when nothing was
    /// requested.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct PlanResponse {
        pub plan: String,
        pub plan_sentence: String,
        #[serde(default)]
        pub action: Option<String>,
        #[serde(default)]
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
