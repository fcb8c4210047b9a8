//! Session logs: one JSON Lines file per session under the configured directory, a
//! `session_start` record then one `turn` record per turn (schema: `study::log`), for
//! every session, real or simulated. `cair analyze` turns them into the study's table.
//!
//! The Hub keeps no memory between requests, so what the log needs across turns (the
//! session id, the turn count, the start time) travels in the dialogue state under
//! [`SESSION_FIELD`]. A log that cannot be written never fails the robot's turn: the
//! error is logged and the conversation goes on.
//!
//! Ownership: a session's id is sealed at its start with the Hub's key (HMAC-SHA-256 of
//! the site and the id, [`SessionKey`]); a turn whose session seal does not match (a state
//! made up or copied into another site) is refused before anything is written, so only
//! the client that opened a session writes its log. The key lives beside the logs
//! (`<dir>/.session-key`, mode 0600), so sessions survive a restart.
//!
//! Sites: each site's logs are in their own folder (`<dir>/<site>/`; the local site's, when
//! there is no auth file, directly in `<dir>`), capped in number of sessions and bytes
//! ([`SiteLimits`], [`Usage`]); [`sweep`] deletes logs older than the retention.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use hmac::{Hmac, Mac};
use service_kit::auth::LOCAL_SITE;
use sha2::Sha256;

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
    /// HMAC of the site and the id under the Hub's key ([`SessionKey::seal`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal: Option<String>,
}

impl SessionInfo {
    pub fn new(simulated: bool, seed: Option<u64>) -> Self {
        Self {
            id: uuid::Uuid::new_v4().to_string(),
            started_unix_s: (!simulated).then(unix_now),
            simulated,
            seed,
            turns: 0,
            seal: None,
        }
    }

    /// A new session of `site`, sealed with `key`.
    pub fn sealed(simulated: bool, seed: Option<u64>, key: &SessionKey, site: &str) -> Self {
        let mut info = Self::new(simulated, seed);
        info.seal = Some(key.seal(site, &info.id));
        info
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

/// The Hub's secret for sealing session ids.
pub struct SessionKey([u8; 32]);

impl std::fmt::Debug for SessionKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SessionKey(..)")
    }
}

/// The key file's name inside the session log folder.
pub const KEY_FILE: &str = ".session-key";

impl SessionKey {
    /// A new random key (kept in memory only).
    pub fn random() -> Self {
        Self(service_kit::auth::random_key())
    }

    /// The key stored in `dir/.session-key`, created (mode 0600) when absent.
    pub fn load_or_create(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join(KEY_FILE);
        match std::fs::read(&path) {
            Ok(bytes) if bytes.len() == 32 => {
                let mut key = [0u8; 32];
                key.copy_from_slice(&bytes);
                return Ok(Self(key));
            }
            Ok(bytes) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("{} holds {} bytes, not 32", path.display(), bytes.len()),
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
        // Written whole under a name of this process's own, then linked into place: a crash
        // cannot leave a short key file, and a link that exists already is another process's
        // key, which wins.
        let key = Self::random();
        let tag = u32::from_le_bytes([key.0[0], key.0[1], key.0[2], key.0[3]]);
        let tmp = dir.join(format!("{KEY_FILE}.{}-{tag:08x}.tmp", std::process::id()));
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create(true).truncate(true);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
        {
            let mut file = options.open(&tmp)?;
            file.write_all(&key.0)?;
            file.sync_all()?;
        }
        let linked = std::fs::hard_link(&tmp, &path);
        let _ = std::fs::remove_file(&tmp);
        match linked {
            Ok(()) => Ok(key),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Self::load_or_create(dir),
            Err(e) => Err(e),
        }
    }

    fn mac(&self, site: &str, id: &str) -> Hmac<Sha256> {
        let mut mac = <Hmac<Sha256> as Mac>::new_from_slice(&self.0).expect("any key length");
        mac.update(site.as_bytes());
        mac.update(b"\n");
        mac.update(id.as_bytes());
        mac
    }

    /// The seal of session `id` of `site`, in hex.
    pub fn seal(&self, site: &str, id: &str) -> String {
        hex::encode(self.mac(site, id).finalize().into_bytes())
    }

    /// Whether `info` carries the seal of its id for `site` (compared in constant time).
    pub fn verify(&self, site: &str, info: &SessionInfo) -> bool {
        let Some(seal) = info.seal.as_deref() else {
            return false;
        };
        let mut bytes = [0u8; 32];
        if hex::decode_to_slice(seal, &mut bytes).is_err() {
            return false;
        }
        self.mac(site, &info.id).verify_slice(&bytes).is_ok()
    }
}

/// The folder of a site's session logs.
pub fn site_dir(base: &Path, site: &str) -> PathBuf {
    if site == LOCAL_SITE {
        base.to_path_buf()
    } else {
        base.join(site)
    }
}

/// The session log files (`*.jsonl`) directly in `dir`, sorted by name.
pub fn log_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "jsonl") && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// How much session log a site may keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SiteLimits {
    /// Session log files at most.
    pub max_sessions: u64,
    /// Bytes of session logs at most.
    pub max_log_bytes: u64,
}

