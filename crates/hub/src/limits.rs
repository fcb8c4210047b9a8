//! The size limits of a turn, checked before any work whose cost grows with the number of
//! speakers (the statistics are speaker × speaker matrices, and a thin client's new voices
//! are added one by one: a turn naming thousands of speakers would cost minutes and
//! gigabytes), and the size of the state the Hub answers with, so it never sends a state it
//! would refuse on the next turn.

use std::collections::HashSet;

use dialogue_state::{DialogueState, DialogueStatistics, GENERIC_SPEAKER};

use crate::HubError;
use crate::turn::TurnInput;

/// The limits of one turn; every one names itself in its error.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnLimits {
    /// Speakers in the statistics (`mapping_index_speaker`, the generic one included), and
    /// distinct speakers a turn may name.
    pub max_speakers: usize,
    /// Pieces of speech in one turn.
    pub max_pieces: usize,
    /// Words in one turn, all pieces together.
    pub max_words: usize,
    /// Entries of `speakers_info` (2024 client).
    pub max_speakers_info: usize,
    /// The answer's `dialogue_state` and `dialogue_statistics` together, as JSON bytes. It
    /// must stay well under the body limits, since the client sends them back.
    pub max_state_bytes: usize,
}

impl Default for TurnLimits {
    fn default() -> Self {
        Self {
            max_speakers: 64,
            max_pieces: 256,
            max_words: 4096,
            max_speakers_info: 64,
            max_state_bytes: 768 << 10,
        }
    }
}

fn too_large(limit: &'static str, what: String) -> HubError {
    HubError::LimitExceeded {
        limit,
        detail: what,
    }
}

/// Refuses a turn over any limit; cheap (linear in the request).
pub fn check_turn(limits: &TurnLimits, input: &TurnInput) -> Result<(), HubError> {
    let pieces = &input.turn.pieces;
    if pieces.len() > limits.max_pieces {
        return Err(too_large(
            "max_pieces",
            format!(
                "the turn has {} pieces; at most {} are accepted",
                pieces.len(),
                limits.max_pieces
            ),
        ));
    }
    let speakers: HashSet<&str> = pieces
        .iter()
        .map(|p| p.profile_id.as_str())
        .filter(|id| *id != GENERIC_SPEAKER)
        .collect();
    if speakers.len() > limits.max_speakers {
        return Err(too_large(
            "max_speakers",
            format!(
                "the turn names {} speakers; at most {} are accepted",
                speakers.len(),
                limits.max_speakers
            ),
        ));
    }
    let words: usize = pieces
        .iter()
        .map(|p| p.text.split_whitespace().count())
        .sum();
    if words > limits.max_words {
        return Err(too_large(
            "max_words",
            format!(
                "the turn has {words} words; at most {} are accepted",
                limits.max_words
            ),
        ));
    }
    if let Some(stats) = &input.statistics {
        check_statistics(limits, stats)?;
    }
    if input.speakers.len() > limits.max_speakers_info {
        return Err(too_large(
            "max_speakers_info",
            format!(
                "speakers_info has {} entries; at most {} are accepted",
                input.speakers.len(),
                limits.max_speakers_info
            ),
        ));
    }
    Ok(())
}

/// Refuses statistics with more speakers than the limit, by the mapping and by each
/// matrix's size (before they are validated, which walks them).
pub fn check_statistics(limits: &TurnLimits, stats: &DialogueStatistics) -> Result<(), HubError> {
    let sizes = [
        ("mapping_index_speaker", stats.mapping_index_speaker.len()),
        ("same_turn", stats.same_turn.len()),
        ("successive_turn", stats.successive_turn.len()),
        ("average_topic_distance", stats.average_topic_distance.len()),
        ("speakers_turns", stats.speakers_turns.len()),
        ("a_priori_prob", stats.a_priori_prob.len()),
    ];
    for (field, n) in sizes {
        if n > limits.max_speakers {
            return Err(too_large(
                "max_speakers",
                format!(
                    "dialogue_statistics.{field} has {n} speakers; at most {} are accepted",
                    limits.max_speakers
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a turn whose new voices (the Hub adds them to the statistics of a client whose
/// turns it counts) would bring the statistics over the speaker limit: the answer would
/// hold statistics that the next turn is refused for.
pub fn check_new_speakers<'a>(
    limits: &TurnLimits,
    stats: &DialogueStatistics,
    speakers: impl Iterator<Item = &'a str>,
) -> Result<(), HubError> {
    let new: HashSet<&str> = speakers
        .filter(|id| *id != GENERIC_SPEAKER && stats.speaker_index(id).is_none())
        .collect();
    let total = stats.mapping_index_speaker.len() + new.len();
    if total > limits.max_speakers {
        return Err(too_large(
            "max_speakers",
            format!(
                "the turn's {} new speakers would bring dialogue_statistics to {total} speakers; at most {} are accepted",
                new.len(),
                limits.max_speakers
            ),
        ));
    }
    Ok(())
}

/// Refuses to answer with a state larger than the Hub accepts back.
pub fn check_answer(
    limits: &TurnLimits,
    state: &DialogueState,
    stats: Option<&DialogueStatistics>,
) -> Result<(), HubError> {
    let bytes = serde_json::to_vec(state).map(|v| v.len()).unwrap_or(0)
        + stats
            .and_then(|s| serde_json::to_vec(s).ok())
            .map_or(0, |v| v.len());
    if bytes > limits.max_state_bytes {
        return Err(HubError::StateTooLarge {
            bytes,
            limit: limits.max_state_bytes,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::turn::Counting;
    use dialogue_state::{Piece, Turn};

    fn input(pieces: usize, speakers: usize, words: usize) -> TurnInput {
        let text = vec!["ciao"; words].join(" ");
        TurnInput {
            turn: Turn {
                pieces: (0..pieces)
                    .map(|i| Piece::new(format!("s{}", i % speakers.max(1)), text.clone(), "1"))
                    .collect(),
            },
            counting: Counting::ByHub,
            dialogue_state: DialogueState::default(),
            statistics: None,
            prev_speaker: None,
            prev_topic: None,
            two_part: false,
            speakers: Default::default(),
        }
    }

    #[test]
    fn each_limit_names_itself() {
        let limits = TurnLimits::default();
        assert!(check_turn(&limits, &input(3, 3, 5)).is_ok());
        let name = |i: &TurnInput| match check_turn(&limits, i) {
            Err(HubError::LimitExceeded { limit, .. }) => limit,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(&input(5000, 5000, 1)), "max_pieces");
        assert_eq!(name(&input(200, 200, 1)), "max_speakers");
        assert_eq!(name(&input(100, 2, 100)), "max_words");
    }

    #[test]
    fn statistics_with_too_many_speakers_are_refused() {
        let limits = TurnLimits::default();
        let ids: Vec<String> = (0..100).map(|i| format!("s{i}")).collect();
        let stats = DialogueStatistics::new(&ids).unwrap();
        assert!(check_statistics(&limits, &stats).is_err());
        let mut i = input(1, 1, 1);
        i.statistics = Some(stats);
        assert!(check_turn(&limits, &i).is_err());
    }
}
