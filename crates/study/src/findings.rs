//! The paper's findings as checks on one analysis: does this run show what Table I shows?
//!
//! The paper reports, for its 15 sessions per policy: under N "the number of communities
//! never drops below three" (Table I: 3.0 ± 0.5) and starts "from four" (every speaker on
//! their own); both Community policies bring it to about 2 (p < 0.01), and so do the
//! Balancing ones (Table I: 1.9, 2.0); Balancing cuts the speaking-time error from 40 s to
//! 7-8 s (p < 0.01); hard and soft variants do not differ. The margins below turn those
//! statements into pass/fail checks ([`FINDINGS`]); they are the project's reading of the
//! paper (issue 13), not numbers the paper states, and they are shown in the report next to
//! each check so a reader can judge them.

use std::fmt::Write;

use serde::Serialize;

use crate::analysis::{Analysis, Metric, format_p};
use crate::log::Policy;

/// The margins of the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FindingMargins {
    /// N's mean number of communities must lie within this of the paper's 3.0...
    pub n_communities: (f64, f64),
    /// ...and at least this share of N sessions must start with every speaker apart.
    pub n_start_apart_share: f64,
    /// Each steering policy's communities at least this far below N's...
    pub community_drop: f64,
    /// ...and every test of a finding at this level (two-sided Mann-Whitney, session means);
    /// "not significant" means p at or above it.
    pub alpha: f64,
    /// N's mean speaking-time error must lie within this range (the paper's 40 ± 26 s)...
    pub n_speaking_time: (f64, f64),
    /// ...and Balancing's at most this share of it.
    pub balancing_time_share: f64,
}

/// The margins used by `cair experiment` and `cair analyze` (issue 13's done-when).
pub const FINDINGS: FindingMargins = FindingMargins {
    n_communities: (2.5, 3.5),
    n_start_apart_share: 0.9,
    community_drop: 0.7,
    alpha: 0.01,
    n_speaking_time: (14.0, 66.0),
    balancing_time_share: 1.0 / 3.0,
};

/// One check: what the paper says, what this run shows, and whether that agrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FindingCheck {
    /// The finding, with its margin.
    pub finding: String,
    /// What this run shows.
    pub ours: String,
    /// `None` when the run lacks what the check needs (a policy without sessions, a
    /// skipped test).
    pub met: Option<bool>,
}

fn mean(a: &Analysis, policy: Policy, metric: Metric) -> Option<f64> {
    a.policies.get(&policy)?.metric(metric).mean
}

fn p(a: &Analysis, metric: Metric, x: Policy, y: Policy) -> Option<f64> {
    a.test(metric, x, y).map(|t| t.p).filter(|p| p.is_finite())
}

/// The checks of [`FINDINGS`] on `a`, in the report's order.
#[must_use]
pub fn check_findings(a: &Analysis) -> Vec<FindingCheck> {
    use Policy::{BH, BS, CH, CS, N};
    let m = &FINDINGS;
    let mut checks = Vec::new();
    let missing = |finding: String| FindingCheck {
        finding,
        ours: "not in this run".into(),
        met: None,
    };

    // A mean that must lie within a range.
    let within = |what: &str, paper: &str, value: Option<f64>, (lo, hi): (f64, f64), unit: &str| {
        let finding = format!("{what} within {lo} to {hi}{unit} (paper {paper})");
        match value {
            Some(v) => FindingCheck {
                finding,
                ours: format!("{v:.2}{unit}"),
                met: Some((lo..=hi).contains(&v)),
            },
            None => missing(finding),
        }
    };

    let n_comm = mean(a, N, Metric::Communities);
    checks.push(within(
        "N communities",
        "3.0 ± 0.5",
        n_comm,
        m.n_communities,
        "",
    ));

    let finding = format!(
        "N sessions start with every speaker apart (\"from four\"), in at least {:.0} % of them",
        100.0 * m.n_start_apart_share
    );
    let starts: Vec<bool> = a
        .logs
        .iter()
        .filter(|l| l.start.policy == N)
        .filter_map(|l| {
            let first = l.turns.first()?;
            Some(first.number_of_communities == l.start.speakers.len())
        })
        .collect();
    checks.push(if starts.is_empty() {
        missing(finding)
    } else {
        let apart = starts.iter().filter(|s| **s).count();
        FindingCheck {
            finding,
            ours: format!("{apart} of {}", starts.len()),
            met: Some(apart as f64 >= m.n_start_apart_share * starts.len() as f64),
        }
    });

    for policy in [BH, BS, CH, CS] {
        let finding = format!(
            "{policy} communities at least {} below N, p < {}",
            m.community_drop, m.alpha
        );
        let drop = n_comm.zip(mean(a, policy, Metric::Communities));
        checks.push(match (drop, p(a, Metric::Communities, N, policy)) {
            (Some((n, c)), Some(p)) => FindingCheck {
                finding,
                ours: format!(
                    "{:.3} below (N {n:.2}, {policy} {c:.2}), p = {}",
                    n - c,
                    format_p(p)
                ),
                met: Some(n - c >= m.community_drop && p < m.alpha),
            },
            _ => missing(finding),
        });
    }

    for (x, y) in [(BH, BS), (CH, CS)] {
        let finding = format!(
            "{x} and {y} do not differ (p ≥ {}) in speaking time, words or communities",
            m.alpha
        );
        let ps: Option<Vec<f64>> = Metric::ALL.iter().map(|&k| p(a, k, x, y)).collect();
        checks.push(match ps {
            Some(ps) => {
                let lowest = ps.iter().copied().fold(f64::INFINITY, f64::min);
                FindingCheck {
                    finding,
                    ours: format!(
                        "p = {}",
                        ps.iter()
                            .map(|&p| format_p(p))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    met: Some(lowest >= m.alpha),
                }
            }
            None => missing(finding),
        });
    }

    let n_time = mean(a, N, Metric::SpeakingTimeError);
    checks.push(within(
        "N speaking-time error",
        "40 ± 26 s",
        n_time,
        m.n_speaking_time,
        " s",
    ));

    for policy in [BH, BS] {
        let finding = format!(
            "{policy} speaking-time error at most {:.2} of N's, p < {}",
            m.balancing_time_share, m.alpha
        );
        let times = n_time.zip(mean(a, policy, Metric::SpeakingTimeError));
        checks.push(match (times, p(a, Metric::SpeakingTimeError, N, policy)) {
            (Some((n, t)), Some(p)) if n > 0.0 => FindingCheck {
                finding,
                ours: format!(
                    "{:.2} of N ({t:.1} s vs {n:.1} s), p = {}",
                    t / n,
                    format_p(p)
                ),
                met: Some(t <= m.balancing_time_share * n && p < m.alpha),
            },
            _ => missing(finding),
        });
    }
    checks
}

/// The checks as a Markdown table, with a one-line verdict first.
#[must_use]
pub fn findings_markdown(checks: &[FindingCheck]) -> String {
    let met = checks.iter().filter(|c| c.met == Some(true)).count();
    let unmet = checks.iter().filter(|c| c.met == Some(false)).count();
    let open = checks.len() - met - unmet;
    let mut md = format!(
        "{met} of {} checks met, {unmet} not met, {open} not computable from this run. \
         The margins are the project's reading of the paper, not the paper's numbers \
         (`study::findings`).\n\n| finding | this run | met |\n|---|---|---|\n",
        checks.len()
    );
    for c in checks {
        let verdict = match c.met {
            Some(true) => "yes",
            Some(false) => "**no**",
            None => "–",
        };
        let _ = writeln!(md, "| {} | {} | {verdict} |", c.finding, c.ours);
    }
    md
}
