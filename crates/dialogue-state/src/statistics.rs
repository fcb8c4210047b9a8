//! The dialogue statistics and their update, exactly as the 2023 multi-party client keeps
//! them (checked against `crates/test-support/fixtures/reference/client_statistics_trace.json`).
//!
//! How the client treats the generic speaker (read from the trace): it is an ordinary
//! row/column of `same_turn` and `successive_turn` (also as the previous turn's last
//! speaker), it is counted in `speakers_turns` and so in `a_priori_prob`, and it is
//! appended to `latest_turns`; only `moving_window` leaves it out (its pieces neither
//! enter nor evict). An empty previous speaker (`""`, the first turn) updates no
//! `successive_turn` cell.

use std::collections::{BTreeMap, HashSet};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::turn::parse_seconds;
use crate::{DialogueError, GENERIC_SPEAKER, Turn};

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
/// returns exactly what came in (`3` stays `3`, `3.0` stays `3.0`, `"3"` stays `"3"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SpeakingTime {
    /// A JSON integer (tried first so that `3` is not rewritten as `3.0`).
    Integer(u64),
    Number(f64),
    Text(String),
}

impl SpeakingTime {
    /// The time in seconds, `None` when negative, non-finite or (as text) not a number.
    pub fn seconds(&self) -> Option<f64> {
        match self {
            Self::Integer(n) => Some(*n as f64),
            Self::Number(n) => Some(*n).filter(|s| s.is_finite() && *s >= 0.0),
            Self::Text(t) => parse_seconds(t),
        }
    }

    fn describe(&self) -> String {
        match self {
            Self::Integer(n) => n.to_string(),
            Self::Number(n) => n.to_string(),
            Self::Text(t) => t.clone(),
        }
    }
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

/// What one registered speaker said inside the moving window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowTotal {
    pub profile_id: String,
    /// Sum of the speaker's window entries' speaking times, in seconds.
    pub speaking_time: f64,
    /// Sum of the speaker's window entries' `number_of_words`.
    pub number_of_words: u64,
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
    /// The latest pieces of registered speakers: their total speaking time, less the oldest
    /// entry's, is at most M (see [`DialogueStatistics::update`]).
    pub moving_window: Vec<WindowEntry>,
    /// Speaker ids of the latest pieces, used to find communities.
    pub latest_turns: Vec<String>,
    /// Fields we do not model, kept as they came.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl Default for DialogueStatistics {
    /// The statistics of a conversation with no registered speaker (only the generic one).
    fn default() -> Self {
        Self {
            mapping_index_speaker: vec![GENERIC_SPEAKER.to_owned()],
            same_turn: vec![vec![0]],
            successive_turn: vec![vec![0]],
            average_topic_distance: vec![vec![0.0]],
            speakers_turns: vec![0],
            a_priori_prob: vec![0.0],
            moving_window: Vec::new(),
            latest_turns: Vec::new(),
            extra: Map::new(),
        }
    }
}

impl DialogueStatistics {
    /// Zeroed statistics for the generic speaker followed by `registered_ids`, in order.
    pub fn new<S: AsRef<str>>(registered_ids: &[S]) -> Result<Self, DialogueError> {
        let mut statistics = Self::default();
        for id in registered_ids {
            statistics.add_speaker(id.as_ref())?;
        }
        Ok(statistics)
    }

    /// Parses the wire JSON and [validates](Self::validate) it.
    pub fn from_json(json: &str) -> Result<Self, DialogueError> {
        let statistics: Self = serde_json::from_str(json)?;
        statistics.validate()?;
        Ok(statistics)
    }

    /// Parses a JSON value (e.g. the `dialogue_statistics` of a PUT) and validates it.
    pub fn from_value(value: Value) -> Result<Self, DialogueError> {
        let statistics: Self = serde_json::from_value(value)?;
        statistics.validate()?;
        Ok(statistics)
    }

