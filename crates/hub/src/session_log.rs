//! Session logs: one JSON Lines file per session under the configured directory, a
//! `session_start` record then one `turn` record per turn (schema: `study::log`), for
//! every session, real or simulated. `cair analyze` turns them into the study's table.
//!
//! The Hub keeps no memory between requests, so what the log needs across turns (the
//! session id, the turn count, the start time) travels in the dialogue state under
//! [`SESSION_FIELD`]. A log that cannot be written never fails the robot's turn: the
//! error is logged and the conversation goes on.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use dialogue_state::{DialogueState, DialogueStatistics, Turn};
use policies::PolicyConfig;
use serde::{Deserialize, Serialize};
use service_api::SentencePiece;
use study::log::{LogRecord, Policy, SessionStart, Speaker, SpeakerAmount, TurnRecord};

/// The dialogue-state field that carries the log's bookkeeping.
pub const SESSION_FIELD: &str = "session";

/// What the log needs to remember between turns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionInfo {
    /// Letters, digits and `-` only (it names the file).
    pub id: String,
    /// Unix seconds at the start; `None` for simulated sessions, which have no clock.
    #[serde(default)]
    pub started_unix_s: Option<f64>,
    #[serde(default)]
    pub simulated: bool,
    #[serde(default)]
    pub seed: Option<u64>,
    /// Turns logged so far.
    #[serde(default)]
    pub turns: u64,
}

impl SessionInfo {
    pub fn new(simulated: bool, seed: Option<u64>) -> Self {
        Self {
            id: uuid::Uuid::new_v4().to_string(),
            started_unix_s: (!simulated).then(unix_now),
            simulated,
            seed,
            turns: 0,
        }
    }

    pub fn load(state: &DialogueState) -> Option<Self> {
        let info: Self = serde_json::from_value(state.extra.get(SESSION_FIELD)?.clone()).ok()?;
        valid_id(&info.id).then_some(info)
    }

    pub fn store(&self, state: &mut DialogueState) {
        if let Ok(value) = serde_json::to_value(self) {
            state.extra.insert(SESSION_FIELD.into(), value);
        }
    }
}

