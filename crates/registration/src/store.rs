//! The profile store: one SQLite file, `<data-dir>/registration.sqlite3`.
//!
//! Durability: WAL journal with `synchronous = FULL`, so a committed enrollment survives a killed
//! process and a power cut; every write is one statement inside one transaction, so a crash
//! leaves either the old or the new profile, never a mix. The voice data of a profile (the bytes
//! of [`SpeakerProfile::to_bytes`]) and its speech seconds are written by a single `UPDATE`.
//!
//! Concurrency: enrollment is optimistic. [`Store::voice`] returns the profile with its
//! `enrollment_version`; [`Store::store_voice`] writes only if the version is unchanged
//! (`UPDATE ... WHERE version = ?`), so two enrollments of one profile never lose audio and a
//! profile deleted meanwhile is not resurrected.
//!
//! Erasure: `PRAGMA secure_delete = ON` makes SQLite overwrite deleted and replaced content with
//! zeros, and after every delete `PRAGMA wal_checkpoint(TRUNCATE)` copies the zeroed pages into
//! the main file and truncates the WAL, which still held the old page images. No `VACUUM` is
//! needed for the bytes to be gone (a test scans both files for them).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};
use speech::identify::SpeakerProfile;
use uuid::Uuid;

use crate::error::StoreError;

/// The database file name inside the data directory.
pub const DB_FILE: &str = "registration.sqlite3";

const SCHEMA_VERSION: i64 = 1;

/// The gender pronoun a speaker asked for, as the robot client spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Gender {
    /// Female (`"f"`).
    #[serde(rename = "f")]
    Female,
    /// Male (`"m"`).
    #[serde(rename = "m")]
    Male,
    /// Neutral / non-binary (`"nb"`).
    #[serde(rename = "nb")]
    NonBinary,
}

impl Gender {
    /// The stored and wire spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Female => "f",
            Self::Male => "m",
            Self::NonBinary => "nb",
        }
    }

    /// Parses the stored spelling.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "f" => Some(Self::Female),
            "m" => Some(Self::Male),
            "nb" => Some(Self::NonBinary),
            _ => None,
        }
    }
}

/// A profile's metadata and enrollment progress (never its voice data).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileRecord {
    /// UUID v4.
    pub profile_id: Uuid,
    /// The speaker's name.
    pub name: String,
    /// Gender pronoun.
    pub gender: Gender,
    /// Age in years, when given.
    pub age: Option<u32>,
    /// Unix seconds of creation.
    pub created_at: i64,
    /// Unix seconds of the latest change.
    pub updated_at: i64,
    /// Seconds of speech enrolled so far (after silence trimming).
    pub speech_seconds: f64,
    /// Number of enrollment writes so far (the optimistic-concurrency version).
    pub enrollment_version: i64,
}

/// Metadata changes; `None` keeps a field. `age: Some(None)` clears the age.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MetadataPatch {
    /// New name.
    pub name: Option<String>,
    /// New gender.
    pub gender: Option<Gender>,
    /// New age (`Some(None)` clears it).
    pub age: Option<Option<u32>>,
}

/// What [`Store::store_voice`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoreOutcome {
    /// Written.
    Stored,
    /// Another enrollment wrote first; read again and retry.
    Conflict,
    /// The profile no longer exists.
    Missing,
}

/// The SQLite store; all methods block (call them from `spawn_blocking`).
pub struct Store {
    conn: Mutex<Connection>,
    path: PathBuf,
}

fn now() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

const COLUMNS: &str =
    "id, name, gender, age, created_at, updated_at, speech_seconds, enrollment_version";

fn record(row: &rusqlite::Row<'_>) -> rusqlite::Result<RawRecord> {
    Ok((
        row.get(0)?,
        row.get(1)?,
        row.get(2)?,
        row.get(3)?,
        row.get(4)?,
        row.get(5)?,
        row.get(6)?,
        row.get(7)?,
    ))
}

type RawRecord = (String, String, String, Option<i64>, i64, i64, f64, i64);

fn to_record(raw: RawRecord) -> Result<ProfileRecord, StoreError> {
    let (id, name, gender, age, created_at, updated_at, speech_seconds, enrollment_version) = raw;
    let corrupt = |reason: String| StoreError::Corrupt {
        id: id.clone(),
        reason,
    };
    Ok(ProfileRecord {
        profile_id: Uuid::parse_str(&id).map_err(|e| corrupt(format!("bad id: {e}")))?,
        gender: Gender::parse(&gender).ok_or_else(|| corrupt(format!("bad gender {gender:?}")))?,
        age: age
            .map(|a| u32::try_from(a).map_err(|_| corrupt(format!("bad age {a}"))))
            .transpose()?,
        name,
        created_at,
        updated_at,
        speech_seconds,
        enrollment_version,
    })
}