    /// Registers a new speaker: every matrix grows by a zero row and column, every list by
    /// a zero, and the id is appended to `mapping_index_speaker`.
    pub fn add_speaker(&mut self, profile_id: &str) -> Result<(), DialogueError> {
        if profile_id.is_empty() {
            return Err(DialogueError::Invalid {
                field: "profile_id".into(),
                reason: "empty".into(),
            });
        }
        if self.speaker_index(profile_id).is_some() {
            return Err(DialogueError::DuplicateSpeaker(profile_id.to_owned()));
        }
        // Growing a malformed object would hide where it went wrong.
        self.validate()?;
        let n = self.mapping_index_speaker.len() + 1;
        grow(&mut self.same_turn, n, 0);
        grow(&mut self.successive_turn, n, 0);
        grow(&mut self.average_topic_distance, n, 0.0);
        self.speakers_turns.push(0);
        self.a_priori_prob.push(0.0);
        self.mapping_index_speaker.push(profile_id.to_owned());
        Ok(())
    }

    /// The index of a speaker in every list and matrix.
    pub fn speaker_index(&self, profile_id: &str) -> Option<usize> {
        self.mapping_index_speaker
            .iter()
            .position(|id| id == profile_id)
    }

    /// The registered speakers: the mapping without the generic speaker, in mapping order
    /// (so `registered_speakers()[i]` has index `i + 1`).
    pub fn registered_speakers(&self) -> &[String] {
        self.mapping_index_speaker.get(1..).unwrap_or(&[])
    }

    /// Speaking time and words inside the moving window for every registered speaker, in
    /// mapping order (zero for one who said nothing there); the generic speaker is left out.
    /// Entries with an unusable time count as zero seconds ([`validate`](Self::validate)
    /// rejects them).
    pub fn window_totals(&self) -> Vec<WindowTotal> {
        let mut totals: Vec<WindowTotal> = self
            .registered_speakers()
            .iter()
            .map(|id| WindowTotal {
                profile_id: id.clone(),
                speaking_time: 0.0,
                number_of_words: 0,
            })
            .collect();
        for entry in &self.moving_window {
            if let Some(total) = totals.iter_mut().find(|t| t.profile_id == entry.profile_id) {
                total.speaking_time += entry.speaking_time.seconds().unwrap_or(0.0);
                // Saturating: a client's counts may be anything a u64 holds.
                total.number_of_words = total.number_of_words.saturating_add(entry.number_of_words);
            }
        }
        totals
    }

    /// Total speaking time inside the moving window, in seconds.
    pub fn window_seconds(&self) -> f64 {
        self.moving_window
            .iter()
            .map(|e| e.speaking_time.seconds().unwrap_or(0.0))
            .sum()
    }

    /// Checks the object against the protocol: index 0 is the generic speaker, no
    /// duplicate or empty id, every matrix square and every list as long as the mapping,
    /// finite numbers, valid window times, and window and `latest_turns` ids known.
    pub fn validate(&self) -> Result<(), DialogueError> {
        self.checked_window_seconds().map(drop)
    }

