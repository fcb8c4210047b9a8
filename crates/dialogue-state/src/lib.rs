//! Wire types of the CAIR dialogue and the client-exact statistics update.
//!
//! This crate owns what the robot client and the server exchange at every turn
//! (see `shared/protocol.md`): the [`DialogueState`], the [`DialogueStatistics`] and
//! the [`Turn`] with its XML form. It does not own any policy (that is the `policies`
//! crate) nor any transport.
//!
//! **Architecture Invariant:** no I/O, no HTTP, no logging; every malformed input is a
//! [`DialogueError`], never a panic.

mod error;
mod state;
mod statistics;
mod turn;

pub use error::DialogueError;
pub use state::DialogueState;
pub use statistics::{
    DialogueStatistics, SpeakingTime, StatisticsConfig, WindowEntry, WindowTotal,
};
pub use turn::{ClientSentence, MAX_PIECE_CHARS, Piece, Turn};

/// The profile id of the generic (unknown) speaker: index 0 of every list and matrix.
pub const GENERIC_SPEAKER: &str = "00000000-0000-0000-0000-000000000000";