fn valid_id(id: &str) -> bool {
    !id.is_empty() && id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// RFC 3339 (UTC) of a Unix time, without a date library.
fn rfc3339(unix_s: f64) -> String {
    let secs = unix_s.floor() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// One turn as the log sees it.
pub struct LoggedTurn<'a> {
    pub turn: &'a Turn,
    pub statistics: &'a DialogueStatistics,
    pub answer_state: &'a DialogueState,
    pub answer: &'a [SentencePiece],
    pub language: &'a str,
    pub moving_window_s: f64,
}

/// Builds the records of one turn: the `session_start` record first when this is the
/// session's first logged turn.
pub fn records(info: &SessionInfo, logged: &LoggedTurn<'_>) -> Vec<LogRecord> {
    let stats = logged.statistics;
    let policy_code = logged
        .answer_state
        .extra
        .get("policy")
        .and_then(|v| v.as_str())
        .unwrap_or("N")
        .to_owned();
    let mut out = Vec::new();
    if info.turns == 1 {
        out.push(LogRecord::SessionStart(SessionStart {
            session_id: info.id.clone(),
            policy: Policy::from_code(&policy_code).unwrap_or(Policy::N),
            language: logged.language.to_owned(),
            started_at: info.started_unix_s.map(rfc3339),
            speakers: stats
                .registered_speakers()
                .iter()
                .map(|id| Speaker {
                    profile_id: id.clone(),
                    name: None,
                })
                .collect(),
            simulated: info.simulated,
            seed: info.seed,
            moving_window_s: logged.moving_window_s,
            policy_params: logged.answer_state.extra.get("policy_params").cloned(),
        }));
    }
    // The session's own parameters (chosen at its start), so the logged communities are
    // the ones its policy works with.
    let config = logged
        .answer_state
        .extra
        .get("policy_params")
        .and_then(|v| PolicyConfig::from_value(v.clone()).ok())
        .unwrap_or_default();
    let mut metrics = policies::turn_metrics(stats, &config).ok();
    // The Dialogue Manager's own partition of this turn, when it reports one.
    if let (Some(m), Some(ids)) = (
        metrics.as_mut(),
        logged
            .answer_state
            .extra
            .get("communities")
            .and_then(|v| serde_json::from_value::<Vec<Vec<String>>>(v.clone()).ok()),
    ) {
        m.number_of_communities = ids.len();
        m.communities = ids;
    }
    let window_totals: Vec<SpeakerAmount> = stats
        .window_totals()
        .into_iter()
        .map(|t| SpeakerAmount {
            profile_id: t.profile_id,
            speaking_time: t.speaking_time,
            number_of_words: t.number_of_words,
        })
        .collect();
    let (speaking_time_error, word_count_error) = study::log::window_errors(&window_totals);
    let addressed = &logged.answer_state.addressed_speaker;
    let community = logged
        .answer_state
        .addressed_community
        .as_array()
        .map(|ids| {
            ids.iter()
                .filter_map(|v| v.as_str().map(str::to_owned))
                .collect::<Vec<_>>()
        });
    let (communities, number_of_communities) = match metrics {
        Some(m) => (m.communities, m.number_of_communities),
        None => (Vec::new(), 0),
    };
    out.push(LogRecord::Turn(TurnRecord {
        session_id: info.id.clone(),
        turn: info.turns,
        elapsed_s: info.started_unix_s.map(|start| unix_now() - start),
        pieces: logged
            .turn
            .pieces
            .iter()
            .map(|p| SpeakerAmount {
                profile_id: p.profile_id.clone(),
                speaking_time: p.seconds().unwrap_or(0.0),
                number_of_words: p.number_of_words(),
            })
            .collect(),
        window_totals,
        policy: policy_code,
        addressed_speaker: (!addressed.is_empty()).then(|| addressed.clone()),
        addressed_community: community.filter(|c| !c.is_empty()),
        communities,
        number_of_communities,
        speaking_time_error,
        word_count_error,
        topic: Some(logged.answer_state.topic.clone()).filter(|t| !t.is_empty()),
        robot_sentence: Some(service_api::join_texts(logged.answer)).filter(|s| !s.is_empty()),
    }));
    out
}

/// Appends records to `dir/<session id>.jsonl`, creating the directory; one write per
/// call so a crash leaves whole lines.
pub fn append(dir: &Path, session_id: &str, records: &[LogRecord]) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{session_id}.jsonl"));
    // A retried request carries the same state, so the same turn number: it is written once.
    let turn = records.iter().find_map(|r| match r {
        LogRecord::Turn(t) => Some(t.turn),
        LogRecord::SessionStart(_) => None,
    });
    if let (Some(turn), Some(logged)) = (turn, last_logged_turn(&path))
        && logged >= turn
    {
        tracing::debug!(turn, logged, "turn already logged (a retried request)");
        return Ok(path);
    }
    let mut buffer = Vec::new();
    for record in records {
        serde_json::to_writer(&mut buffer, record)?;
        buffer.push(b'\n');
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)?;
    file.write_all(&buffer)?;
    Ok(path)
}

/// The number of the last turn in a session's log, if it has one.
fn last_logged_turn(path: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .rev()
        .find_map(|line| match serde_json::from_str::<LogRecord>(line) {
            Ok(LogRecord::Turn(t)) => Some(t.turn),
            _ => None,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_of_known_instants() {
        assert_eq!(rfc3339(0.0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400.0), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_797_120_000.5), "2026-12-13T00:00:00Z");
    }

    #[test]
    fn session_ids_must_be_file_safe() {
        assert!(valid_id("52e6b438-f2a7-4269-8651-0c5ca6a3a450"));
        assert!(!valid_id("../etc/passwd"));
        assert!(!valid_id(""));
    }
}