    /// [`validate`](Self::validate), giving back the window's times in seconds so the update
    /// does not parse them twice.
    fn checked_window_seconds(&self) -> Result<Vec<f64>, DialogueError> {
        let mapping = &self.mapping_index_speaker;
        match mapping.first() {
            Some(first) if first == GENERIC_SPEAKER => {}
            Some(first) => {
                return Err(DialogueError::Invalid {
                    field: "mapping_index_speaker[0]".into(),
                    reason: format!("is {first:?}, expected the generic speaker {GENERIC_SPEAKER}"),
                });
            }
            None => {
                return Err(DialogueError::Invalid {
                    field: "mapping_index_speaker".into(),
                    reason: "empty (index 0 must be the generic speaker)".into(),
                });
            }
        }
        let mut seen = HashSet::with_capacity(mapping.len());
        for (i, id) in mapping.iter().enumerate() {
            if id.is_empty() {
                return Err(DialogueError::Invalid {
                    field: format!("mapping_index_speaker[{i}]"),
                    reason: "empty profile id".into(),
                });
            }
            if !seen.insert(id.as_str()) {
                return Err(DialogueError::DuplicateSpeaker(id.clone()));
            }
        }
        let n = mapping.len();
        check_square(&self.same_turn, "same_turn", n)?;
        check_square(&self.successive_turn, "successive_turn", n)?;
        check_square(&self.average_topic_distance, "average_topic_distance", n)?;
        check_len(self.speakers_turns.len(), "speakers_turns", n)?;
        check_len(self.a_priori_prob.len(), "a_priori_prob", n)?;
        for (r, row) in self.average_topic_distance.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                check_finite(*v, || format!("average_topic_distance[{r}][{c}]"))?;
            }
        }
        for (i, p) in self.a_priori_prob.iter().enumerate() {
            check_finite(*p, || format!("a_priori_prob[{i}]"))?;
        }
        let mut window = Vec::with_capacity(self.moving_window.len() + 4);
        for (i, entry) in self.moving_window.iter().enumerate() {
            let Some(seconds) = entry.speaking_time.seconds() else {
                return Err(DialogueError::InvalidTime {
                    field: format!("moving_window[{i}].speaking_time"),
                    value: entry.speaking_time.describe(),
                });
            };
            window.push(seconds);
            if !seen.contains(entry.profile_id.as_str()) {
                return Err(DialogueError::UnknownSpeaker(entry.profile_id.clone()));
            }
        }
        for id in &self.latest_turns {
            if !seen.contains(id.as_str()) {
                return Err(DialogueError::UnknownSpeaker(id.clone()));
            }
        }
        Ok(window)
    }

    /// Counts one turn, as the client does before each PUT. `prev_turn_last_speaker` is
    /// the last speaker of the previous turn (`None` or `""` on the first turn).
    ///
    /// Everything (the statistics, the turn, the previous speaker, the config) is checked
    /// before anything changes: on error the statistics are untouched.
    pub fn update(
        &mut self,
        turn: &Turn,
        prev_turn_last_speaker: Option<&str>,
        config: &StatisticsConfig,
    ) -> Result<(), DialogueError> {
        if !(config.moving_window_s.is_finite() && config.moving_window_s >= 0.0) {
            return Err(DialogueError::InvalidTime {
                field: "moving_window_s".into(),
                value: config.moving_window_s.to_string(),
            });
        }
        let mut window = self.checked_window_seconds()?;
        if turn.pieces.is_empty() {
            return Err(DialogueError::EmptyTurn);
        }
        let index = |id: &str| {
            self.speaker_index(id)
                .ok_or_else(|| DialogueError::UnknownSpeaker(id.to_owned()))
        };
        let prev = match prev_turn_last_speaker {
            Some(id) if !id.is_empty() => Some(index(id)?),
            _ => None,
        };
        let mut pieces = Vec::with_capacity(turn.pieces.len());
        for (i, piece) in turn.pieces.iter().enumerate() {
            let seconds =
                parse_seconds(&piece.speaking_time).ok_or_else(|| DialogueError::InvalidTime {
                    field: format!("turn piece {i} speaking_time"),
                    value: piece.speaking_time.clone(),
                })?;
            pieces.push((index(&piece.profile_id)?, seconds, piece));
        }

        // What the turn adds to each count, checked against counts a client sent near u64::MAX
        // (a panic, or wrapped counts, otherwise).
        let mut same = BTreeMap::new();
        for pair in pieces.windows(2) {
            *same.entry((pair[0].0, pair[1].0)).or_insert(0u64) += 1;
        }
        let mut turns = BTreeMap::new();
        for (i, _, _) in &pieces {
            *turns.entry(*i).or_insert(0u64) += 1;
        }
        let successive = prev.map(|prev| (prev, pieces[0].0));
        for (&(r, c), &k) in &same {
            check_count(self.same_turn[r][c], k, || format!("same_turn[{r}][{c}]"))?;
        }
        if let Some((r, c)) = successive {
            check_count(self.successive_turn[r][c], 1, || {
                format!("successive_turn[{r}][{c}]")
            })?;
        }
        for (&i, &k) in &turns {
            check_count(self.speakers_turns[i], k, || format!("speakers_turns[{i}]"))?;
        }

        // Everything is valid: from here on nothing fails.
        for ((r, c), k) in same {
            self.same_turn[r][c] += k;
        }
        if let Some((r, c)) = successive {
            self.successive_turn[r][c] += 1;
        }
        for (i, k) in turns {
            self.speakers_turns[i] += k;
        }
        // Summed wide: the counts fit in u64 one by one, not necessarily together.
        let total: u128 = self.speakers_turns.iter().map(|&c| u128::from(c)).sum();
        if total > 0 {
            for (p, count) in self.a_priori_prob.iter_mut().zip(&self.speakers_turns) {
                *p = *count as f64 / total as f64;
            }
        }
        for (i, seconds, piece) in &pieces {
            if *i != 0 {
                self.push_window(&mut window, piece, *seconds, config.moving_window_s);
            }
        }
        for (_, _, piece) in &pieces {
            if self.latest_turns.len() > config.community_turns {
                let excess = self.latest_turns.len() - config.community_turns;
                self.latest_turns.drain(..excess);
            }
            self.latest_turns.push(piece.profile_id.clone());
        }
        Ok(())
    }

    /// The client's window rule: before appending a piece of duration d, while
    /// `total + d − first > M`, drop the first entry; then append. So what is bounded by
    /// M is the window *without its oldest entry*; the whole window may exceed M by up to
    /// that entry (the client's trace holds 300.031 s after its turn 34).
    ///
    /// `window` holds the entries' times in seconds, and is kept in step.
    fn push_window(
        &mut self,
        window: &mut Vec<f64>,
        piece: &crate::Piece,
        seconds: f64,
        bound: f64,
    ) {
        // Summed afresh for each piece, in window order, so no rounding drifts across turns.
        let mut total: f64 = window.iter().sum();
        let mut drop = 0;
        while let Some(&first) = window.get(drop) {
            if total + seconds - first > bound {
                total -= first;
                drop += 1;
            } else {
                break;
            }
        }
        window.drain(..drop);
        window.push(seconds);
        self.moving_window.drain(..drop);
        self.moving_window.push(WindowEntry {
            profile_id: piece.profile_id.clone(),
            speaking_time: SpeakingTime::Text(piece.speaking_time.clone()),
            number_of_words: piece.number_of_words(),
            extra: Map::new(),
        });
    }

    /// Folds one topic distance into `average_topic_distance[prev][current]`, the server's
    /// part of the statistics: `avg = (avg·(n−1) + d) / n` with `n =
    /// successive_turn[prev][current]`, which the client has already counted for this turn.
    ///
    /// Returns whether the mean changed: with n = 0 the client has not counted this
    /// transition (no previous speaker, or statistics kept by an older client), there is
    /// nothing to average and the cell is left as it is.
    pub fn update_average_topic_distance(
        &mut self,
        prev_speaker: &str,
        current_speaker: &str,
        distance: f64,
    ) -> Result<bool, DialogueError> {
        if !(distance.is_finite() && distance >= 0.0) {
            return Err(DialogueError::Invalid {
                field: "topic distance".into(),
                reason: format!("{distance} is not a finite non-negative number"),
            });
        }
        self.validate()?;
        let row = self
            .speaker_index(prev_speaker)
            .ok_or_else(|| DialogueError::UnknownSpeaker(prev_speaker.to_owned()))?;
        let col = self
            .speaker_index(current_speaker)
            .ok_or_else(|| DialogueError::UnknownSpeaker(current_speaker.to_owned()))?;
        let n = self.successive_turn[row][col];
        if n == 0 {
            return Ok(false);
        }
        let avg = &mut self.average_topic_distance[row][col];
        let mean = (*avg * (n - 1) as f64 + distance) / n as f64;
        // An infinite mean would go out as JSON `null`, which the next turn cannot read.
        if !mean.is_finite() {
            return Err(DialogueError::Invalid {
                field: format!("average_topic_distance[{row}][{col}]"),
                reason: format!("{avg} over {n} turns overflows when a distance is averaged in"),
            });
        }
        *avg = mean;
        Ok(true)
    }
}