impl Default for SiteLimits {
    fn default() -> Self {
        Self {
            max_sessions: 10_000,
            max_log_bytes: 1 << 30,
        }
    }
}

/// Each site's session count and log bytes, scanned once per site then kept up to date,
/// so checking the caps costs no directory walk per turn.
#[derive(Debug, Default)]
pub struct Usage {
    sites: Mutex<HashMap<String, SiteUsage>>,
}

/// One site's session logs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SiteUsage {
    pub sessions: u64,
    pub bytes: u64,
}

fn scan(dir: &Path) -> SiteUsage {
    let mut usage = SiteUsage::default();
    for path in log_files(dir).unwrap_or_default() {
        if let Ok(metadata) = std::fs::metadata(&path) {
            usage.sessions += 1;
            usage.bytes += metadata.len();
        }
    }
    usage
}

impl Usage {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, SiteUsage>> {
        self.sites.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The site's usage when it has been counted already (no file is read).
    pub fn cached(&self, site: &str) -> Option<SiteUsage> {
        self.lock().get(site).copied()
    }

    /// The site's usage (scanning its folder the first time).
    pub fn get(&self, dir: &Path, site: &str) -> SiteUsage {
        if let Some(usage) = self.cached(site) {
            return usage;
        }
        let usage = scan(dir);
        *self.lock().entry(site.to_owned()).or_insert(usage)
    }

    /// Counts a write.
    pub fn add(&self, site: &str, new_session: bool, bytes: u64) {
        if let Some(usage) = self.lock().get_mut(site) {
            usage.sessions += u64::from(new_session);
            usage.bytes += bytes;
        }
    }

    /// Forgets every count (after a sweep), so the next check scans again.
    pub fn forget(&self) {
        self.lock().clear();
    }
}

/// Whether a site may write one more turn: `new_session` when it starts a log file.
pub fn check_quota(
    usage: SiteUsage,
    limits: SiteLimits,
    site: &str,
    new_session: bool,
) -> Result<(), crate::HubError> {
    if new_session && usage.sessions >= limits.max_sessions {
        return Err(crate::HubError::SiteQuota {
            site: site.to_owned(),
            what: "session logs",
            have: usage.sessions,
            limit: limits.max_sessions,
        });
    }
    if usage.bytes >= limits.max_log_bytes {
        return Err(crate::HubError::SiteQuota {
            site: site.to_owned(),
            what: "bytes of session logs",
            have: usage.bytes,
            limit: limits.max_log_bytes,
        });
    }
    Ok(())
}

/// Deletes session logs (`*.jsonl`, in `base` and each site's folder) last written more
/// than `max_age` ago; returns how many were deleted.
pub fn sweep(base: &Path, max_age: Duration) -> std::io::Result<usize> {
    let Some(cutoff) = SystemTime::now().checked_sub(max_age) else {
        return Ok(0);
    };
    let mut deleted = 0;
    let mut dirs = vec![base.to_path_buf()];
    for entry in std::fs::read_dir(base).into_iter().flatten().flatten() {
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            dirs.push(entry.path());
        }
    }
    for dir in dirs {
        deleted += sweep_files(&dir, "jsonl", cutoff)?;
    }
    Ok(deleted)
}