impl Store {
    /// Opens (creating when absent) `<data_dir>/registration.sqlite3`.
    pub fn open_dir(data_dir: &Path) -> Result<Self, StoreError> {
        std::fs::create_dir_all(data_dir).map_err(|source| StoreError::DataDir {
            path: data_dir.display().to_string(),
            source,
        })?;
        Self::open(&data_dir.join(DB_FILE))
    }

    /// Opens (creating when absent) the database file `path`.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let conn = Connection::open(path)?;
        // A second process (or a restart racing the old one) waits instead of failing at once.
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
        if !mode.eq_ignore_ascii_case("wal") {
            tracing::warn!(mode, "SQLite refused WAL mode");
        }
        conn.execute_batch(
            "PRAGMA synchronous = FULL;
             PRAGMA secure_delete = ON;
             PRAGMA foreign_keys = ON;",
        )?;
        let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
        if version > SCHEMA_VERSION {
            return Err(StoreError::SchemaVersion {
                found: version,
                known: SCHEMA_VERSION,
            });
        }
        conn.execute_batch(
            "BEGIN IMMEDIATE;
             CREATE TABLE IF NOT EXISTS profiles (
                 id TEXT PRIMARY KEY NOT NULL,
                 name TEXT NOT NULL,
                 gender TEXT NOT NULL CHECK (gender IN ('f', 'm', 'nb')),
                 age INTEGER CHECK (age IS NULL OR age >= 0),
                 created_at INTEGER NOT NULL,
                 updated_at INTEGER NOT NULL,
                 speech_seconds REAL NOT NULL DEFAULT 0,
                 enrollment_version INTEGER NOT NULL DEFAULT 0,
                 voice BLOB
             );
             PRAGMA user_version = 1;
             COMMIT;",
        )?;
        Ok(Self {
            conn: Mutex::new(conn),
            path: path.to_path_buf(),
        })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn with<T>(
        &self,
        f: impl FnOnce(&mut Connection) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
        let mut conn = self.conn.lock().map_err(|_| StoreError::Poisoned)?;
        f(&mut conn)
    }

    /// Creates a profile with no voice data.
    pub fn create(
        &self,
        name: &str,
        gender: Gender,
        age: Option<u32>,
    ) -> Result<ProfileRecord, StoreError> {
        let id = Uuid::new_v4();
        let t = now();
        self.with(|c| {
            c.execute(
                "INSERT INTO profiles (id, name, gender, age, created_at, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?5)",
                params![id.to_string(), name, gender.as_str(), age.map(i64::from), t],
            )?;
            Ok(())
        })?;
        Ok(ProfileRecord {
            profile_id: id,
            name: name.to_owned(),
            gender,
            age,
            created_at: t,
            updated_at: t,
            speech_seconds: 0.0,
            enrollment_version: 0,
        })
    }

    /// One profile's metadata.
    pub fn get(&self, id: Uuid) -> Result<Option<ProfileRecord>, StoreError> {
        let raw = self.with(|c| {
            Ok(c.query_row(
                &format!("SELECT {COLUMNS} FROM profiles WHERE id = ?1"),
                [id.to_string()],
                record,
            )
            .optional()?)
        })?;
        raw.map(to_record).transpose()
    }

    /// Every profile, oldest first.
    pub fn list(&self) -> Result<Vec<ProfileRecord>, StoreError> {
        let raws = self.with(|c| {
            let mut stmt = c.prepare(&format!(
                "SELECT {COLUMNS} FROM profiles ORDER BY created_at, rowid"
            ))?;
            let rows = stmt.query_map([], record)?.collect::<Result<Vec<_>, _>>()?;
            Ok(rows)
        })?;
        raws.into_iter().map(to_record).collect()
    }

    /// Changes metadata; `None` when the profile does not exist.
    pub fn update_metadata(
        &self,
        id: Uuid,
        patch: &MetadataPatch,
    ) -> Result<Option<ProfileRecord>, StoreError> {
        let changed = self.with(|c| {
            let tx = c.transaction()?;
            let exists: Option<i64> = tx
                .query_row(
                    "SELECT 1 FROM profiles WHERE id = ?1",
                    [id.to_string()],
                    |r| r.get(0),
                )
                .optional()?;
            if exists.is_none() {
                return Ok(false);
            }
            if let Some(name) = &patch.name {
                tx.execute(
                    "UPDATE profiles SET name = ?2 WHERE id = ?1",
                    params![id.to_string(), name],
                )?;
            }
            if let Some(gender) = patch.gender {
                tx.execute(
                    "UPDATE profiles SET gender = ?2 WHERE id = ?1",
                    params![id.to_string(), gender.as_str()],
                )?;
            }
            if let Some(age) = patch.age {
                tx.execute(
                    "UPDATE profiles SET age = ?2 WHERE id = ?1",
                    params![id.to_string(), age.map(i64::from)],
                )?;
            }
            tx.execute(
                "UPDATE profiles SET updated_at = ?2 WHERE id = ?1",
                params![id.to_string(), now()],
            )?;
            tx.commit()?;
            Ok(true)
        })?;
        if changed { self.get(id) } else { Ok(None) }
    }