fn grow<T: Clone>(matrix: &mut Vec<Vec<T>>, n: usize, zero: T) {
    for row in matrix.iter_mut() {
        row.push(zero.clone());
    }
    matrix.push(vec![zero; n]);
}

fn check_len(found: usize, field: &str, expected: usize) -> Result<(), DialogueError> {
    if found == expected {
        Ok(())
    } else {
        Err(DialogueError::SizeMismatch {
            field: field.to_owned(),
            expected,
            found,
        })
    }
}

fn check_square<T>(matrix: &[Vec<T>], field: &str, n: usize) -> Result<(), DialogueError> {
    check_len(matrix.len(), field, n)?;
    // The row's name is only formatted on error: validation runs on every update.
    if let Some((r, row)) = matrix.iter().enumerate().find(|(_, row)| row.len() != n) {
        check_len(row.len(), &format!("{field}[{r}]"), n)?;
    }
    Ok(())
}

/// Refuses a count that cannot take `more` (a client's counts may be anything a u64 holds).
fn check_count(count: u64, more: u64, field: impl FnOnce() -> String) -> Result<(), DialogueError> {
    match count.checked_add(more) {
        Some(_) => Ok(()),
        None => Err(DialogueError::Invalid {
            field: field(),
            reason: format!("{count} cannot count {more} more (over {})", u64::MAX),
        }),
    }
}

