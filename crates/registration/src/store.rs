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
//!
//! Sites: every profile belongs to one site (`service_kit::auth`); every read and write names
//! the site and sees only its profiles, so one site's token can neither read, change, enrol
//! into nor identify against another site's profiles (another site's id is "no profile").
//!
//! Audit: every change of a profile (create, update, enrol, delete, export) writes one row
//! of the `audit` table in the same transaction: when, which site, who (`site/token-name`),
//! what (the action and the names of the fields changed), never a value, audio or
//! transcript, so erasing a profile leaves no personal data in the audit log.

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

const SCHEMA_VERSION: i64 = 2;

/// The gender pronoun a speaker asked for, as the robot client spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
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

/// Who makes a change, for the audit log: the site whose profiles it touches and the
/// caller (`site/token-name`, `local`, or `cli` for `cair profiles`).
#[derive(Debug, Clone, Copy)]
pub struct Who<'a> {
    /// The site.
    pub site: &'a str,
    /// The caller.
    pub actor: &'a str,
}

/// One row of the audit log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct AuditEntry {
    /// Unix seconds.
    pub at: i64,
    /// The site.
    pub site: String,
    /// Who (`site/token-name`).
    pub actor: String,
    /// `create`, `update`, `enrol`, `delete`, `delete_all`, `export`.
    pub action: String,
    /// The profile, when the action is about one.
    pub profile_id: Option<String>,
    /// What changed: field names, a count; never a value.
    pub detail: String,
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
    /// The file opened (device and inode): when `path` no longer names it (deleted or replaced
    /// while the service runs), every call fails instead of writing into a file that is gone.
    file: Option<(u64, u64)>,
}

