//! From session logs to the numbers of the paper's Table I and its statistical tests.
//!
//! **Aggregation.** The paper defines the error of a turn as the difference between the
//! highest and lowest values among the speakers (the Hub logs it as `speaking_time_error`
//! and `word_count_error`, computed on the moving window). Each session is reduced to one
//! value per metric, the mean over its turns; a policy's table entry is the mean and the
//! sample standard deviation (n - 1 denominator) of those session means. Sessions are thus
//! the unit of analysis, as the tests assume independent observations. Turns per session
//! are aggregated the same way. Sessions without any turn carry no value and are listed
//! as excluded.
//!
//! **Tests.** Shapiro-Wilk on the session means of every policy and metric; two-sided
//! Mann-Whitney U (scipy's `method="auto"`) for N against every other policy and for every
//! pair of BH, BS, CH, CS (which includes BH-BS and CH-CS). A test that needs more sessions
//! than a policy has is skipped with the reason, never a failure.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::StudyError;
use crate::log::{Policy, SessionLog, read_log_file};
use crate::stats::{MwuMethod, StatsError, mann_whitney_u, shapiro_wilk};

/// Fewer sessions than this in a policy and its tests are skipped: Shapiro-Wilk is not
/// defined below 3 values, and a rank test on 1 or 2 sessions says nothing.
pub const MIN_SESSIONS_FOR_TESTS: usize = 3;

/// The per-session quantities of Table I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Mean over the turns of (highest - lowest) speaking time in the moving window.
    SpeakingTimeError,
    /// Mean over the turns of (highest - lowest) word count in the moving window.
    WordCountError,
    /// Mean over the turns of the number of Louvain communities.
    Communities,
}

impl Metric {
    /// All metrics, in table order.
    pub const ALL: [Self; 3] = [
        Self::SpeakingTimeError,
        Self::WordCountError,
        Self::Communities,
    ];

    /// The key used in `results.json`.
    #[must_use]
    pub fn key(self) -> &'static str {
        match self {
            Self::SpeakingTimeError => "speaking_time_error",
            Self::WordCountError => "word_count_error",
            Self::Communities => "communities",
        }
    }

    /// The row label of the paper's Table I.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::SpeakingTimeError => "Average speaking time error (s)",
            Self::WordCountError => "Average number of words error",
            Self::Communities => "Average number of communities",
        }
    }

    /// Decimals shown in the Markdown table.
    pub(crate) fn decimals(self) -> usize {
        match self {
            Self::SpeakingTimeError | Self::WordCountError => 1,
            Self::Communities => 2,
        }
    }
}

/// One session reduced to its per-turn means.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionSummary {
    /// The session id.
    pub session_id: String,
    /// Its policy.
    pub policy: Policy,
    /// The log file it came from.
    pub source: PathBuf,
    /// Whether its participants were simulated.
    pub simulated: bool,
    /// Number of turns.
    pub turns: usize,
    /// Mean speaking-time error over the turns.
    pub speaking_time_error: f64,
    /// Mean word-count error over the turns.
    pub word_count_error: f64,
    /// Mean number of communities over the turns.
    pub communities: f64,
}

impl SessionSummary {
    fn of(log: &SessionLog) -> Option<Self> {
        let n = log.turns.len();
        if n == 0 {
            return None;
        }
        let mean = |f: &dyn Fn(&crate::log::TurnRecord) -> f64| {
            log.turns.iter().map(f).sum::<f64>() / n as f64
        };
        Some(Self {
            session_id: log.start.session_id.clone(),
            policy: log.start.policy,
            source: log.source.clone(),
            simulated: log.start.simulated,
            turns: n,
            speaking_time_error: mean(&|t| t.speaking_time_error),
            word_count_error: mean(&|t| t.word_count_error),
            communities: mean(&|t| t.number_of_communities as f64),
        })
    }

    /// The session's value of a metric.
    #[must_use]
    pub fn value(&self, metric: Metric) -> f64 {
        match metric {
            Metric::SpeakingTimeError => self.speaking_time_error,
            Metric::WordCountError => self.word_count_error,
            Metric::Communities => self.communities,
        }
    }
}

