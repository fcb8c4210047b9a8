//! Wire types of the CAIR dialogue and the client-exact statistics update.
//!
//! This crate owns what the robot client and the server exchange at every turn
//! (see `shared/protocol.md`): the [`DialogueState`], the [`DialogueStatistics`] and
//! the [`Turn`] with its XML form. It does not own any policy (that is the `policies`
//! crate) nor any transport.
//!
//! **Architecture Invariant:** no I/O, no HTTP, no logging; every malformed input is a
//! [`DialogueError`], never a panic.
//!
//! Layout:
//! - `state`: [`DialogueState`], the opaque-to-the-client state, serde with unknown fields
//!   kept in `extra`.
//! - `statistics`: [`DialogueStatistics`] (serde, [`validate`](DialogueStatistics::validate),
//!   [`update`](DialogueStatistics::update) with the 2023 client's exact semantics, checked
//!   against `crates/test-support/fixtures/reference/client_statistics_trace.json` by `tests/client_trace.rs`),
//!   registration ([`add_speaker`](DialogueStatistics::add_speaker)), the server's
//!   [`update_average_topic_distance`](DialogueStatistics::update_average_topic_distance), and
//!   the helpers the policies read ([`window_totals`](DialogueStatistics::window_totals),
//!   [`registered_speakers`](DialogueStatistics::registered_speakers),
//!   [`speaker_index`](DialogueStatistics::speaker_index)).
//! - `turn`: the recorder's XML ([`Turn::from_xml`], [`Turn::to_xml`],
//!   [`Turn::merge_consecutive`]) and [`ClientSentence`], which tells an XML turn from the
//!   plain text of CAIR's single-user clients.
//!
//! Decisions the protocol leaves open: pieces longer than [`MAX_PIECE_CHARS`] are cut at a
//! character boundary (not rejected); merged times are added exactly in decimal
//! (`"2.051" + "0.82"` = `"2.871"`); an average topic distance with no counted transition
//! (n = 0) is left unchanged. The window rule is the client's, which bounds the window
//! *without its oldest entry* by M, so the whole window may hold a little more than M.

mod error;
mod language;
mod state;
mod statistics;
mod turn;

pub use error::DialogueError;
pub use language::{
    Language, LanguageChoice, MIN_DETECTION_CONFIDENCE, MIN_DETECTION_WORDS, UnknownLanguage,
    detect_language, fold_text, is_combining_mark, push_folded,
};
pub use state::DialogueState;
pub use statistics::{
    DialogueStatistics, SpeakingTime, StatisticsConfig, WindowEntry, WindowTotal,
};
pub use turn::{ClientSentence, MAX_PIECE_CHARS, Piece, Turn};

/// The profile id of the generic (unknown) speaker: index 0 of every list and matrix.
pub const GENERIC_SPEAKER: &str = "00000000-0000-0000-0000-000000000000";
