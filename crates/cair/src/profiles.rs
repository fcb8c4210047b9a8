//! `cair profiles export|delete --site SITE`: a data subject's request, answered from the
//! data directory itself (the server may be running: SQLite waits for its writer, and a log
//! the Hub appends to meanwhile is read again).
//!
//! - **export**: the site's profiles (or one), their metadata and enrolment status, the
//!   audit log rows about them, and every session log record of the site that names them;
//!   the export itself is written to the audit log.
//! - **delete**: erases the profiles and their voice data (`registration::store`: secure
//!   delete, WAL truncated), writes the deletion to the audit log, and replaces the
//!   profile ids in the site's session logs by a pseudonym (`erased-…`), so the logs keep
//!   their statistics but no longer point at the person.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use registration::store::{Store, Who};
use serde_json::{Value, json};
use uuid::Uuid;

/// Who the audit log names for changes made with this command.
pub const CLI_ACTOR: &str = "cli";

fn check_site(site: &str) -> anyhow::Result<()> {
    if !service_kit::auth::valid_site_name(site) {
        bail!("--site {site:?} is not a site name (1-64 of a-z, 0-9, '-', '_')");
    }
    Ok(())
}

fn open(data_dir: &Path) -> anyhow::Result<Store> {
    let path = data_dir.join(registration::store::DB_FILE);
    if !path.exists() {
        bail!("no profile database at {}", path.display());
    }
    Store::open(&path).with_context(|| format!("opening {}", path.display()))
}

/// The session logs of a site (`DATA_DIR/sessions[/SITE]/*.jsonl`); none when the folder does
/// not exist, an error when it cannot be read (an erasure must not report success then).
fn session_logs(data_dir: &Path, site: &str) -> anyhow::Result<Vec<PathBuf>> {
    let dir = hub::session_log::site_dir(&data_dir.join("sessions"), site);
    match hub::session_log::log_files(&dir) {
        Ok(files) => Ok(files),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(anyhow::Error::new(e).context(format!("reading {}", dir.display()))),
    }
}

/// The data a site holds about its profiles (or `profile` only), as JSON.
pub fn export(data_dir: &Path, site: &str, profile: Option<Uuid>) -> anyhow::Result<Value> {
    check_site(site)?;
    let store = open(data_dir)?;
    let profiles: Vec<_> = store
        .list(site)?
        .into_iter()
        .filter(|p| profile.is_none_or(|id| p.profile_id == id))
        .collect();
    if let Some(id) = profile
        && profiles.is_empty()
    {
        bail!("site {site} has no profile {id}");
    }
    let ids: Vec<Uuid> = profiles.iter().map(|p| p.profile_id).collect();
    let names: Vec<String> = ids.iter().map(Uuid::to_string).collect();
    let mut audit = Vec::new();
    for id in &ids {
        // Every row: a data subject's export is complete (SQLite reads a huge LIMIT as none).
        audit.extend(store.audit_log(site, Some(*id), i64::MAX as usize)?);
    }
    let mut records = Vec::new();
    for path in session_logs(data_dir, site)? {
        let file = std::fs::File::open(&path)?;
        for line in BufReader::new(file).lines() {
            let line = line?;
            if names.iter().any(|n| line.contains(n.as_str()))
                && let Ok(record) = serde_json::from_str::<Value>(&line)
            {
                records.push(record);
            }
        }
    }
    store.record_export(
        Who {
            site,
            actor: CLI_ACTOR,
        },
        &ids,
    )?;
    Ok(json!({
        "site": site,
        "profiles": profiles,
        "audit": audit,
        "session_records": records,
    }))
}

/// Replaces the ids in one session log by their pseudonyms; `false` when it names none.
/// Written beside, then renamed over, so a crash leaves the old or the new file whole; read
/// again when the Hub appended a turn meanwhile (the file grew), so no turn is lost. The window
/// left, between the last length check and the rename, is microseconds: stop the server for
/// a guarantee.
fn rewrite_log(path: &Path, pseudonyms: &[(String, String)]) -> anyhow::Result<bool> {
    loop {
        let text = std::fs::read_to_string(path)?;
        if !pseudonyms.iter().any(|(id, _)| text.contains(id.as_str())) {
            return Ok(false);
        }
        let mut rewritten = text.clone();
        for (id, pseudonym) in pseudonyms {
            rewritten = rewritten.replace(id.as_str(), pseudonym);
        }
        let tmp = path.with_extension("jsonl.tmp");
        {
            let mut file = std::fs::File::create(&tmp)?;
            file.write_all(rewritten.as_bytes())?;
            file.sync_all()?;
        }
        if std::fs::metadata(path)?.len() == text.len() as u64 {
            std::fs::rename(&tmp, path)?;
            return Ok(true);
        }
    }
}

/// What [`delete`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deleted {
    /// Profiles erased.
    pub profiles: usize,
    /// Session log files rewritten with a pseudonym.
    pub logs_rewritten: usize,
}

/// Erases the site's profile `profile` (or, with `None`, every profile of the site) and
/// pseudonymises them in the site's session logs.
pub fn delete(data_dir: &Path, site: &str, profile: Option<Uuid>) -> anyhow::Result<Deleted> {
    check_site(site)?;
    let store = open(data_dir)?;
    let ids: Vec<Uuid> = match profile {
        Some(id) => vec![id],
        None => store.list(site)?.iter().map(|p| p.profile_id).collect(),
    };
    if ids.is_empty() {
        // Most likely a mistyped site: "erased 0" would read as a request answered.
        bail!(
            "site {site} has no profiles in {}: nothing erased; check --site",
            store.path().display()
        );
    }
    let who = Who {
        site,
        actor: CLI_ACTOR,
    };
    let mut erased = 0;
    for id in &ids {
        if store.delete(who, *id)? {
            erased += 1;
        }
    }
    let pseudonyms: Vec<(String, String)> = ids
        .iter()
        .map(|id| {
            let pseudonym = Uuid::new_v4().simple().to_string();
            (id.to_string(), format!("erased-{}", &pseudonym[..12]))
        })
        .collect();
    let mut logs_rewritten = 0;
    for path in session_logs(data_dir, site)? {
        if rewrite_log(&path, &pseudonyms)? {
            logs_rewritten += 1;
        }
    }
    if let Some(id) = profile
        && erased == 0
    {
        // Already gone (deleted through the API, or a run cut off after the erasure): its
        // traces in the logs are still pseudonymised, so a second run finishes the job. With
        // no trace either, the id is mistyped, another site's, or already erased: say so.
        if logs_rewritten == 0 {
            bail!(
                "site {site} has no profile {id}, and none of its session logs names it: nothing erased; check --site and --profile"
            );
        }
        eprintln!("site {site} has no profile {id} any more; its session logs were rewritten");
    }
    Ok(Deleted {
        profiles: erased,
        logs_rewritten,
    })
}