/// Mean and sample standard deviation over sessions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanSd {
    /// Mean; None without sessions.
    pub mean: Option<f64>,
    /// Sample standard deviation (n - 1); None with fewer than two sessions.
    pub sd: Option<f64>,
}

impl MeanSd {
    /// Mean and sample sd of `values`.
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self {
                mean: None,
                sd: None,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n >= 2).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Self {
            mean: Some(mean),
            sd,
        }
    }

    pub(crate) fn format(self, decimals: usize) -> String {
        match (self.mean, self.sd) {
            (Some(m), Some(s)) => format!("{m:.decimals$} ± {s:.decimals$}"),
            (Some(m), None) => format!("{m:.decimals$}"),
            _ => "–".to_owned(),
        }
    }
}

/// Table I's column for one policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicySummary {
    /// Number of sessions (with at least one turn).
    pub sessions: usize,
    /// Turns per session.
    pub turns: MeanSd,
    /// Session means of the speaking-time error.
    pub speaking_time_error: MeanSd,
    /// Session means of the word-count error.
    pub word_count_error: MeanSd,
    /// Session means of the number of communities.
    pub communities: MeanSd,
}

impl PolicySummary {
    /// The entry of a metric.
    #[must_use]
    pub fn metric(&self, metric: Metric) -> MeanSd {
        match metric {
            Metric::SpeakingTimeError => self.speaking_time_error,
            Metric::WordCountError => self.word_count_error,
            Metric::Communities => self.communities,
        }
    }
}

/// A Mann-Whitney U test between two policies on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MannWhitneyResult {
    /// The metric compared.
    pub metric: Metric,
    /// First policy; U is its statistic.
    pub a: Policy,
    /// Second policy.
    pub b: Policy,
    /// Sessions of `a`.
    pub n_a: usize,
    /// Sessions of `b`.
    pub n_b: usize,
    /// U of the first sample.
    #[serde(rename = "U")]
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// "exact" or "asymptotic".
    pub method: &'static str,
}

/// A Shapiro-Wilk test of one policy's session means.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapiroWilkResult {
    /// The policy.
    pub policy: Policy,
    /// The metric.
    pub metric: Metric,
    /// Number of sessions tested.
    pub n: usize,
    /// W statistic.
    #[serde(rename = "W")]
    pub w: f64,
    /// p-value.
    pub p: f64,
}

/// A test that could not be run, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedTest {
    /// "shapiro_wilk" or "mann_whitney_u".
    pub test: &'static str,
    /// The metric.
    pub metric: Metric,
    /// The policies involved (one for Shapiro-Wilk, two for Mann-Whitney).
    pub policies: Vec<Policy>,
    /// Why it was skipped.
    pub reason: String,
}

/// A session left out of the analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcludedSession {
    /// The session id.
    pub session_id: String,
    /// Its log file.
    pub source: PathBuf,
    /// Why.
    pub reason: String,
}

/// The whole analysis: what `results.json` holds, plus the logs for the figures.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// How the numbers were aggregated, in words.
    pub aggregation: &'static str,
    /// Table I, per policy present in the logs.
    pub policies: BTreeMap<Policy, PolicySummary>,
    /// Mann-Whitney U tests.
    pub tests: Vec<MannWhitneyResult>,
    /// Shapiro-Wilk tests.
    pub shapiro_wilk: Vec<ShapiroWilkResult>,
    /// Tests that were not run.
    pub skipped_tests: Vec<SkippedTest>,
    /// Every session analysed.
    pub sessions: Vec<SessionSummary>,
    /// Sessions left out.
    pub excluded_sessions: Vec<ExcludedSession>,
    /// The logs themselves, for the figures.
    #[serde(skip)]
    pub logs: Vec<SessionLog>,
}

const AGGREGATION: &str = "per session, each metric is averaged over the session's turns; per policy, \
     mean and sample standard deviation (n - 1) of these session means; tests use the session means";

