//! Session log records: one JSON Lines file per session, written by the Hub.
//!
//! The first line is a [`SessionStart`], then one [`TurnRecord`] per turn, each a JSON
//! object tagged by `"kind"`. Readers ignore records of unknown kinds and unknown fields,
//! so the Hub can add to the log without breaking older analyses; a line that is not a
//! valid record is an error naming the file and the line.
//!
//! **API Boundary:** the field names are the schema agreed for the study (the Hub writes
//! them, `cair analyze` reads them); change them only together with the Hub.

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::StudyError;

/// The five addressing policies of the paper, in the order of its Table I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Policy {
    /// Neutral: the baseline, the robot does not steer the conversation.
    N,
    /// Balancing, hard: addresses the least active speaker and insists on them.
    BH,
    /// Balancing, soft: addresses the least active speaker, accepts answers from anyone.
    BS,
    /// Community, hard: addresses a speaker of another community and insists.
    CH,
    /// Community, soft: addresses a speaker of another community, accepts anyone.
    CS,
}

impl Policy {
    /// All policies, in table order.
    pub const ALL: [Self; 5] = [Self::N, Self::BH, Self::BS, Self::CH, Self::CS];

    /// The code used in logs and tables ("N", "BH", ...).
    #[must_use]
    pub fn code(self) -> &'static str {
        match self {
            Self::N => "N",
            Self::BH => "BH",
            Self::BS => "BS",
            Self::CH => "CH",
            Self::CS => "CS",
        }
    }

    /// The policy with this code, if any.
    #[must_use]
    pub fn from_code(code: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.code() == code)
    }
}

impl std::fmt::Display for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.code())
    }
}

/// A registered speaker of the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Speaker {
    /// The speaker's profile id (as in the dialogue statistics).
    pub profile_id: String,
    /// The name given at registration, if any.
    pub name: Option<String>,
}

/// The first record of a session log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionStart {
    /// Unique id of the session; every turn record repeats it.
    pub session_id: String,
    /// The addressing policy used for the whole session.
    pub policy: Policy,
    /// Conversation language (e.g. "en-US").
    pub language: String,
    /// Wall-clock start, RFC 3339; None for simulated sessions without a clock.
    pub started_at: Option<String>,
    /// The registered speakers, in registration order.
    pub speakers: Vec<Speaker>,
    /// Whether the participants were simulated.
    pub simulated: bool,
    /// Seed of the simulation, for reproducing it.
    pub seed: Option<u64>,
    /// Length of the moving window, in seconds.
    pub moving_window_s: f64,
    /// The policy parameters the session was started with (the Dialogue Manager's
    /// `policy_params`: γ1, γ2, the window M, the community graph, the give-up rule), as
    /// JSON; absent in logs written before they were recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_params: Option<serde_json::Value>,
}

/// Speaking time and words of one speaker (in one turn, or summed over the moving window).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeakerAmount {
    /// The speaker's profile id.
    pub profile_id: String,
    /// Seconds of speech.
    pub speaking_time: f64,
    /// Words spoken.
    pub number_of_words: u64,
}

/// The paper's errors of one turn: highest minus lowest speaking time, and highest minus
/// lowest word count, among `window_totals` (the registered speakers' moving-window totals).
/// Zero for fewer than two speakers. The Hub fills `speaking_time_error` and
/// `word_count_error` with this, so logs and analysis share one definition.
#[must_use]
pub fn window_errors(window_totals: &[SpeakerAmount]) -> (f64, f64) {
    let spread = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if hi >= lo { hi - lo } else { 0.0 }
    };
    (
        spread(&mut window_totals.iter().map(|w| w.speaking_time)),
        spread(&mut window_totals.iter().map(|w| w.number_of_words as f64)),
    )
}