/// The device and inode of the file at `path`, where the platform has them.
fn file_identity(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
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
             COMMIT;",
        )?;
        if version < 2 {
            // Version 1 had no sites: its profiles become the local site's.
            let has_site: bool = conn
                .prepare("SELECT 1 FROM pragma_table_info('profiles') WHERE name = 'site'")?
                .exists([])?;
            let tx = conn.unchecked_transaction()?;
            if !has_site {
                tx.execute_batch(
                    "ALTER TABLE profiles ADD COLUMN site TEXT NOT NULL DEFAULT 'local';",
                )?;
            }
            tx.execute_batch(
                "CREATE INDEX IF NOT EXISTS profiles_site ON profiles (site);
                 CREATE TABLE IF NOT EXISTS audit (
                     seq INTEGER PRIMARY KEY AUTOINCREMENT,
                     at INTEGER NOT NULL,
                     site TEXT NOT NULL,
                     actor TEXT NOT NULL,
                     action TEXT NOT NULL,
                     profile_id TEXT,
                     detail TEXT NOT NULL
                 );
                 CREATE INDEX IF NOT EXISTS audit_site ON audit (site, seq);
                 PRAGMA user_version = 2;",
            )?;
            tx.commit()?;
        }
        Ok(Self {
            conn: Mutex::new(conn),
            path: path.to_path_buf(),
            file: file_identity(path),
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
        if self.file.is_some() && file_identity(&self.path) != self.file {
            return Err(StoreError::FileGone {
                path: self.path.display().to_string(),
            });
        }
        f(&mut conn)
    }

    /// Creates a profile with no voice data.
    pub fn create(
        &self,
        who: Who<'_>,
        name: &str,
        gender: Gender,
        age: Option<u32>,
    ) -> Result<ProfileRecord, StoreError> {
        let id = Uuid::new_v4();
        let t = now();
        self.with(|c| {
            let tx = c.transaction()?;
            tx.execute(
                "INSERT INTO profiles (id, name, gender, age, created_at, updated_at, site) VALUES (?1, ?2, ?3, ?4, ?5, ?5, ?6)",
                params![id.to_string(), name, gender.as_str(), age.map(i64::from), t, who.site],
            )?;
            let fields = if age.is_some() { "name, gender, age" } else { "name, gender" };
            audit(&tx, who, "create", Some(id), fields)?;
            tx.commit()?;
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

    /// One profile's metadata, if it is the site's.
    pub fn get(&self, site: &str, id: Uuid) -> Result<Option<ProfileRecord>, StoreError> {
        let raw = self.with(|c| {
            Ok(c.query_row(
                &format!("SELECT {COLUMNS} FROM profiles WHERE id = ?1 AND site = ?2"),
                params![id.to_string(), site],
                record,
            )
            .optional()?)
        })?;
        raw.map(to_record).transpose()
    }

    /// Every profile of the site, oldest first.
    pub fn list(&self, site: &str) -> Result<Vec<ProfileRecord>, StoreError> {
        let raws = self.with(|c| {
            let mut stmt = c.prepare(&format!(
                "SELECT {COLUMNS} FROM profiles WHERE site = ?1 ORDER BY created_at, rowid"
            ))?;
            let rows = stmt
                .query_map([site], record)?
                .collect::<Result<Vec<_>, _>>()?;
            Ok(rows)
        })?;
        raws.into_iter().map(to_record).collect()
    }

    /// Changes metadata; `None` when the profile does not exist.
    pub fn update_metadata(
        &self,
        who: Who<'_>,
        id: Uuid,
        patch: &MetadataPatch,
    ) -> Result<Option<ProfileRecord>, StoreError> {
        let changed = self.with(|c| {
            let tx = c.transaction()?;
            let exists: Option<i64> = tx
                .query_row(
                    "SELECT 1 FROM profiles WHERE id = ?1 AND site = ?2",
                    params![id.to_string(), who.site],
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
            let fields: Vec<&str> = [
                patch.name.is_some().then_some("name"),
                patch.gender.is_some().then_some("gender"),
                patch.age.is_some().then_some("age"),
            ]
            .into_iter()
            .flatten()
            .collect();
            audit(&tx, who, "update", Some(id), &fields.join(", "))?;
            tx.commit()?;
            Ok(true)
        })?;
        if changed {
            self.get(who.site, id)
        } else {
            Ok(None)
        }
    }

    /// A profile's voice data (empty before any enrollment) and its enrollment version; `None`
    /// when the profile does not exist.
    pub fn voice(&self, site: &str, id: Uuid) -> Result<Option<(SpeakerProfile, i64)>, StoreError> {
        let row: Option<(Option<Vec<u8>>, i64)> = self.with(|c| {
            Ok(c.query_row(
                "SELECT voice, enrollment_version FROM profiles WHERE id = ?1 AND site = ?2",
                params![id.to_string(), site],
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
        who: Who<'_>,
        id: Uuid,
        expected_version: i64,
        profile: &SpeakerProfile,
    ) -> Result<StoreOutcome, StoreError> {
        let bytes = profile.to_bytes();
        self.with(|c| {
            let tx = c.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            let n = tx.execute(
                "UPDATE profiles SET voice = ?3, speech_seconds = ?4, enrollment_version = enrollment_version + 1, updated_at = ?5
                 WHERE id = ?1 AND enrollment_version = ?2 AND site = ?6",
                params![id.to_string(), expected_version, bytes, profile.speech_seconds, now(), who.site],
            )?;
            let outcome = if n == 1 {
                audit(&tx, who, "enrol", Some(id), "voice")?;
                StoreOutcome::Stored
            } else {
                let exists: Option<i64> = tx
                    .query_row(
                        "SELECT 1 FROM profiles WHERE id = ?1 AND site = ?2",
                        params![id.to_string(), who.site],
                        |r| r.get(0),
                    )
                    .optional()?;
                if exists.is_some() { StoreOutcome::Conflict } else { StoreOutcome::Missing }
            };
            tx.commit()?;
            Ok(outcome)
        })
    }

    /// Every profile of the site that holds voice data, with it.
    pub fn voices(&self, site: &str) -> Result<Vec<(Uuid, SpeakerProfile)>, StoreError> {
        let rows: Vec<(String, Vec<u8>)> = self.with(|c| {
            let mut stmt = c.prepare(
                "SELECT id, voice FROM profiles WHERE voice IS NOT NULL AND site = ?1 ORDER BY created_at, rowid",
            )?;
            let rows = stmt
                .query_map([site], |r| Ok((r.get(0)?, r.get(1)?)))?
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
    pub fn delete(&self, who: Who<'_>, id: Uuid) -> Result<bool, StoreError> {
        let n = self.with(|c| {
            let tx = c.transaction()?;
            let n = tx.execute(
                "DELETE FROM profiles WHERE id = ?1 AND site = ?2",
                params![id.to_string(), who.site],
            )?;
            if n > 0 {
                audit(
                    &tx,
                    who,
                    "delete",
                    Some(id),
                    "profile and voice data erased",
                )?;
            }
            tx.commit()?;
            erase(c)?;
            Ok(n)
        })?;
        Ok(n > 0)
    }

    /// Deletes every profile of the site and erases their voice data; returns how many
    /// there were.
    pub fn delete_all(&self, who: Who<'_>) -> Result<usize, StoreError> {
        self.with(|c| {
            let tx = c.transaction()?;
            let n = tx.execute("DELETE FROM profiles WHERE site = ?1", [who.site])?;
            audit(
                &tx,
                who,
                "delete_all",
                None,
                &format!("{n} profiles erased"),
            )?;
            tx.commit()?;
            erase(c)?;
            Ok(n)
        })
    }

    /// Notes in the audit log that profiles were exported (a data subject's request).
    pub fn record_export(&self, who: Who<'_>, ids: &[Uuid]) -> Result<(), StoreError> {
        self.with(|c| {
            let tx = c.transaction()?;
            for id in ids {
                audit(
                    &tx,
                    who,
                    "export",
                    Some(*id),
                    "metadata and enrolment status",
                )?;
            }
            tx.commit()?;
            Ok(())
        })
    }

    /// The site's audit log, oldest first; `profile` keeps only that profile's rows.
    pub fn audit_log(
        &self,
        site: &str,
        profile: Option<Uuid>,
        limit: usize,
    ) -> Result<Vec<AuditEntry>, StoreError> {
        self.with(|c| {
            let mut stmt = c.prepare(
                "SELECT at, site, actor, action, profile_id, detail FROM (
                     SELECT * FROM audit WHERE site = ?1 AND (?2 IS NULL OR profile_id = ?2)
                     ORDER BY seq DESC LIMIT ?3
                 ) ORDER BY seq",
            )?;
            let rows = stmt
                .query_map(
                    params![site, profile.map(|p| p.to_string()), limit as i64],
                    |r| {
                        Ok(AuditEntry {
                            at: r.get(0)?,
                            site: r.get(1)?,
                            actor: r.get(2)?,
                            action: r.get(3)?,
                            profile_id: r.get(4)?,
                            detail: r.get(5)?,
                        })
                    },
                )?
                .collect::<Result<Vec<_>, _>>()?;
            Ok(rows)
        })
    }

    /// Takes the database's write lock and lets it go, writing nothing: fails when the file
    /// cannot be written (read-only, locked past the busy timeout), for `/ready`.
    pub fn check_writable(&self) -> Result<(), StoreError> {
        self.with(|c| Ok(c.execute_batch("BEGIN IMMEDIATE; ROLLBACK;")?))
    }

    /// `PRAGMA integrity_check`: `"ok"` for a sound file.
    pub fn integrity_check(&self) -> Result<String, StoreError> {
        self.with(|c| Ok(c.query_row("PRAGMA integrity_check", [], |r| r.get(0))?))
    }
}

/// One audit row, inside the change's own transaction.
fn audit(
    tx: &rusqlite::Transaction<'_>,
    who: Who<'_>,
    action: &str,
    profile: Option<Uuid>,
    detail: &str,
) -> Result<(), StoreError> {
    tx.execute(
        "INSERT INTO audit (at, site, actor, action, profile_id, detail) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![now(), who.site, who.actor, action, profile.map(|p| p.to_string()), detail],
    )?;
    Ok(())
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

    const WHO: Who<'static> = Who {
        site: "local",
        actor: "test",
    };

    fn profile(seconds: f64, fill: f32) -> SpeakerProfile {
        SpeakerProfile {
            speech_seconds: seconds,
            partial_count: 3,
            partial_sum: vec![fill; speech::encoder::EMBEDDING],
            short_count: 5,
            short_sum: vec![fill * 2.0; speech::encoder::EMBEDDING],
            augmented_sums: vec![vec![fill * 3.0; speech::encoder::EMBEDDING]],
            legacy: false,
        }
    }

    #[test]
    fn profiles_round_trip_and_survive_reopening() {
        let dir = tempfile::tempdir().unwrap();
        let id;
        {
            let store = Store::open_dir(dir.path()).unwrap();
            let rec = store.create(WHO, "Ada", Gender::Female, Some(36)).unwrap();
            id = rec.profile_id;
            assert_eq!(store.get("local", id).unwrap().unwrap(), rec);
            let (voice, version) = store.voice("local", id).unwrap().unwrap();
            assert!(voice.is_empty());
            assert_eq!(version, 0);
            assert_eq!(
                store.store_voice(WHO, id, 0, &profile(12.5, 0.25)).unwrap(),
                StoreOutcome::Stored
            );
            // A writer holding the old version loses instead of overwriting.
            assert_eq!(
                store.store_voice(WHO, id, 0, &profile(1.0, 0.5)).unwrap(),
                StoreOutcome::Conflict
            );
        }
        let store = Store::open_dir(dir.path()).unwrap();
        let rec = store.get("local", id).unwrap().unwrap();
        assert_eq!(
            (rec.name.as_str(), rec.gender, rec.age),
            ("Ada", Gender::Female, Some(36))
        );
        assert_eq!(rec.speech_seconds, 12.5);
        assert_eq!(rec.enrollment_version, 1);
        assert_eq!(
            store.voice("local", id).unwrap().unwrap().0,
            profile(12.5, 0.25)
        );
        assert_eq!(store.voices("local").unwrap().len(), 1);
        let patched = store
            .update_metadata(
                WHO,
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
        assert!(store.delete(WHO, id).unwrap());
        assert!(!store.delete(WHO, id).unwrap());
        assert!(store.get("local", id).unwrap().is_none());
        assert_eq!(
            store.store_voice(WHO, id, 1, &profile(1.0, 0.5)).unwrap(),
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
        let keep = store
            .create(WHO, "Keep", Gender::Male, None)
            .unwrap()
            .profile_id;
        let gone = store
            .create(WHO, "Gone", Gender::NonBinary, None)
            .unwrap()
            .profile_id;
        store.store_voice(WHO, keep, 0, &a).unwrap();
        // Two enrollment writes: the first version must be erased too.
        store.store_voice(WHO, gone, 0, &profile(5.0, 0.5)).unwrap();
        store.store_voice(WHO, gone, 1, &b).unwrap();
        let needle = |p: &SpeakerProfile| p.to_bytes()[28..28 + 64].to_vec();
        assert!(
            contains(&file_bytes(store.path()), &needle(&b)),
            "the test must see the bytes before deleting"
        );
        assert!(store.delete(WHO, gone).unwrap());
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
        assert_eq!(store.delete_all(WHO).unwrap(), 1);
        assert!(!contains(&file_bytes(store.path()), &needle(&a)));
        assert!(store.list("local").unwrap().is_empty());
    }

    #[test]
    fn sites_see_only_their_own_profiles_and_changes_are_audited() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open_dir(dir.path()).unwrap();
        let a = Who {
            site: "school-a",
            actor: "school-a/office",
        };
        let b = Who {
            site: "school-b",
            actor: "school-b/office",
        };
        let ada = store
            .create(a, "Ada", Gender::Female, Some(9))
            .unwrap()
            .profile_id;
        let bob = store
            .create(b, "Bob", Gender::Male, None)
            .unwrap()
            .profile_id;
        store.store_voice(a, ada, 0, &profile(20.0, 0.5)).unwrap();
        assert_eq!(store.list("school-a").unwrap().len(), 1);
        assert!(store.get("school-b", ada).unwrap().is_none());
        assert!(store.voice("school-b", ada).unwrap().is_none());
        assert!(store.voices("school-b").unwrap().is_empty());
        assert_eq!(store.voices("school-a").unwrap().len(), 1);
        // Site B can neither enrol into, rename nor delete A's profile.
        assert_eq!(
            store.store_voice(b, ada, 1, &profile(1.0, 0.9)).unwrap(),
            StoreOutcome::Missing
        );
        assert!(
            store
                .update_metadata(
                    b,
                    ada,
                    &MetadataPatch {
                        name: Some("X".into()),
                        ..Default::default()
                    }
                )
                .unwrap()
                .is_none()
        );
        assert!(!store.delete(b, ada).unwrap());
        assert_eq!(store.delete_all(b).unwrap(), 1);
        assert!(store.get("school-a", ada).unwrap().is_some());
        assert!(store.get("school-b", bob).unwrap().is_none());
        store
            .update_metadata(
                a,
                ada,
                &MetadataPatch {
                    age: Some(Some(10)),
                    ..Default::default()
                },
            )
            .unwrap()
            .unwrap();
        assert!(store.delete(a, ada).unwrap());
        let log = store.audit_log("school-a", None, 100).unwrap();
        let actions: Vec<&str> = log.iter().map(|e| e.action.as_str()).collect();
        assert_eq!(actions, ["create", "enrol", "update", "delete"]);
        assert!(log.iter().all(|e| e.actor == "school-a/office"));
        assert_eq!(log[2].detail, "age");
        // No value is kept: the name is gone from the audit log and the file.
        assert!(log.iter().all(|e| !e.detail.contains("Ada")));
        let b_log = store.audit_log("school-b", None, 100).unwrap();
        assert_eq!(
            b_log.iter().map(|e| e.action.as_str()).collect::<Vec<_>>(),
            ["create", "delete_all"]
        );
        assert!(!contains(&file_bytes(store.path()), b"Ada"));
    }

    #[test]
    fn a_version_1_file_is_migrated_to_the_local_site() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(DB_FILE);
        {
            let c = Connection::open(&path).unwrap();
            c.execute_batch(
                "CREATE TABLE profiles (
                     id TEXT PRIMARY KEY NOT NULL, name TEXT NOT NULL, gender TEXT NOT NULL,
                     age INTEGER, created_at INTEGER NOT NULL, updated_at INTEGER NOT NULL,
                     speech_seconds REAL NOT NULL DEFAULT 0,
                     enrollment_version INTEGER NOT NULL DEFAULT 0, voice BLOB);
                 INSERT INTO profiles (id, name, gender, created_at, updated_at)
                 VALUES ('6f1c1d3e-8f0e-4a53-9a57-0c6d1b4f9a10', 'Old', 'nb', 1, 1);
                 PRAGMA user_version = 1;",
            )
            .unwrap();
        }
        let store = Store::open(&path).unwrap();
        let local = store.list("local").unwrap();
        assert_eq!(local.len(), 1);
        assert_eq!(local[0].name, "Old");
        assert!(store.list("school-a").unwrap().is_empty());
        drop(store);
        // Opening again is a no-op.
        assert_eq!(Store::open(&path).unwrap().list("local").unwrap().len(), 1);
    }
}
