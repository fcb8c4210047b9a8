//! The study report a researcher can attach: `report.md`, Markdown with the figures.
//!
//! It holds Table I beside the paper's, every Mann-Whitney test with U, the sample sizes
//! and p next to what the paper found, the paper's findings as pass/fail checks
//! ([`crate::findings`]), the Shapiro-Wilk tests, the policy parameters the
//! sessions ran with (from their logs), the caller's parameters (e.g. the simulator's),
//! the seed, the software version and the command, the figures, and any further sections
//! the caller adds (the fit, the community-graph variants).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::analysis::{Analysis, Metric, comparisons, format_p};
use crate::log::Policy;

/// The paper's Table I: mean and sd per policy, in [`Metric::ALL`] order.
pub const PAPER_TABLE: [(Policy, [(f64, f64); 3]); 5] = [
    (Policy::N, [(40.0, 26.0), (66.0, 42.0), (3.0, 0.5)]),
    (Policy::BH, [(8.0, 5.0), (14.0, 10.0), (1.9, 0.2)]),
    (Policy::BS, [(7.0, 5.0), (13.0, 8.0), (2.0, 0.2)]),
    (Policy::CH, [(19.0, 8.0), (32.0, 10.0), (2.0, 0.2)]),
    (Policy::CS, [(20.0, 8.0), (33.0, 14.0), (2.1, 0.4)]),
];

/// The paper's mean and sd of `metric` under `policy`.
#[must_use]
pub fn paper_value(policy: Policy, metric: Metric) -> (f64, f64) {
    let row = PAPER_TABLE
        .iter()
        .find(|(p, _)| *p == policy)
        .map_or([(f64::NAN, f64::NAN); 3], |(_, r)| *r);
    let i = Metric::ALL.iter().position(|m| *m == metric).unwrap_or(0);
    row[i]
}

/// What the paper reports for a comparison: `Some(true)` significant (p < 0.01),
/// `Some(false)` not significant, `None` not reported.
#[must_use]
pub fn paper_finding(metric: Metric, a: Policy, b: Policy) -> Option<bool> {
    use Policy::{BH, BS, CH, CS, N};
    let balancing = |p: Policy| matches!(p, BH | BS);
    let community = |p: Policy| matches!(p, CH | CS);
    match metric {
        Metric::SpeakingTimeError | Metric::WordCountError => {
            if a == N && balancing(b) {
                Some(true)
            } else if (a, b) == (BH, BS) {
                Some(false)
            } else {
                None
            }
        }
        Metric::Communities => {
            if a == N && community(b) {
                Some(true)
            } else if a != N && b != N {
                // "no significant difference among BH, BS, CH, and CS"
                Some(false)
            } else {
                None
            }
        }
    }
}

/// What the report says besides the analysis.
#[derive(Debug, Clone, Default)]
pub struct ReportContext {
    /// The report's title.
    pub title: String,
    /// Software and version, e.g. `cair 0.1.0 (git 1a2b3c4)`.
    pub software: String,
    /// The command that produced the sessions or the analysis.
    pub command: String,
    /// The experiment's seed, if any.
    pub seed: Option<u64>,
    /// Named parameters shown as JSON (the simulator's, the fit's).
    pub parameters: Vec<(String, serde_json::Value)>,
    /// Further sections: title and Markdown body.
    pub sections: Vec<(String, String)>,
}