/// One conversation turn, as the Hub saw it after updating the statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TurnRecord {
    /// The session this turn belongs to.
    pub session_id: String,
    /// Turn number, 1-based.
    pub turn: u64,
    /// Seconds since the session started, if known.
    pub elapsed_s: Option<f64>,
    /// What each speaker said in this turn.
    pub pieces: Vec<SpeakerAmount>,
    /// Totals in the moving window after this turn: every registered speaker, in
    /// registration order.
    pub window_totals: Vec<SpeakerAmount>,
    /// The policy applied at this turn (a [`Policy`] code).
    pub policy: String,
    /// The speaker the robot addressed, if any.
    pub addressed_speaker: Option<String>,
    /// The community the robot addressed, if any (Community policies).
    pub addressed_community: Option<Vec<String>>,
    /// The Louvain partition of the registered speakers.
    pub communities: Vec<Vec<String>>,
    /// `communities.len()`, logged for convenience.
    pub number_of_communities: usize,
    /// Highest minus lowest speaking time in the moving window, in seconds.
    pub speaking_time_error: f64,
    /// Highest minus lowest word count in the moving window.
    pub word_count_error: f64,
    /// The topic of the robot's answer, if any.
    pub topic: Option<String>,
    /// What the robot said, if anything.
    pub robot_sentence: Option<String>,
}

/// One line of a session log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LogRecord {
    /// The first line.
    SessionStart(SessionStart),
    /// Every following line.
    Turn(TurnRecord),
}

impl LogRecord {
    /// The record as one JSON Lines line, newline included.
    ///
    /// # Errors
    /// Only if serialisation fails, which the record types cannot cause.
    pub fn to_json_line(&self) -> Result<String, serde_json::Error> {
        let mut line = serde_json::to_string(self)?;
        line.push('\n');
        Ok(line)
    }
}

/// A session read back from a log: its start record and its turns, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionLog {
    /// The file the session was read from.
    pub source: PathBuf,
    /// The session's first record.
    pub start: SessionStart,
    /// Its turns, in increasing turn number.
    pub turns: Vec<TurnRecord>,
}

impl SessionLog {
    /// The profile ids of the session, registered speakers first, then anyone else seen
    /// in the window totals, in order of first appearance.
    #[must_use]
    pub fn participants(&self) -> Vec<String> {
        let mut ids: Vec<String> = self
            .start
            .speakers
            .iter()
            .map(|s| s.profile_id.clone())
            .collect();
        for t in &self.turns {
            for w in &t.window_totals {
                if !ids.contains(&w.profile_id) {
                    ids.push(w.profile_id.clone());
                }
            }
        }
        ids
    }

    /// The name of a participant, falling back to the profile id.
    #[must_use]
    pub fn display_name(&self, profile_id: &str) -> String {
        self.start
            .speakers
            .iter()
            .find(|s| s.profile_id == profile_id)
            .and_then(|s| s.name.clone())
            .unwrap_or_else(|| profile_id.to_owned())
    }
}

/// Longest line [`read_log`] reads, in bytes. The Hub's records are a few kilobytes (its turn
/// limits bound the pieces and speakers); without a bound one line without a newline would be
/// read into memory whole, whatever its size.
pub const MAX_LINE_BYTES: usize = 4 << 20;

/// Read every session in a JSON Lines log file (normally exactly one).
///
/// # Errors
/// [`StudyError::Io`] if the file cannot be read, [`StudyError::Malformed`] naming the
/// line for an invalid record, and [`StudyError::Malformed`] (line 0) for a file without
/// any session.
pub fn read_log_file(path: &Path) -> Result<Vec<SessionLog>, StudyError> {
    let file = std::fs::File::open(path).map_err(|source| StudyError::Io {
        path: path.to_owned(),
        source,
    })?;
    read_log(std::io::BufReader::new(file), path)
}