/// The comparisons of the paper: N against each other policy, then every pair of the
/// four steering policies (BH-BS and CH-CS among them).
#[must_use]
pub fn comparisons() -> Vec<(Policy, Policy)> {
    use Policy::{BH, BS, CH, CS, N};
    let mut pairs = vec![(N, BH), (N, BS), (N, CH), (N, CS)];
    let steering = [BH, BS, CH, CS];
    for (i, &a) in steering.iter().enumerate() {
        for &b in &steering[i + 1..] {
            pairs.push((a, b));
        }
    }
    pairs
}

/// Read the logs under `paths` (files, or directories searched recursively for `.jsonl`)
/// and analyse them.
///
/// A log file that cannot be read or parsed is reported on stderr and skipped: one bad
/// file must not hide every other session of the study.
///
/// # Errors
/// A path given that cannot be read ([`StudyError::Io`]; what cannot be read inside a
/// directory given is skipped like a bad file), a session id seen twice
/// ([`StudyError::DuplicateSession`]), no session at all ([`StudyError::NoSessions`]), or,
/// when no file could be read, the first file's problem ([`StudyError::Malformed`]).
pub fn analyze_paths(paths: &[PathBuf]) -> Result<Analysis, StudyError> {
    let mut files = Vec::new();
    for path in paths {
        collect_log_files(path, &mut files)?;
    }
    let mut logs = Vec::new();
    let mut first_error = None;
    for file in &files {
        match read_log_file(file) {
            Ok(read) => logs.extend(read),
            Err(error) => {
                eprintln!("skipping {error}");
                first_error.get_or_insert(error);
            }
        }
    }
    // Nothing readable: the first problem says more than "no sessions".
    if let (true, Some(error)) = (logs.is_empty(), first_error) {
        return Err(error);
    }
    if logs.is_empty() {
        let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        return Err(StudyError::NoSessions {
            paths: shown.join(", "),
        });
    }
    Analysis::from_logs(logs)
}