fn check_finite(v: f64, field: impl FnOnce() -> String) -> Result<(), DialogueError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DialogueError::Invalid {
            field: field(),
            reason: format!("{v} is not a finite number"),
        })
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::Piece;

    const A: &str = "52e6b438-f2a7-4269-8651-0c5ca6a3a450";
    const B: &str = "128b2f33-d23f-4892-8181-95315d9dc9f8";
    const C: &str = "0ed90475-e8e2-481e-836f-1600099950d8";
    const G: &str = GENERIC_SPEAKER;

    fn stats() -> DialogueStatistics {
        DialogueStatistics::new(&[A, B, C]).expect("distinct ids")
    }

    fn turn(pieces: &[(&str, &str, &str)]) -> Turn {
        Turn {
            pieces: pieces
                .iter()
                .map(|(i, t, s)| Piece::new(*i, *t, *s))
                .collect(),
        }
    }

    /// Applies `change` to valid statistics and compares what `validate` says.
    fn check(change: impl FnOnce(&mut DialogueStatistics), expected: Result<(), DialogueError>) {
        let mut s = stats();
        change(&mut s);
        assert_eq!(s.validate(), expected, "validating {s:?}");
    }

    fn size(field: &str, expected: usize, found: usize) -> Result<(), DialogueError> {
        Err(DialogueError::SizeMismatch {
            field: field.into(),
            expected,
            found,
        })
    }

    #[test]
    fn validate_names_the_field_that_breaks_the_protocol() {
        check(|_| {}, Ok(()));
        check(
            |s| s.same_turn.pop().map(drop).unwrap_or(()),
            size("same_turn", 4, 3),
        );
        check(
            |s| s.successive_turn[2].push(0),
            size("successive_turn[2]", 4, 5),
        );
        check(
            |s| s.average_topic_distance[3].pop().map(drop).unwrap_or(()),
            size("average_topic_distance[3]", 4, 3),
        );
        check(|s| s.speakers_turns.push(0), size("speakers_turns", 4, 5));
        check(|s| s.a_priori_prob.clear(), size("a_priori_prob", 4, 0));
        check(
            |s| s.mapping_index_speaker.push(A.into()),
            Err(DialogueError::DuplicateSpeaker(A.into())),
        );
        check(
            |s| s.mapping_index_speaker.swap(0, 1),
            Err(DialogueError::Invalid {
                field: "mapping_index_speaker[0]".into(),
                reason: format!("is {A:?}, expected the generic speaker {G}"),
            }),
        );
        check(
            |s| s.mapping_index_speaker.clear(),
            Err(DialogueError::Invalid {
                field: "mapping_index_speaker".into(),
                reason: "empty (index 0 must be the generic speaker)".into(),
            }),
        );
        let entry = |time: SpeakingTime| WindowEntry {
            profile_id: A.into(),
            speaking_time: time,
            number_of_words: 1,
            extra: Map::new(),
        };
        check(
            |s| s.moving_window.push(entry(SpeakingTime::Integer(3))),
            Ok(()),
        );
        check(
            |s| {
                s.moving_window
                    .push(entry(SpeakingTime::Text("3.2".into())))
            },
            Ok(()),
        );
        for (bad, shown) in [
            (SpeakingTime::Number(-0.5), "-0.5"),
            (SpeakingTime::Number(f64::INFINITY), "inf"),
            (SpeakingTime::Number(f64::NAN), "NaN"),
            (SpeakingTime::Text("abc".into()), "abc"),
            (SpeakingTime::Text("-1".into()), "-1"),
        ] {
            check(
                |s| {
                    s.moving_window.push(entry(SpeakingTime::Integer(1)));
                    s.moving_window.push(entry(bad));
                },
                Err(DialogueError::InvalidTime {
                    field: "moving_window[1].speaking_time".into(),
                    value: shown.into(),
                }),
            );
        }
        check(
            |s| {
                s.moving_window.push(WindowEntry {
                    profile_id: "who".into(),
                    ..entry(SpeakingTime::Integer(1))
                })
            },
            Err(DialogueError::UnknownSpeaker("who".into())),
        );
        check(
            |s| s.latest_turns.push("who".into()),
            Err(DialogueError::UnknownSpeaker("who".into())),
        );
        check(
            |s| s.average_topic_distance[1][1] = f64::NAN,
            Err(DialogueError::Invalid {
                field: "average_topic_distance[1][1]".into(),
                reason: "NaN is not a finite number".into(),
            }),
        );
    }

    #[test]
    fn new_and_add_speaker_grow_everything_by_zeros() {
        let mut s = DialogueStatistics::new::<&str>(&[]).expect("no ids");
        assert_eq!(s.mapping_index_speaker, [G]);
        assert!(s.registered_speakers().is_empty());
        s.add_speaker(A).expect("new id");
        s.same_turn[1][1] = 7;
        s.add_speaker(B).expect("new id");
        assert_eq!(s.mapping_index_speaker, [G, A, B]);
        assert_eq!(s.registered_speakers(), [A, B]);
        assert_eq!(s.same_turn, [[0, 0, 0], [0, 7, 0], [0, 0, 0]]);
        assert_eq!(s.successive_turn, [[0; 3]; 3]);
        assert_eq!(s.average_topic_distance, [[0.0; 3]; 3]);
        assert_eq!(s.speakers_turns, [0; 3]);
        assert_eq!(s.a_priori_prob, [0.0; 3]);
        assert_eq!(s.speaker_index(B), Some(2));
        assert_eq!(s.speaker_index(C), None);
        let before = s.clone();
        assert_eq!(
            s.add_speaker(A),
            Err(DialogueError::DuplicateSpeaker(A.into()))
        );
        assert_eq!(
            s.add_speaker(G),
            Err(DialogueError::DuplicateSpeaker(G.into()))
        );
        assert!(s.add_speaker("").is_err());
        assert_eq!(s, before);
        assert_eq!(
            DialogueStatistics::new(&[A, B, A]),
            Err(DialogueError::DuplicateSpeaker(A.into()))
        );
    }

    #[test]
    fn update_counts_pieces_like_the_client() {
        let mut s = stats();
        let config = StatisticsConfig::default();
        s.update(
            &turn(&[(A, "a b", "1.5"), (G, "x", "2"), (B, "c", "3.25")]),
            None,
            &config,
        )
        .expect("valid turn");
        // Generic speaker: in the matrices, counts, probabilities and latest turns,
        // not in the window.
        assert_eq!(s.same_turn, [[0, 0, 1, 0], [1, 0, 0, 0], [0; 4], [0; 4]]);
        assert_eq!(s.successive_turn, [[0; 4]; 4]);
        assert_eq!(s.speakers_turns, [1, 1, 1, 0]);
        assert_eq!(s.a_priori_prob, [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0]);
        assert_eq!(s.latest_turns, [A, G, B]);
        let window: Vec<_> = s
            .moving_window
            .iter()
            .map(|e| {
                (
                    e.profile_id.as_str(),
                    e.speaking_time.clone(),
                    e.number_of_words,
                )
            })
            .collect();
        assert_eq!(
            window,
            [
                (A, SpeakingTime::Text("1.5".into()), 2),
                (B, SpeakingTime::Text("3.25".into()), 1)
            ]
        );
        // Previous speaker: generic counts; "" does not.
        s.update(&turn(&[(C, "", "1")]), Some(G), &config)
            .expect("valid");
        assert_eq!(s.successive_turn[0][3], 1);
        s.update(&turn(&[(C, "", "1")]), Some(""), &config)
            .expect("valid");
        assert_eq!(s.successive_turn.iter().flatten().sum::<u64>(), 1);
        s.update(&turn(&[(A, "", "1")]), Some(C), &config)
            .expect("valid");
        assert_eq!(s.successive_turn[3][1], 1);
        assert_eq!(s.speakers_turns, [1, 2, 1, 2]);
        let totals = s.window_totals();
        assert_eq!(
            totals,
            [
                WindowTotal {
                    profile_id: A.into(),
                    speaking_time: 2.5,
                    number_of_words: 2
                },
                WindowTotal {
                    profile_id: B.into(),
                    speaking_time: 3.25,
                    number_of_words: 1
                },
                WindowTotal {
                    profile_id: C.into(),
                    speaking_time: 2.0,
                    number_of_words: 0
                },
            ]
        );
    }

    #[test]
    fn an_invalid_update_leaves_the_statistics_untouched() {
        let mut s = stats();
        let config = StatisticsConfig::default();
        s.update(&turn(&[(A, "a", "1")]), None, &config)
            .expect("valid");
        let before = s.clone();
        let cases = [
            (turn(&[]), None, DialogueError::EmptyTurn),
            (
                turn(&[(A, "a", "1"), ("who", "b", "1")]),
                None,
                DialogueError::UnknownSpeaker("who".into()),
            ),
            (
                turn(&[(A, "a", "1")]),
                Some("who"),
                DialogueError::UnknownSpeaker("who".into()),
            ),
            (
                turn(&[(A, "a", "1"), (B, "b", "x")]),
                None,
                DialogueError::InvalidTime {
                    field: "turn piece 1 speaking_time".into(),
                    value: "x".into(),
                },
            ),
        ];
        for (t, prev, error) in cases {
            assert_eq!(s.update(&t, prev, &config), Err(error));
            assert_eq!(s, before);
        }
        let bad_config = StatisticsConfig {
            moving_window_s: f64::NAN,
            ..config.clone()
        };
        assert!(
            s.update(&turn(&[(A, "a", "1")]), None, &bad_config)
                .is_err()
        );
        assert_eq!(s, before);
        let mut broken = s.clone();
        broken.speakers_turns.pop();
        let snapshot = broken.clone();
        assert!(
            broken
                .update(&turn(&[(A, "a", "1")]), None, &config)
                .is_err()
        );
        assert_eq!(broken, snapshot);
    }

    #[test]
    fn the_window_evicts_before_appending_and_latest_turns_hold_21() {
        let mut s = stats();
        let config = StatisticsConfig {
            moving_window_s: 10.0,
            community_turns: 3,
        };
        let times = |s: &DialogueStatistics| -> Vec<f64> {
            s.moving_window
                .iter()
                .map(|e| e.speaking_time.seconds().unwrap_or(-1.0))
                .collect()
        };
        for t in ["4", "4", "2"] {
            s.update(&turn(&[(A, "", t)]), None, &config)
                .expect("valid");
        }
        // 4 + 4 + 2 = 10 is not more than 10: nothing dropped.
        assert_eq!(times(&s), [4.0, 4.0, 2.0]);
        // 10 + 3 − 4 = 9 ≤ 10: nothing dropped, and the window holds 13 s > M. This is the
        // client's rule (its trace holds 300.031 s after turn 34): only the window without
        // its oldest entry is bounded by M.
        s.update(&turn(&[(B, "", "3")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [4.0, 4.0, 2.0, 3.0]);
        // 13 + 1 − 4 = 10 ≤ 10: nothing dropped; 14 + 2 − 4 = 12 > 10: one dropped.
        s.update(&turn(&[(B, "", "1"), (B, "", "2")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [4.0, 2.0, 3.0, 1.0, 2.0]);
        // A piece longer than the window empties it and stays alone...
        s.update(&turn(&[(C, "", "25")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [25.0]);
        // ...and the next one does not evict it (25 + 1 − 25 ≤ 10).
        s.update(&turn(&[(C, "", "1")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [25.0, 1.0]);
        // It goes once the rest exceeds M: 25 + 1 + 9 − 25 = 10 ≤ 10, then 10 + 0.5 > 10.
        s.update(&turn(&[(C, "", "9")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [25.0, 1.0, 9.0]);
        s.update(&turn(&[(C, "", "0.5")]), None, &config)
            .expect("valid");
        assert_eq!(times(&s), [1.0, 9.0, 0.5]);
        assert_eq!(s.latest_turns, [C, C, C, C]);
        s.update(&turn(&[(A, "", "1"), (B, "", "1")]), None, &config)
            .expect("valid");
        assert_eq!(s.latest_turns, [C, C, A, B]);
    }

    #[test]
    fn average_topic_distance_is_a_running_mean_over_counted_transitions() {
        let mut s = stats();
        let config = StatisticsConfig::default();
        assert_eq!(s.update_average_topic_distance(A, B, 2.0), Ok(false));
        assert_eq!(s.average_topic_distance[1][2], 0.0);
        for d in [2.0, 4.0, 9.0] {
            s.update(&turn(&[(B, "", "1")]), Some(A), &config)
                .expect("valid");
            assert_eq!(s.update_average_topic_distance(A, B, d), Ok(true));
        }
        assert_eq!(s.average_topic_distance[1][2], 5.0);
        assert_eq!(
            s.update_average_topic_distance(A, "who", 1.0),
            Err(DialogueError::UnknownSpeaker("who".into()))
        );
        assert!(s.update_average_topic_distance(A, B, -1.0).is_err());
        assert!(
            s.update_average_topic_distance(A, B, f64::INFINITY)
                .is_err()
        );
        assert_eq!(s.average_topic_distance[1][2], 5.0);
    }

    #[test]
    fn unmodelled_fields_survive_a_round_trip_at_every_level() {
        let wire = json!({
            "mapping_index_speaker": [G, A],
            "same_turn": [[0, 1], [2, 3]],
            "successive_turn": [[0, 0], [1, 0]],
            "average_topic_distance": [[0.0, 0.5], [0.25, 0.0]],
            "same_turn_prob": [[0.0, 1.0], [0.4, 0.6]],
            "speakers_turns": [3, 3],
            "a_priori_prob": [0.5, 0.5],
            "moving_window": [
                {"profile_id": A, "speaking_time": "3.2", "number_of_words": 4, "confidence": 0.9},
                {"profile_id": A, "speaking_time": 3, "number_of_words": 1},
                {"profile_id": A, "speaking_time": 2.5, "number_of_words": 1, "x": {"y": [1, null]}}
            ],
            "latest_turns": [A, G],
            "newer_field": {"nested": ["kept", 1, true, null]}
        });
        let parsed = DialogueStatistics::from_value(wire.clone()).expect("valid statistics");
        assert_eq!(
            parsed.moving_window[0].speaking_time,
            SpeakingTime::Text("3.2".into())
        );
        assert_eq!(
            parsed.moving_window[1].speaking_time,
            SpeakingTime::Integer(3)
        );
        assert_eq!(
            parsed.moving_window[2].speaking_time,
            SpeakingTime::Number(2.5)
        );
        assert_eq!(serde_json::to_value(&parsed).expect("serialises"), wire);
        let text = serde_json::to_string(&parsed).expect("serialises");
        assert_eq!(DialogueStatistics::from_json(&text), Ok(parsed));
    }

    #[test]
    fn from_json_rejects_what_is_not_statistics() {
        for bad in [
            "",
            "[]",
            "{}",
            r#"{"mapping_index_speaker": [], "same_turn": [], "successive_turn": [], "average_topic_distance": [], "speakers_turns": [], "a_priori_prob": [], "moving_window": [], "latest_turns": []}"#,
            r#"{"mapping_index_speaker": ["00000000-0000-0000-0000-000000000000"], "same_turn": [[-1]], "successive_turn": [[0]], "average_topic_distance": [[0.0]], "speakers_turns": [0], "a_priori_prob": [0.0], "moving_window": [], "latest_turns": []}"#,
            r#"{"mapping_index_speaker": ["00000000-0000-0000-0000-000000000000"], "same_turn": [[0]], "successive_turn": [[0]], "average_topic_distance": [[0.0]], "speakers_turns": [0], "a_priori_prob": [0.0], "moving_window": [{"profile_id": "x", "speaking_time": true, "number_of_words": 1}], "latest_turns": []}"#,
        ] {
            assert!(
                DialogueStatistics::from_json(bad).is_err(),
                "{bad:?} accepted"
            );
        }
    }
}