    /// A profile's voice data (empty before any enrollment) and its enrollment version; `None`
    /// when the profile does not exist.
    pub fn voice(&self, id: Uuid) -> Result<Option<(SpeakerProfile, i64)>, StoreError> {
        let row: Option<(Option<Vec<u8>>, i64)> = self.with(|c| {
            Ok(c.query_row(
                "SELECT voice, enrollment_version FROM profiles WHERE id = ?1",
                [id.to_string()],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()?)
        })?;
        row.map(|(bytes, version)| -> Result<_, StoreError> {
            Ok((decode_voice(&id.to_string(), bytes.as_deref())?, version))
        })
        .transpose()
    }

    /// Writes a profile's new voice data if nobody wrote since `expected_version`: one `UPDATE`
    /// of the bytes, the speech seconds and the version, in one transaction.
    pub fn store_voice(
        &self,
        id: Uuid,
        expected_version: i64,
        profile: &SpeakerProfile,
    ) -> Result<StoreOutcome, StoreError> {
        let bytes = profile.to_bytes();
        self.with(|c| {
            let tx = c.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            let n = tx.execute(
                "UPDATE profiles SET voice = ?3, speech_seconds = ?4, enrollment_version = enrollment_version + 1, updated_at = ?5
                 WHERE id = ?1 AND enrollment_version = ?2",
                params![id.to_string(), expected_version, bytes, profile.speech_seconds, now()],
            )?;
            let outcome = if n == 1 {
                StoreOutcome::Stored
            } else {
                let exists: Option<i64> = tx
                    .query_row("SELECT 1 FROM profiles WHERE id = ?1", [id.to_string()], |r| r.get(0))
                    .optional()?;
                if exists.is_some() { StoreOutcome::Conflict } else { StoreOutcome::Missing }
            };
            tx.commit()?;
            Ok(outcome)
        })
    }

    /// Every profile that holds voice data, with it.
    pub fn voices(&self) -> Result<Vec<(Uuid, SpeakerProfile)>, StoreError> {
        let rows: Vec<(String, Vec<u8>)> = self.with(|c| {
            let mut stmt = c.prepare(
                "SELECT id, voice FROM profiles WHERE voice IS NOT NULL ORDER BY created_at, rowid",
            )?;
            let rows = stmt
                .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?
                .collect::<Result<Vec<_>, _>>()?;
            Ok(rows)
        })?;
        rows.into_iter()
            .map(|(id, bytes)| {
                let uuid = Uuid::parse_str(&id).map_err(|e| StoreError::Corrupt {
                    id: id.clone(),
                    reason: format!("bad id: {e}"),
                })?;
                Ok((uuid, decode_voice(&id, Some(&bytes))?))
            })
            .collect()
    }

    /// Deletes one profile and erases its voice data; false when it did not exist.
    pub fn delete(&self, id: Uuid) -> Result<bool, StoreError> {
        let n = self.with(|c| {
            let n = c.execute("DELETE FROM profiles WHERE id = ?1", [id.to_string()])?;
            erase(c)?;
            Ok(n)
        })?;
        Ok(n > 0)
    }

    /// Deletes every profile and erases all voice data; returns how many there were.
    pub fn delete_all(&self) -> Result<usize, StoreError> {
        self.with(|c| {
            let n = c.execute("DELETE FROM profiles", [])?;
            erase(c)?;
            Ok(n)
        })
    }

    /// `PRAGMA integrity_check`: `"ok"` for a sound file.
    pub fn integrity_check(&self) -> Result<String, StoreError> {
        self.with(|c| Ok(c.query_row("PRAGMA integrity_check", [], |r| r.get(0))?))
    }
}

/// Moves the zeroed pages into the main file and empties the WAL, which still holds the old page
/// images (see the module docs).
fn erase(c: &Connection) -> Result<(), StoreError> {
    let (busy, _, _): (i64, i64, i64) =
        c.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?))
        })?;
    if busy != 0 {
        // Another connection (a second process on the same file) is reading: the old images stay
        // in the WAL until the next checkpoint. This service holds a single connection.
        tracing::warn!("WAL checkpoint after delete was blocked by a reader");
    }
    Ok(())
}