impl Analysis {
    /// The report as Markdown; `figures` are linked relative to `dir` (where the report
    /// is written).
    #[must_use]
    pub fn report_markdown(&self, ctx: &ReportContext, figures: &[PathBuf], dir: &Path) -> String {
        let mut md = String::new();
        let _ = writeln!(md, "# {}\n", ctx.title);
        let _ = writeln!(md, "- Software: {}", ctx.software);
        if !ctx.command.is_empty() {
            let _ = writeln!(md, "- Command: `{}`", ctx.command);
        }
        match ctx.seed {
            Some(seed) => {
                let _ = writeln!(md, "- Seed: {seed}");
            }
            None => md.push_str("- Seed: none (recorded sessions)\n"),
        }
        let simulated = self.sessions.iter().filter(|s| s.simulated).count();
        let _ = writeln!(
            md,
            "- Sessions: {} ({} simulated), {} excluded",
            self.sessions.len(),
            simulated,
            self.excluded_sessions.len()
        );
        let _ = writeln!(md, "- Aggregation: {}\n", self.aggregation);

        md.push_str("## Table I, beside the paper's\n\n");
        let cols: Vec<Policy> = self.policies.keys().copied().collect();
        let _ = writeln!(
            md,
            "| | {} |",
            cols.iter()
                .map(|p| format!("{p} (ours) | {p} (paper)"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|---|".repeat(cols.len()));
        let _ = writeln!(
            md,
            "| Sessions | {} |",
            cols.iter()
                .map(|p| format!("{} | 15", self.policies[p].sessions))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        for metric in Metric::ALL {
            let d = metric.decimals();
            let cells: Vec<String> = cols
                .iter()
                .map(|&p| {
                    let (m, s) = paper_value(p, metric);
                    format!(
                        "{} | {m:.d$} ± {s:.d$}",
                        self.policies[&p].metric(metric).format(d)
                    )
                })
                .collect();
            let _ = writeln!(md, "| {} | {} |", metric.label(), cells.join(" | "));
        }

        md.push_str(
            "\n## Mann-Whitney U tests (two-sided, session means)\n\n\
             | comparison | metric | n | U | p | method | ours at 0.01 | paper |\n\
             |---|---|---|---|---|---|---|---|\n",
        );
        for (a, b) in comparisons() {
            for metric in Metric::ALL {
                let paper = match paper_finding(metric, a, b) {
                    Some(true) => "p < 0.01",
                    Some(false) => "not significant",
                    None => "not reported",
                };
                match self.test(metric, a, b) {
                    Some(t) => {
                        let _ = writeln!(
                            md,
                            "| {a} vs {b} | {} | {} + {} | {} | {} | {} | {} | {paper} |",
                            metric.key(),
                            t.n_a,
                            t.n_b,
                            t.u,
                            format_p(t.p),
                            t.method,
                            if t.p < 0.01 {
                                "significant"
                            } else {
                                "not significant"
                            }
                        );
                    }
                    None => {
                        let _ = writeln!(
                            md,
                            "| {a} vs {b} | {} | | | | skipped | | {paper} |",
                            metric.key()
                        );
                    }
                }
            }
        }

        md.push_str("\n## The paper's findings, checked\n\n");
        md.push_str(&crate::findings::findings_markdown(
            &crate::findings::check_findings(self),
        ));

        md.push_str("\n## Shapiro-Wilk tests of the session means\n\n| policy | metric | n | W | p |\n|---|---|---|---|---|\n");
        for s in &self.shapiro_wilk {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.3} | {} |",
                s.policy,
                s.metric.key(),
                s.n,
                s.w,
                format_p(s.p)
            );
        }
        if !self.skipped_tests.is_empty() {
            md.push_str("\nSkipped tests:\n\n");
            self.write_skipped_tests(&mut md);
        }

        md.push_str("\n## Parameters\n\n");
        let mut policy_params: Vec<(Vec<Policy>, &serde_json::Value)> = Vec::new();
        let mut unrecorded = 0usize;
        for log in &self.logs {
            match &log.start.policy_params {
                Some(v) => match policy_params.iter_mut().find(|(_, known)| *known == v) {
                    Some((policies, _)) => {
                        if !policies.contains(&log.start.policy) {
                            policies.push(log.start.policy);
                        }
                    }
                    None => policy_params.push((vec![log.start.policy], v)),
                },
                None => unrecorded += 1,
            }
        }
        for (policies, value) in &policy_params {
            let codes: Vec<&str> = policies.iter().map(|p| p.code()).collect();
            let _ = writeln!(
                md,
                "Policy parameters of the {} sessions (from their logs):\n\n```json\n{}\n```\n",
                codes.join(", "),
                serde_json::to_string_pretty(value).unwrap_or_default()
            );
        }
        if unrecorded > 0 {
            let _ = writeln!(
                md,
                "{unrecorded} session(s) did not record their policy parameters.\n"
            );
        }
        for (name, value) in &ctx.parameters {
            let _ = writeln!(
                md,
                "{name}:\n\n```json\n{}\n```\n",
                serde_json::to_string_pretty(value).unwrap_or_default()
            );
        }

        if !figures.is_empty() {
            md.push_str("## Figures\n\n");
            for f in figures
                .iter()
                .filter(|f| f.extension().is_some_and(|e| e == "png"))
            {
                let rel = f.strip_prefix(dir).unwrap_or(f);
                let name = f.file_stem().and_then(|s| s.to_str()).unwrap_or("figure");
                let _ = writeln!(md, "![{name}]({})\n", rel.display());
            }
        }
        for (title, body) in &ctx.sections {
            let _ = writeln!(md, "## {title}\n\n{body}\n");
        }
        md
    }

    /// Writes `report.md` into `dir`.
    ///
    /// # Errors
    /// [`crate::StudyError::Io`] when the file cannot be written.
    pub fn write_report(
        &self,
        dir: &Path,
        ctx: &ReportContext,
        figures: &[PathBuf],
    ) -> Result<PathBuf, crate::StudyError> {
        let path = dir.join("report.md");
        std::fs::write(&path, self.report_markdown(ctx, figures, dir)).map_err(|source| {
            crate::StudyError::Io {
                path: path.clone(),
                source,
            }
        })?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_findings() {
        use Policy::{BH, BS, CH, CS, N};
        assert_eq!(paper_finding(Metric::SpeakingTimeError, N, BH), Some(true));
        assert_eq!(paper_finding(Metric::WordCountError, BH, BS), Some(false));
        assert_eq!(paper_finding(Metric::Communities, N, CS), Some(true));
        assert_eq!(paper_finding(Metric::Communities, CH, CS), Some(false));
        assert_eq!(paper_finding(Metric::Communities, BH, CH), Some(false));
        assert_eq!(paper_finding(Metric::Communities, N, BH), None);
        assert_eq!(paper_value(CS, Metric::Communities), (2.1, 0.4));
        assert_eq!(paper_value(N, Metric::SpeakingTimeError), (40.0, 26.0));
    }
}
