//! The community-graph variants compared on the same sessions: every session log is
//! replayed (its pieces, in order, through the client's statistics update) and its
//! communities recomputed under each [`policies::CommunityGraph::NAMED`] variant.
//!
//! Only the Neutral sessions are a fair comparison: the robot's behaviour under N does not
//! depend on the communities, so the same conversations are seen through each graph. Under
//! the Community policies the conversation itself was shaped by the variant the session
//! ran with; their replayed values are shown for reference only.

use std::collections::BTreeMap;
use std::fmt::Write;

use dialogue_state::{DialogueStatistics, Piece, StatisticsConfig, Turn};
use policies::{CommunityGraph, speaker_communities};
use serde::Serialize;
use study::{Policy, SessionLog};

/// One variant's communities over one policy's sessions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantSummary {
    pub variant: String,
    pub description: String,
    pub policy: Policy,
    pub sessions: usize,
    /// Mean and sample sd over sessions of the session's mean number of communities.
    pub mean: f64,
    pub sd: f64,
    /// Mean number of communities at the first turn.
    pub first_turn_mean: f64,
    /// Share of sessions whose first turn has as many communities as registered speakers.
    pub first_turn_all_apart: f64,
    /// Share of turns with at least three communities.
    pub turns_at_least_three: f64,
}

/// The number of communities at each turn of `log` under `graph` (Louvain seed 0).
pub fn replay(log: &SessionLog, graph: &CommunityGraph) -> anyhow::Result<Vec<usize>> {
    let ids: Vec<&str> = log
        .start
        .speakers
        .iter()
        .map(|s| s.profile_id.as_str())
        .collect();
    let mut stats = DialogueStatistics::new(&ids)?;
    let config = StatisticsConfig::default();
    let mut previous: Option<String> = None;
    let mut counts = Vec::with_capacity(log.turns.len());
    for record in &log.turns {
        let mut pieces = Vec::with_capacity(record.pieces.len());
        for p in &record.pieces {
            if stats.speaker_index(&p.profile_id).is_none() {
                stats.add_speaker(&p.profile_id)?;
            }
            let words = vec!["w"; p.number_of_words as usize].join(" ");
            pieces.push(Piece::from_seconds(&p.profile_id, words, p.speaking_time)?);
        }
        if pieces.is_empty() {
            continue;
        }
        let turn = Turn { pieces };
        stats.update(&turn, previous.as_deref(), &config)?;
        previous = turn.last_speaker().map(str::to_owned);
        counts.push(speaker_communities(&stats, graph, 1.0, 0)?.len());
    }
    Ok(counts)
}

/// Every named variant on every policy's sessions.
pub fn compare(logs: &[SessionLog]) -> anyhow::Result<Vec<VariantSummary>> {
    let mut out = Vec::new();
    for (name, graph) in CommunityGraph::NAMED {
        // Per session: mean, first turn, first turn == speakers, turns with ≥ 3, turns.
        type Row = (f64, usize, bool, usize, usize);
        let mut per_policy: BTreeMap<Policy, Vec<Row>> = BTreeMap::new();
        for log in logs {
            let counts = replay(log, &graph)?;
            if counts.is_empty() {
                continue;
            }
            let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
            let apart = counts[0] == log.start.speakers.len();
            let three = counts.iter().filter(|&&c| c >= 3).count();
            per_policy.entry(log.start.policy).or_default().push((
                mean,
                counts[0],
                apart,
                three,
                counts.len(),
            ));
        }
        for (policy, rows) in per_policy {
            let n = rows.len() as f64;
            let mean = rows.iter().map(|r| r.0).sum::<f64>() / n;
            let sd = if rows.len() > 1 {
                (rows.iter().map(|r| (r.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            let turns: usize = rows.iter().map(|r| r.4).sum();
            out.push(VariantSummary {
                variant: name.to_owned(),
                description: graph.describe(),
                policy,
                sessions: rows.len(),
                mean,
                sd,
                first_turn_mean: rows.iter().map(|r| r.1 as f64).sum::<f64>() / n,
                first_turn_all_apart: rows.iter().filter(|r| r.2).count() as f64 / n,
                turns_at_least_three: rows.iter().map(|r| r.3).sum::<usize>() as f64
                    / turns.max(1) as f64,
            });
        }
    }
    Ok(out)
}

/// The comparison as a Markdown section.
pub fn markdown(rows: &[VariantSummary]) -> String {
    let mut md = String::new();
    md.push_str(
        "Each session replayed through the client's statistics update, its communities \
         recomputed under each variant (Louvain seed 0). Only N is a fair comparison (the \
         robot's behaviour under N does not depend on the communities); the paper has N \
         3.0 ± 0.5, \"never below three\", starting at the number of speakers.\n\n",
    );
    md.push_str(
        "| variant | construction | policy | sessions | communities | at the first turn | first turn = speakers | turns with ≥ 3 |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} ± {:.2} | {:.2} | {:.0} % | {:.0} % |",
            r.variant,
            r.description,
            r.policy,
            r.sessions,
            r.mean,
            r.sd,
            r.first_turn_mean,
            100.0 * r.first_turn_all_apart,
            100.0 * r.turns_at_least_three
        );
    }
    md
}