/// Deletes the files of `dir` with extension `ext` modified before `cutoff`.
pub fn sweep_files(dir: &Path, ext: &str, cutoff: SystemTime) -> std::io::Result<usize> {
    let mut deleted = 0;
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != ext) {
            continue;
        }
        let Ok(metadata) = entry.metadata() else {
            continue;
        };
        if metadata.is_file() && metadata.modified().is_ok_and(|m| m < cutoff) {
            // One file that cannot go must not keep every other past its retention.
            match std::fs::remove_file(&path) {
                Ok(()) => deleted += 1,
                Err(error) => {
                    tracing::warn!(path = %path.display(), %error, "cannot delete a log past its retention");
                }
            }
        }
    }
    Ok(deleted)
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

/// What [`append`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Appended {
    /// Bytes added (0 for a retried turn).
    pub bytes: u64,
    /// Whether the file was created.
    pub new_file: bool,
}

/// Appends records to `dir/<session id>.jsonl`, creating the directory; one write per
/// call so a crash leaves whole lines.
pub fn append(dir: &Path, session_id: &str, records: &[LogRecord]) -> std::io::Result<Appended> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{session_id}.jsonl"));
    let new_file = !path.exists();
    // A retried request carries the same state, so the same turn number: it is written once.
    let turn = records.iter().find_map(|r| match r {
        LogRecord::Turn(t) => Some(t.turn),
        LogRecord::SessionStart(_) => None,
    });
    if let (Some(turn), Some(logged)) = (turn, last_logged_turn(&path))
        && logged >= turn
    {
        tracing::debug!(turn, logged, "turn already logged (a retried request)");
        return Ok(Appended {
            bytes: 0,
            new_file: false,
        });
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
    let before = file.metadata()?.len();
    if let Err(error) = file.write_all(&buffer) {
        // A part of a record (the disk filled) would run into the next turn's line and make
        // the file unreadable from there: it is cut off, leaving whole lines as before.
        let _ = file.set_len(before);
        return Err(error);
    }
    Ok(Appended {
        bytes: buffer.len() as u64,
        new_file,
    })
}

/// The number of the last turn in a session's log, if it has one. Reads the file from its end,
/// in windows that double until a turn record is found, so that a turn costs the same at the end of
/// a long session as at its start (reading the whole log made a session quadratic).
fn last_logged_turn(path: &Path) -> Option<u64> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    let mut window = TAIL_WINDOW.min(len);
    loop {
        let start = len - window;
        file.seek(SeekFrom::Start(start)).ok()?;
        let mut tail = Vec::with_capacity(window as usize);
        (&mut file).take(window).read_to_end(&mut tail).ok()?;
        // Within the file, the window's first line may be cut: only whole lines count.
        let whole = if start == 0 {
            &tail[..]
        } else {
            let cut = tail
                .iter()
                .position(|&b| b == b'\n')
                .map_or(tail.len(), |i| i + 1);
            &tail[cut..]
        };
        let found =
            whole.split(|&b| b == b'\n').rev().find_map(|line| {
                match serde_json::from_slice::<LogRecord>(line) {
                    Ok(LogRecord::Turn(t)) => Some(t.turn),
                    _ => None,
                }
            });
        if found.is_some() || start == 0 {
            return found;
        }
        window = (window * 2).min(len);
    }
}

