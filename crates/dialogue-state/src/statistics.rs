use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::{DialogueError, Turn};

/// How the statistics are kept; the defaults are the 2023 client's.
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticsConfig {
    /// The moving window's bound on total speaking time, in seconds (the paper's M).
    pub moving_window_s: f64,
    /// `latest_turns` is trimmed to this length before each append (so it holds one more).
    pub community_turns: usize,
}

impl Default for StatisticsConfig {
    fn default() -> Self {
        Self {
            moving_window_s: 300.0,
            community_turns: 20,
        }
    }
}

/// A speaking time as the client sends it: a decimal string in window entries built from
/// the XML (`"3.2"`), a number elsewhere. Kept in its original form so a round trip
/// returns exactly what came in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SpeakingTime {
    Number(f64),
    Text(String),
}

/// One entry of the moving window: one piece of speech of a registered speaker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowEntry {
    pub profile_id: String,
    pub speaking_time: SpeakingTime,
    pub number_of_words: u64,
    /// Fields we do not model, kept as they came.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// The dialogue statistics of `shared/protocol.md`. Index 0 of every list and matrix is
/// the generic speaker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DialogueStatistics {
    /// Profile ids, index → speaker.
    pub mapping_index_speaker: Vec<String>,
    /// Row = speaker of piece i−1, column = speaker of piece i, inside one turn.
    pub same_turn: Vec<Vec<u64>>,
    /// Row = last speaker of the previous turn, column = first speaker of this turn.
    pub successive_turn: Vec<Vec<u64>>,
    /// Running mean of the topic distance between successive turns, same indices as
    /// `successive_turn`.
    pub average_topic_distance: Vec<Vec<f64>>,
    /// Pieces spoken per speaker.
    pub speakers_turns: Vec<u64>,
    /// `speakers_turns[i] / sum(speakers_turns)`.
    pub a_priori_prob: Vec<f64>,
    /// The latest pieces of registered speakers, bounded by total speaking time.
    pub moving_window: Vec<WindowEntry>,
    /// Speaker ids of the latest pieces, used to find communities.
    pub latest_turns: Vec<String>,
    /// Fields we do not model, kept as they came.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}
