//! Builders of statistics and turns for the integration tests.

#![allow(dead_code, unreachable_pub)] // each test binary uses part of it

use dialogue_state::{DialogueStatistics, GENERIC_SPEAKER, Piece, SpeakingTime, Turn, WindowEntry};
use serde_json::Map;

/// Profile id of test speaker `i` (a valid-looking UUID).
pub fn id(i: usize) -> String {
    format!("00000000-0000-0000-0000-{:012}", i + 1)
}

/// Statistics with `n` registered speakers (ids `id(0..n)`), the window given as
/// `(speaker, seconds, words)` and `latest_turns` as speaker indices (`None` = generic).
pub fn stats(
    n: usize,
    window: &[(usize, f64, u64)],
    latest: &[Option<usize>],
) -> DialogueStatistics {
    let ids: Vec<String> = (0..n).map(id).collect();
    let mut stats = DialogueStatistics::new(&ids).expect("distinct ids");
    stats.moving_window = window
        .iter()
        .map(|&(s, t, w)| WindowEntry {
            profile_id: id(s),
            speaking_time: SpeakingTime::Text(format!("{t}")),
            number_of_words: w,
            extra: Map::new(),
        })
        .collect();
    stats.latest_turns = latest
        .iter()
        .map(|s| s.map_or_else(|| GENERIC_SPEAKER.to_owned(), id))
        .collect();
    stats
}

/// A turn of pieces `(speaker, text)`, `None` = generic speaker.
pub fn turn(pieces: &[(Option<usize>, &str)]) -> Turn {
    Turn {
        pieces: pieces
            .iter()
            .map(|&(s, text)| Piece {
                profile_id: s.map_or_else(|| GENERIC_SPEAKER.to_owned(), id),
                text: text.to_owned(),
                speaking_time: "1.5".to_owned(),
            })
            .collect(),
    }
}