fn decode_voice(id: &str, bytes: Option<&[u8]>) -> Result<SpeakerProfile, StoreError> {
    match bytes {
        None => Ok(SpeakerProfile::default()),
        Some(b) => SpeakerProfile::from_bytes(b).map_err(|e| StoreError::Corrupt {
            id: id.to_owned(),
            reason: e.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(seconds: f64, fill: f32) -> SpeakerProfile {
        SpeakerProfile {
            speech_seconds: seconds,
            partial_count: 3,
            partial_sum: vec![fill; speech::encoder::EMBEDDING],
            short_count: 5,
            short_sum: vec![fill * 2.0; speech::encoder::EMBEDDING],
        }
    }

    #[test]
    fn profiles_round_trip_and_survive_reopening() {
        let dir = tempfile::tempdir().unwrap();
        let id;
        {
            let store = Store::open_dir(dir.path()).unwrap();
            let rec = store.create("Ada", Gender::Female, Some(36)).unwrap();
            id = rec.profile_id;
            assert_eq!(store.get(id).unwrap().unwrap(), rec);
            let (voice, version) = store.voice(id).unwrap().unwrap();
            assert!(voice.is_empty());
            assert_eq!(version, 0);
            assert_eq!(
                store.store_voice(id, 0, &profile(12.5, 0.25)).unwrap(),
                StoreOutcome::Stored
            );
            // A writer holding the old version loses instead of overwriting.
            assert_eq!(
                store.store_voice(id, 0, &profile(1.0, 0.5)).unwrap(),
                StoreOutcome::Conflict
            );
        }
        let store = Store::open_dir(dir.path()).unwrap();
        let rec = store.get(id).unwrap().unwrap();
        assert_eq!(
            (rec.name.as_str(), rec.gender, rec.age),
            ("Ada", Gender::Female, Some(36))
        );
        assert_eq!(rec.speech_seconds, 12.5);
        assert_eq!(rec.enrollment_version, 1);
        assert_eq!(store.voice(id).unwrap().unwrap().0, profile(12.5, 0.25));
        assert_eq!(store.voices().unwrap().len(), 1);
        let patched = store
            .update_metadata(
                id,
                &MetadataPatch {
                    name: Some("Ada L.".into()),
                    gender: None,
                    age: Some(None),
                },
            )
            .unwrap()
            .unwrap();
        assert_eq!((patched.name.as_str(), patched.age), ("Ada L.", None));
        assert!(store.delete(id).unwrap());
        assert!(!store.delete(id).unwrap());
        assert!(store.get(id).unwrap().is_none());
        assert_eq!(
            store.store_voice(id, 1, &profile(1.0, 0.5)).unwrap(),
            StoreOutcome::Missing
        );
        assert_eq!(store.integrity_check().unwrap(), "ok");
    }

    fn contains(haystack: &[u8], needle: &[u8]) -> bool {
        haystack.windows(needle.len()).any(|w| w == needle)
    }

    fn file_bytes(path: &Path) -> Vec<u8> {
        let mut all = std::fs::read(path).unwrap_or_default();
        let mut wal = path.as_os_str().to_owned();
        wal.push("-wal");
        all.extend(std::fs::read(PathBuf::from(wal)).unwrap_or_default());
        all
    }

    #[test]
    fn deleted_voice_bytes_do_not_linger_in_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open_dir(dir.path()).unwrap();
        // Distinctive float patterns, searched for in the raw database and WAL files.
        let a = profile(20.0, 0.123_456_7);
        let b = profile(21.0, 0.765_432_1);
        let keep = store.create("Keep", Gender::Male, None).unwrap().profile_id;
        let gone = store
            .create("Gone", Gender::NonBinary, None)
            .unwrap()
            .profile_id;
        store.store_voice(keep, 0, &a).unwrap();
        // Two enrollment writes: the first version must be erased too.
        store.store_voice(gone, 0, &profile(5.0, 0.5)).unwrap();
        store.store_voice(gone, 1, &b).unwrap();
        let needle = |p: &SpeakerProfile| p.to_bytes()[24..24 + 64].to_vec();
        assert!(
            contains(&file_bytes(store.path()), &needle(&b)),
            "the test must see the bytes before deleting"
        );
        assert!(store.delete(gone).unwrap());
        let bytes = file_bytes(store.path());
        assert!(
            !contains(&bytes, &needle(&b)),
            "deleted voice data still in the files"
        );
        assert!(
            !contains(&bytes, &needle(&profile(5.0, 0.5))),
            "an older version lingers"
        );
        assert!(!contains(&bytes, b"Gone"), "deleted name lingers");
        assert!(contains(&bytes, &needle(&a)));
        assert_eq!(store.delete_all().unwrap(), 1);
        assert!(!contains(&file_bytes(store.path()), &needle(&a)));
        assert!(store.list().unwrap().is_empty());
    }
}
