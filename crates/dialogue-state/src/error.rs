/// Everything that can be wrong with a dialogue input.
///
/// Field paths (`field`) name the JSON field as the client spells it, with the index of
/// the offending element where there is one (`same_turn[3]`, `moving_window[7].speaking_time`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DialogueError {
    /// The turn is not well-formed XML (or not UTF-8, or uses an unknown entity).
    #[error("malformed turn XML: {0}")]
    Xml(String),
    /// Well-formed XML whose root element is not `<response>`.
    #[error("the turn's root element is <{0}>, expected <response>")]
    WrongRoot(String),
    /// An element the turn XML does not allow where it stands.
    #[error("unexpected <{element}> in the turn XML, {place}")]
    UnexpectedElement {
        element: String,
        place: &'static str,
    },
    /// A `<profile_id>` without a (non-empty) `value` attribute; `index` counts pieces from 0.
    #[error("piece {index} has no profile id (value attribute missing or empty)")]
    MissingProfileId { index: usize },
    /// A `<profile_id>` without a `<speaking_time>` child.
    #[error("piece {index} has no speaking_time")]
    MissingSpeakingTime { index: usize },
    /// A turn with no piece of speech.
    #[error("the turn has no piece of speech")]
    EmptyTurn,
    /// A piece names a speaker the statistics do not know.
    #[error("speaker {0} is not in mapping_index_speaker")]
    UnknownSpeaker(String),
    /// A matrix or list (or a matrix row) whose size disagrees with `mapping_index_speaker`.
    #[error("{field} has size {found}, expected {expected} (the size of mapping_index_speaker)")]
    SizeMismatch {
        field: String,
        expected: usize,
        found: usize,
    },
    /// A time that is negative, NaN or infinite, or not a number at all.
    #[error("invalid time {value:?} in {field}")]
    InvalidTime { field: String, value: String },
    /// The same profile id twice in `mapping_index_speaker`, or a registration of a known id.
    #[error("duplicate profile id {0}")]
    DuplicateSpeaker(String),
    /// JSON that does not have the shape of the protocol's object.
    #[error("malformed JSON: {0}")]
    Json(String),
    /// Any other field whose value breaks the protocol.
    #[error("invalid {field}: {reason}")]
    Invalid { field: String, reason: String },
}

impl From<serde_json::Error> for DialogueError {
    fn from(e: serde_json::Error) -> Self {
        Self::Json(e.to_string())
    }
}
