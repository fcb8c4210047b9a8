//! Study analysis: session logs to the paper's table, Shapiro-Wilk, Mann-Whitney U, figures.
//!
//! This crate owns what happens after the experiments: the schema of the session logs the
//! Hub writes ([`log`]), the statistics of the paper written to match scipy ([`stats`]),
//! the aggregation into Table I with its tests ([`analysis`]) and, behind the default
//! `figures` feature, the paper's figures as SVG and PNG (`figures`). It does not run
//! sessions (the Hub and the simulator do) nor parse command lines (`cair analyze` does).
//!
//! Layout:
//! - [`log`]: [`log::LogRecord`] and friends, JSON Lines reading with line-numbered errors;
//! - [`stats`]: Shapiro-Wilk (AS R94), Mann-Whitney U (exact and asymptotic), erfc;
//! - [`analysis`]: [`analyze_paths`], [`Analysis`], `results.json` and `table.md`;
//! - [`report`]: `report.md`, Table I beside the paper's with every test, parameters and figures;
//! - `figures` (feature `figures`): plotters charts, with a font found at run time.
//!
//! **Architecture Invariant:** no network, no async; with `default-features = false` the
//! crate depends only on serde, serde_json and thiserror, so the Hub can use the log types.

pub mod analysis;
#[cfg(feature = "figures")]
pub mod figures;
pub mod findings;
pub mod log;
pub mod report;
pub mod stats;

use std::path::PathBuf;

pub use analysis::{Analysis, Metric, Outputs, analyze_paths};
pub use findings::{FINDINGS, FindingCheck, check_findings};
pub use log::{LogRecord, Policy, SessionLog, SessionStart, TurnRecord};
pub use report::{PAPER_TABLE, ReportContext};

/// Everything that can go wrong between log files and output files.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A log line is not a valid record (line 0: the file as a whole).
    #[error("{path}:{line}: {message}")]
    Malformed {
        /// The log file.
        path: PathBuf,
        /// 1-based line number, 0 for the whole file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The same session id appears twice.
    #[error("session {session_id} appears twice: in {first} and in {second}")]
    DuplicateSession {
        /// The repeated id.
        session_id: String,
        /// Where it was first seen.
        first: PathBuf,
        /// Where it was seen again.
        second: PathBuf,
    },
    /// No session was found in the given paths.
    #[error("no session logs found in {paths}")]
    NoSessions {
        /// The paths searched.
        paths: String,
    },
    /// Serialising the results failed.
    #[error("cannot serialise the results: {0}")]
    Json(#[source] serde_json::Error),
    /// No usable font for the figures' text.
    #[error(
        "no font for the figures: tried {tried}; install Debian's fonts-dejavu-core \
         (scripts/setup/study.sh) or set CAIR_FONT to a TrueType file"
    )]
    FontMissing {
        /// The paths tried, and why each failed.
        tried: String,
    },
    /// Drawing a figure failed.
    #[error("figure {figure}: {message}")]
    Plot {
        /// The figure's file stem.
        figure: String,
        /// The backend's message.
        message: String,
    },
}