fn collect_log_files(path: &Path, out: &mut Vec<PathBuf>) -> Result<(), StudyError> {
    let io = |source| StudyError::Io {
        path: path.to_owned(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_dir() {
        // A file named explicitly is read whatever its extension.
        out.push(path.to_owned());
        return Ok(());
    }
    let mut searched = HashSet::new();
    search_dir(path, &mut searched, out).map_err(io)
}

/// The `.jsonl` files under `dir`, sorted, so that the analysis (and the choice of example
/// sessions) is reproducible. Each directory is searched once (a symbolic link back up the
/// tree would otherwise be followed for ever); what is found inside but cannot be read, or is
/// not a regular file (a FIFO would block the analysis), is reported on stderr and skipped, as
/// a bad log file is. Only `dir` itself failing is an error.
fn search_dir(
    dir: &Path,
    searched: &mut HashSet<PathBuf>,
    out: &mut Vec<PathBuf>,
) -> std::io::Result<()> {
    if !searched.insert(std::fs::canonicalize(dir)?) {
        eprintln!("skipping {}: a directory already searched", dir.display());
        return Ok(());
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    entries.sort();
    for entry in entries {
        let meta = match std::fs::metadata(&entry) {
            Ok(meta) => meta,
            Err(error) => {
                eprintln!("skipping {}: {error}", entry.display());
                continue;
            }
        };
        if meta.is_dir() {
            if let Err(error) = search_dir(&entry, searched, out) {
                eprintln!("skipping {}: {error}", entry.display());
            }
        } else if entry.extension().is_some_and(|e| e == "jsonl") {
            if meta.is_file() {
                out.push(entry);
            } else {
                eprintln!("skipping {}: not a regular file", entry.display());
            }
        }
    }
    Ok(())
}

impl Analysis {
    /// One Markdown bullet per test that could not be run, and why.
    pub(crate) fn write_skipped_tests(&self, md: &mut String) {
        for s in &self.skipped_tests {
            let who: Vec<&str> = s.policies.iter().map(|p| p.code()).collect();
            let _ = writeln!(
                md,
                "- {} {} on {}: {}",
                s.test,
                who.join(" vs "),
                s.metric.key(),
                s.reason
            );
        }
    }

    /// Analyse sessions already read.
    ///
    /// # Errors
    /// [`StudyError::DuplicateSession`] if two sessions share an id (the same log read
    /// twice would otherwise count double); [`StudyError::NoSessions`] for an empty list.
    pub fn from_logs(logs: Vec<SessionLog>) -> Result<Self, StudyError> {
        if logs.is_empty() {
            return Err(StudyError::NoSessions {
                paths: "(no logs given)".into(),
            });
        }
        let mut seen: HashMap<&str, &Path> = HashMap::new();
        for log in &logs {
            if let Some(first) = seen.insert(&log.start.session_id, &log.source) {
                return Err(StudyError::DuplicateSession {
                    session_id: log.start.session_id.clone(),
                    first: first.to_owned(),
                    second: log.source.clone(),
                });
            }
        }

        let mut sessions = Vec::new();
        let mut excluded_sessions = Vec::new();
        for log in &logs {
            match SessionSummary::of(log) {
                Some(s) => sessions.push(s),
                None => excluded_sessions.push(ExcludedSession {
                    session_id: log.start.session_id.clone(),
                    source: log.source.clone(),
                    reason: "no turns".into(),
                }),
            }
        }

        let values = |policy: Policy, metric: Metric| -> Vec<f64> {
            sessions
                .iter()
                .filter(|s| s.policy == policy)
                .map(|s| s.value(metric))
                .collect()
        };
        let count = |policy: Policy| sessions.iter().filter(|s| s.policy == policy).count();

        let mut policies = BTreeMap::new();
        for policy in Policy::ALL {
            let n = count(policy);
            if n == 0 {
                continue;
            }
            let turns: Vec<f64> = sessions
                .iter()
                .filter(|s| s.policy == policy)
                .map(|s| s.turns as f64)
                .collect();
            policies.insert(
                policy,
                PolicySummary {
                    sessions: n,
                    turns: MeanSd::of(&turns),
                    speaking_time_error: MeanSd::of(&values(policy, Metric::SpeakingTimeError)),
                    word_count_error: MeanSd::of(&values(policy, Metric::WordCountError)),
                    communities: MeanSd::of(&values(policy, Metric::Communities)),
                },
            );
        }

        let mut skipped_tests = Vec::new();
        let too_few = |policy: Policy| {
            let n = count(policy);
            (n < MIN_SESSIONS_FOR_TESTS).then(|| {
                format!("{policy} has {n} session(s), at least {MIN_SESSIONS_FOR_TESTS} are needed")
            })
        };

        let mut shapiro = Vec::new();
        for policy in Policy::ALL {
            for metric in Metric::ALL {
                let skip = |reason: String| SkippedTest {
                    test: "shapiro_wilk",
                    metric,
                    policies: vec![policy],
                    reason,
                };
                if let Some(reason) = too_few(policy) {
                    skipped_tests.push(skip(reason));
                    continue;
                }
                let x = values(policy, metric);
                match shapiro_wilk(&x) {
                    Ok(r) => shapiro.push(ShapiroWilkResult {
                        policy,
                        metric,
                        n: x.len(),
                        w: r.w,
                        p: r.p,
                    }),
                    Err(e) => skipped_tests.push(skip(stats_reason(&e))),
                }
            }
        }

        let mut tests = Vec::new();
        for metric in Metric::ALL {
            for (a, b) in comparisons() {
                let skip = |reason: String| SkippedTest {
                    test: "mann_whitney_u",
                    metric,
                    policies: vec![a, b],
                    reason,
                };
                if let Some(reason) = too_few(a).or_else(|| too_few(b)) {
                    skipped_tests.push(skip(reason));
                    continue;
                }
                let (x, y) = (values(a, metric), values(b, metric));
                match mann_whitney_u(&x, &y, MwuMethod::Auto) {
                    Ok(r) => tests.push(MannWhitneyResult {
                        metric,
                        a,
                        b,
                        n_a: x.len(),
                        n_b: y.len(),
                        u: r.u,
                        p: r.p,
                        method: r.method.as_str(),
                    }),
                    Err(e) => skipped_tests.push(skip(stats_reason(&e))),
                }
            }
        }

        Ok(Self {
            aggregation: AGGREGATION,
            policies,
            tests,
            shapiro_wilk: shapiro,
            skipped_tests,
            sessions,
            excluded_sessions,
            logs,
        })
    }

    /// The Mann-Whitney test of `a` against `b` on `metric`, if it was run.
    #[must_use]
    pub fn test(&self, metric: Metric, a: Policy, b: Policy) -> Option<&MannWhitneyResult> {
        self.tests
            .iter()
            .find(|t| t.metric == metric && t.a == a && t.b == b)
    }

    /// `results.json`: the whole analysis, pretty-printed, with the paper's findings
    /// checked (`findings`, as in the report; `met` is null for a check the run cannot make).
    ///
    /// # Errors
    /// Only if serialisation fails (it cannot for these types).
    pub fn results_json(&self) -> Result<String, StudyError> {
        let mut value = serde_json::to_value(self).map_err(StudyError::Json)?;
        if let Some(fields) = value.as_object_mut() {
            let findings = crate::findings::check_findings(self);
            fields.insert(
                "findings".into(),
                serde_json::to_value(findings).map_err(StudyError::Json)?,
            );
        }
        let mut text = serde_json::to_string_pretty(&value).map_err(StudyError::Json)?;
        text.push('\n');
        Ok(text)
    }

    /// `table.md`: Table I (means ± sd per policy), the p-values of the Mann-Whitney tests,
    /// and the Shapiro-Wilk tests.
    #[must_use]
    pub fn table_markdown(&self) -> String {
        let mut md = String::new();
        let cols: Vec<Policy> = self.policies.keys().copied().collect();
        let header = |md: &mut String, first: &str, names: &[String]| {
            let _ = writeln!(md, "| {first} | {} |", names.join(" | "));
            let _ = writeln!(md, "|---|{}", "---|".repeat(names.len()));
        };
        let names: Vec<String> = cols.iter().map(|p| p.code().to_owned()).collect();

        md.push_str("# Table I: mean ± sd per policy\n\n");
        header(&mut md, "Policy", &names);
        let row =
            |label: &str, cells: Vec<String>| format!("| {label} | {} |\n", cells.join(" | "));
        md.push_str(&row(
            "Sessions",
            cols.iter()
                .map(|p| self.policies[p].sessions.to_string())
                .collect(),
        ));
        md.push_str(&row(
            "Turns per session",
            cols.iter()
                .map(|p| self.policies[p].turns.format(1))
                .collect(),
        ));
        for metric in Metric::ALL {
            let cells = cols
                .iter()
                .map(|p| self.policies[p].metric(metric).format(metric.decimals()))
                .collect();
            md.push_str(&row(metric.label(), cells));
        }
        let _ = write!(md, "\nAggregation: {AGGREGATION}.\n");

        md.push_str("\n# Mann-Whitney U tests (two-sided): p (U of the first policy)\n\n");
        let metric_names: Vec<String> = Metric::ALL.iter().map(|m| m.key().to_owned()).collect();
        header(&mut md, "Comparison", &metric_names);
        for (a, b) in comparisons() {
            let cells: Vec<String> = Metric::ALL
                .iter()
                .map(|&m| match self.test(m, a, b) {
                    Some(t) => format!("{} (U = {})", format_p(t.p), t.u),
                    None => "skipped".to_owned(),
                })
                .collect();
            md.push_str(&row(&format!("{a} vs {b}"), cells));
        }

        md.push_str("\n# Shapiro-Wilk tests of the session means: W, p\n\n");
        header(&mut md, "Policy", &metric_names);
        for &policy in &cols {
            let cells: Vec<String> = Metric::ALL
                .iter()
                .map(|&m| {
                    self.shapiro_wilk
                        .iter()
                        .find(|s| s.policy == policy && s.metric == m)
                        .map_or_else(
                            || "skipped".to_owned(),
                            |s| format!("W = {:.3}, p = {}", s.w, format_p(s.p)),
                        )
                })
                .collect();
            md.push_str(&row(policy.code(), cells));
        }

        if !self.skipped_tests.is_empty() {
            md.push_str("\n# Skipped tests\n\n");
            self.write_skipped_tests(&mut md);
        }
        if !self.excluded_sessions.is_empty() {
            md.push_str("\n# Excluded sessions\n\n");
            for e in &self.excluded_sessions {
                let _ = writeln!(
                    md,
                    "- {} ({}): {}",
                    e.session_id,
                    e.source.display(),
                    e.reason
                );
            }
        }
        md
    }

    /// Write `results.json`, `table.md` and (with the `figures` feature) `figures/` into
    /// `dir`, creating it if needed.
    ///
    /// # Errors
    /// [`StudyError::Io`] for files that cannot be written; with figures, a missing font
    /// ([`StudyError::FontMissing`]) or a drawing failure ([`StudyError::Plot`]).
    pub fn write_outputs(&self, dir: &Path) -> Result<Outputs, StudyError> {
        let write = |path: PathBuf, text: &str| {
            std::fs::write(&path, text).map_err(|source| StudyError::Io {
                path: path.clone(),
                source,
            })?;
            Ok::<_, StudyError>(path)
        };
        std::fs::create_dir_all(dir).map_err(|source| StudyError::Io {
            path: dir.to_owned(),
            source,
        })?;
        let results_json = write(dir.join("results.json"), &self.results_json()?)?;
        let table_md = write(dir.join("table.md"), &self.table_markdown())?;
        #[cfg(feature = "figures")]
        let (figures, figures_skipped) = {
            let report = crate::figures::write_figures(self, &dir.join("figures"))?;
            (report.files, report.skipped)
        };
        #[cfg(not(feature = "figures"))]
        let (figures, figures_skipped) = (
            Vec::new(),
            vec!["built without the `figures` feature".to_owned()],
        );
        Ok(Outputs {
            results_json,
            table_md,
            figures,
            figures_skipped,
        })
    }
}

/// What [`Analysis::write_outputs`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outputs {
    /// Path of `results.json`.
    pub results_json: PathBuf,
    /// Path of `table.md`.
    pub table_md: PathBuf,
    /// Every figure file written (SVG and PNG).
    pub figures: Vec<PathBuf>,
    /// Figures not drawn, and why (e.g. no session of the policy).
    pub figures_skipped: Vec<String>,
}

fn stats_reason(e: &StatsError) -> String {
    match e {
        StatsError::ZeroRange => "all session values are equal".to_owned(),
        other => other.to_string(),
    }
}

pub(crate) fn format_p(p: f64) -> String {
    if p >= 0.001 {
        format!("{p:.3}")
    } else {
        format!("{p:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_sd_uses_the_sample_sd() {
        let m = MeanSd::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m.mean, Some(5.0));
        assert!((m.sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            MeanSd::of(&[3.0]),
            MeanSd {
                mean: Some(3.0),
                sd: None
            }
        );
        assert_eq!(
            MeanSd::of(&[]),
            MeanSd {
                mean: None,
                sd: None
            }
        );
        assert_eq!(MeanSd::of(&[1.0, 2.0]).format(1), "1.5 ± 0.7");
    }

    #[test]
    fn the_paper_comparisons() {
        let pairs = comparisons();
        assert_eq!(pairs.len(), 10);
        use Policy::{BH, BS, CH, CS, N};
        for p in [
            (N, BH),
            (N, BS),
            (N, CH),
            (N, CS),
            (BH, BS),
            (CH, CS),
            (BH, CH),
            (BS, CS),
        ] {
            assert!(pairs.contains(&p), "{p:?}");
        }
    }

    #[test]
    fn p_values_format() {
        assert_eq!(format_p(0.04567), "0.046");
        assert_eq!(format_p(0.000_123), "1.2e-4");
    }
}