/// The first window [`last_logged_turn`] reads (a turn record is a few KiB).
const TAIL_WINDOW: u64 = 64 * 1024;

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
    fn seals_bind_the_id_to_the_site_and_the_key() {
        let key = SessionKey::random();
        let info = SessionInfo::sealed(false, None, &key, "school-a");
        assert!(key.verify("school-a", &info));
        assert!(!key.verify("school-b", &info));
        assert!(!SessionKey::random().verify("school-a", &info));
        let mut forged = info.clone();
        forged.id = uuid::Uuid::new_v4().to_string();
        assert!(!key.verify("school-a", &forged));
        forged.seal = None;
        assert!(!key.verify("school-a", &forged));
        forged.seal = Some("zz".into());
        assert!(!key.verify("school-a", &forged));
    }

    #[test]
    fn the_key_file_is_created_once_and_reused() {
        let dir = tempfile::tempdir().unwrap();
        let a = SessionKey::load_or_create(dir.path()).unwrap();
        let b = SessionKey::load_or_create(dir.path()).unwrap();
        assert_eq!(a.seal("s", "x"), b.seal("s", "x"));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(dir.path().join(KEY_FILE))
                .unwrap()
                .permissions()
                .mode();
            assert_eq!(mode & 0o777, 0o600);
        }
    }

    #[test]
    fn quotas_name_the_cap() {
        let limits = SiteLimits {
            max_sessions: 2,
            max_log_bytes: 100,
        };
        let used = SiteUsage {
            sessions: 2,
            bytes: 10,
        };
        assert!(check_quota(used, limits, "a", false).is_ok());
        let err = check_quota(used, limits, "a", true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("session logs") && err.contains('2'), "{err}");
        let full = SiteUsage {
            sessions: 1,
            bytes: 100,
        };
        assert!(check_quota(full, limits, "a", false).is_err());
    }

    #[test]
    fn the_last_turn_is_found_from_the_end_of_a_long_log() {
        let dir = tempfile::tempdir().unwrap();
        let turn = |n: u64, sentence: usize| {
            LogRecord::Turn(TurnRecord {
                session_id: "s".into(),
                turn: n,
                elapsed_s: None,
                pieces: Vec::new(),
                window_totals: Vec::new(),
                policy: "N".into(),
                addressed_speaker: None,
                addressed_community: None,
                communities: Vec::new(),
                number_of_communities: 0,
                speaking_time_error: 0.0,
                word_count_error: 0.0,
                topic: None,
                robot_sentence: Some("x".repeat(sentence)),
            })
        };
        let path = dir.path().join("s.jsonl");
        assert_eq!(last_logged_turn(&path), None);
        // Turns 1-40, the last two each longer than the first window, so that one window holds no
        // whole turn line and the search must widen.
        for n in 1..=40 {
            let long = if n > 38 {
                TAIL_WINDOW as usize + 10
            } else {
                100
            };
            append(dir.path(), "s", &[turn(n, long)]).unwrap();
        }
        assert_eq!(last_logged_turn(&path), Some(40));
        // A retried turn is not written again; the next one is.
        assert_eq!(append(dir.path(), "s", &[turn(40, 5)]).unwrap().bytes, 0);
        assert!(append(dir.path(), "s", &[turn(41, 5)]).unwrap().bytes > 0);
        assert_eq!(last_logged_turn(&path), Some(41));
        // A torn last line (a crash mid-write) is skipped.
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"{\"kind\":\"turn\",\"tu")
            .unwrap();
        assert_eq!(last_logged_turn(&path), Some(41));
    }

    #[test]
    fn session_ids_must_be_file_safe() {
        assert!(valid_id("52e6b438-f2a7-4269-8651-0c5ca6a3a450"));
        assert!(!valid_id("../etc/passwd"));
        assert!(!valid_id(""));
    }
}