/// Read every session of a JSON Lines log from `reader`; `source` names it in errors.
///
/// # Errors
/// As [`read_log_file`].
pub fn read_log(mut reader: impl BufRead, source: &Path) -> Result<Vec<SessionLog>, StudyError> {
    let malformed = |line: usize, message: String| StudyError::Malformed {
        path: source.to_owned(),
        line,
        message,
    };
    let mut sessions: Vec<SessionLog> = Vec::new();
    let mut buffer = Vec::new();
    for number in 1.. {
        buffer.clear();
        // One byte over the limit tells a line that is too long from one that fits.
        let limit = MAX_LINE_BYTES as u64 + 1;
        let read = (&mut reader)
            .take(limit)
            .read_until(b'\n', &mut buffer)
            .map_err(|e| malformed(number, format!("unreadable line: {e}")))?;
        if read == 0 {
            break;
        }
        let content = buffer.strip_suffix(b"\n").unwrap_or(&buffer);
        let content = content.strip_suffix(b"\r").unwrap_or(content);
        if content.len() > MAX_LINE_BYTES {
            return Err(malformed(
                number,
                format!("line longer than {MAX_LINE_BYTES} bytes: not a session log record"),
            ));
        }
        let line = std::str::from_utf8(content)
            .map_err(|e| malformed(number, format!("not UTF-8: {e}")))?;
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value = match serde_json::from_str(line) {
            Ok(value) => value,
            // The last line cut off mid-record (the Hub stopped while writing it, or the disk
            // filled): the session's earlier turns are whole, so they are kept.
            Err(e) if !buffer.ends_with(b"\n") && e.is_eof() => {
                eprintln!(
                    "{}:{number}: the last line is cut off (a record the Hub did not finish writing); read without it",
                    source.display()
                );
                break;
            }
            Err(e) => return Err(malformed(number, format!("not JSON: {e}"))),
        };
        let Some(kind) = value.get("kind") else {
            return Err(malformed(number, "record without a \"kind\" field".into()));
        };
        let Some(kind) = kind.as_str() else {
            return Err(malformed(
                number,
                format!("\"kind\" is not a string: {kind}"),
            ));
        };
        let kind = kind.to_owned();
        match kind.as_str() {
            "session_start" | "turn" => {}
            // Records added by later versions of the Hub.
            _ => continue,
        }
        let record: LogRecord = serde_json::from_value(value)
            .map_err(|e| malformed(number, format!("invalid {kind} record: {e}")))?;
        match record {
            LogRecord::SessionStart(start) => {
                validate_start(&start).map_err(|m| malformed(number, m))?;
                sessions.push(SessionLog {
                    source: source.to_owned(),
                    start,
                    turns: Vec::new(),
                });
            }
            LogRecord::Turn(turn) => {
                let Some(session) = sessions.last_mut() else {
                    return Err(malformed(
                        number,
                        "turn record before any session_start".into(),
                    ));
                };
                validate_turn(session, &turn).map_err(|m| malformed(number, m))?;
                session.turns.push(turn);
            }
        }
    }
    if sessions.is_empty() {
        return Err(malformed(0, "no session_start record in the file".into()));
    }
    Ok(sessions)
}

fn validate_start(start: &SessionStart) -> Result<(), String> {
    if start.session_id.is_empty() {
        return Err("empty session_id".into());
    }
    // Written so that NaN fails too.
    if start.moving_window_s.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(format!(
            "moving_window_s must be positive, got {}",
            start.moving_window_s
        ));
    }
    if let Some(at) = &start.started_at
        && !is_rfc3339(at)
    {
        return Err(format!("started_at is not an RFC 3339 date-time: {at:?}"));
    }
    for (i, s) in start.speakers.iter().enumerate() {
        if start.speakers[..i]
            .iter()
            .any(|o| o.profile_id == s.profile_id)
        {
            return Err(format!("speaker {} registered twice", s.profile_id));
        }
    }
    Ok(())
}

fn validate_turn(session: &SessionLog, turn: &TurnRecord) -> Result<(), String> {
    if turn.session_id != session.start.session_id {
        return Err(format!(
            "turn of session {:?} inside the log of session {:?}",
            turn.session_id, session.start.session_id
        ));
    }
    let previous = session.turns.last().map_or(0, |t| t.turn);
    if turn.turn <= previous {
        return Err(format!(
            "turn {} does not follow turn {previous}",
            turn.turn
        ));
    }
    if turn.number_of_communities != turn.communities.len() {
        return Err(format!(
            "number_of_communities is {} but {} communities are listed",
            turn.number_of_communities,
            turn.communities.len()
        ));
    }
    if turn.speaking_time_error < 0.0 || turn.word_count_error < 0.0 {
        return Err("negative speaking_time_error or word_count_error".into());
    }
    if let Some(a) = turn
        .pieces
        .iter()
        .chain(&turn.window_totals)
        .find(|a| a.speaking_time < 0.0)
    {
        return Err(format!("negative speaking_time for {}", a.profile_id));
    }
    if turn.elapsed_s.is_some_and(|e| e < 0.0) {
        return Err("negative elapsed_s".into());
    }
    Ok(())
}

