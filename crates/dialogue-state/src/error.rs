/// Everything that can be wrong with a dialogue input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DialogueError {
    /// The turn XML could not be read.
    #[error("malformed turn XML: {0}")]
    Xml(String),
    /// A turn with no piece of speech.
    #[error("the turn has no piece of speech")]
    EmptyTurn,
    /// A piece names a speaker the statistics do not know.
    #[error("speaker {0} is not in mapping_index_speaker")]
    UnknownSpeaker(String),
    /// A matrix or list whose size disagrees with `mapping_index_speaker`.
    #[error("{field} has size {found}, expected {expected} (the size of mapping_index_speaker)")]
    SizeMismatch {
        field: &'static str,
        expected: usize,
        found: usize,
    },
    /// A time that is negative, NaN or infinite, or not a number at all.
    #[error("invalid time {value:?} in {field}")]
    InvalidTime { field: &'static str, value: String },
    /// The same profile id twice in `mapping_index_speaker`, or a registration of a known id.
    #[error("duplicate profile id {0}")]
    DuplicateSpeaker(String),
    /// Any other field whose value breaks the protocol.
    #[error("invalid {field}: {reason}")]
    Invalid { field: &'static str, reason: String },
}
