/// One piece of a turn: what one speaker said without interruption.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    pub profile_id: String,
    /// Lower-case text without punctuation, at most 512 characters.
    pub text: String,
    /// Duration in seconds, as the decimal string of the XML (kept to round-trip exactly).
    pub speaking_time: String,
}

/// A dialogue turn: the pieces in speaking order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Turn {
    pub pieces: Vec<Piece>,
}