/// `YYYY-MM-DDTHH:MM:SS[.frac](Z|±HH:MM)`, with the ranges of RFC 3339 (leap second allowed).
fn is_rfc3339(s: &str) -> bool {
    fn digits(b: &[u8], range: std::ops::Range<usize>) -> Option<u32> {
        let part = b.get(range)?;
        if !part.iter().all(u8::is_ascii_digit) {
            return None;
        }
        Some(part.iter().fold(0, |acc, d| acc * 10 + u32::from(d - b'0')))
    }
    let b = s.as_bytes();
    let date_time = (|| {
        let (year, month, day) = (digits(b, 0..4)?, digits(b, 5..7)?, digits(b, 8..10)?);
        let (hour, minute, second) = (digits(b, 11..13)?, digits(b, 14..16)?, digits(b, 17..19)?);
        let separators = b[4] == b'-'
            && b[7] == b'-'
            && matches!(b[10], b'T' | b't' | b' ')
            && b[13] == b':'
            && b[16] == b':';
        let leap = year % 4 == 0 && (year % 100 != 0 || year % 400 == 0);
        let days = [
            31,
            if leap { 29 } else { 28 },
            31,
            30,
            31,
            30,
            31,
            31,
            30,
            31,
            30,
            31,
        ];
        let ok = separators
            && (1..=12).contains(&month)
            && day >= 1
            && day <= days[month as usize - 1]
            && hour < 24
            && minute < 60
            && second <= 60;
        ok.then_some(())
    })();
    if date_time.is_none() {
        return false;
    }
    let mut rest = &b[19..];
    if let Some(frac) = rest.strip_prefix(b".") {
        let n = frac.iter().take_while(|c| c.is_ascii_digit()).count();
        if n == 0 {
            return false;
        }
        rest = &frac[n..];
    }
    match rest {
        [b'Z' | b'z'] => true,
        [b'+' | b'-', ..] if rest.len() == 6 => {
            rest[3] == b':'
                && digits(rest, 1..3).is_some_and(|h| h < 24)
                && digits(rest, 4..6).is_some_and(|m| m < 60)
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_dates() {
        for ok in [
            "2024-03-01T10:00:00Z",
            "2024-02-29T23:59:60.123+01:00",
            "1999-12-31t00:00:00-05:30",
        ] {
            assert!(is_rfc3339(ok), "{ok}");
        }
        for bad in [
            "",
            "2024-03-01",
            "2023-02-29T10:00:00Z",
            "2024-13-01T10:00:00Z",
            "2024-03-01T10:00:00",
            "2024-03-01T10:00:00.Z",
            "2024-03-01T10:00:00+1:00",
            "2024-03-01T25:00:00Z",
            "２０２４-03-01T10:00:00Z",
        ] {
            assert!(!is_rfc3339(bad), "{bad}");
        }
    }

    #[test]
    fn errors_are_max_minus_min_over_the_window() {
        let w = |id: &str, t: f64, n: u64| SpeakerAmount {
            profile_id: id.into(),
            speaking_time: t,
            number_of_words: n,
        };
        assert_eq!(
            window_errors(&[
                w("a", 12.5, 30),
                w("b", 0.0, 0),
                w("c", 40.0, 71),
                w("d", 3.0, 9)
            ]),
            (40.0, 71.0)
        );
        assert_eq!(window_errors(&[w("a", 12.5, 30)]), (0.0, 0.0));
        assert_eq!(window_errors(&[]), (0.0, 0.0));
    }

    #[test]
    fn records_serialise_with_their_kind_and_nulls() {
        let start = SessionStart {
            session_id: "s1".into(),
            policy: Policy::CH,
            language: "en-US".into(),
            started_at: None,
            speakers: vec![Speaker {
                profile_id: "a".into(),
                name: None,
            }],
            simulated: true,
            seed: Some(3),
            moving_window_s: 90.0,
            policy_params: None,
        };
        let line = LogRecord::SessionStart(start.clone())
            .to_json_line()
            .unwrap();
        assert!(line.ends_with('\n') && !line[..line.len() - 1].contains('\n'));
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["kind"], "session_start");
        assert_eq!(v["policy"], "CH");
        assert!(v["started_at"].is_null() && v["speakers"][0]["name"].is_null());
        let logs = read_log(line.as_bytes(), Path::new("mem.jsonl")).unwrap();
        assert_eq!(logs[0].start, start);
        assert!(logs[0].turns.is_empty());
    }

    #[test]
    fn policy_codes_round_trip() {
        for p in Policy::ALL {
            assert_eq!(Policy::from_code(p.code()), Some(p));
            assert_eq!(
                serde_json::to_string(&p).unwrap(),
                format!("\"{}\"", p.code())
            );
        }
        assert_eq!(Policy::from_code("X"), None);
    }
}
