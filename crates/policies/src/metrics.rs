//! The paper's per-turn evaluation metrics.

use dialogue_state::DialogueStatistics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::community::partition;
use crate::speakers::{Roster, Totals};
use crate::{PolicyConfig, PolicyError};

/// The evaluation metrics of one turn (paper, Experiments and Results).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurnMetrics {
    /// Highest minus lowest moving-window speaking time (s) among the registered speakers,
    /// one who has not spoken counting 0; 0 with fewer than two registered speakers.
    pub speaking_time_error: f64,
    /// Highest minus lowest moving-window word count among the registered speakers.
    pub word_count_error: u64,
    /// The Community policy's partition of the registered speakers (Louvain seeded with
    /// `config.metrics_seed`), each community in mapping order.
    pub communities: Vec<Vec<String>>,
    pub number_of_communities: usize,
}

/// Computes the metrics from the statistics of a turn (after its update).
pub fn turn_metrics(
    stats: &DialogueStatistics,
    config: &PolicyConfig,
) -> Result<TurnMetrics, PolicyError> {
    config.validate()?;
    let roster = Roster::new(stats)?;
    let totals = Totals::new(stats, &roster, config)?;
    let spread_time = totals
        .time
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, &t| {
            Some(acc.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))))
        })
        .map_or(0.0, |(lo, hi)| hi - lo);
    let spread_words = totals
        .words
        .iter()
        .fold(None, |acc: Option<(u64, u64)>, &w| {
            Some(acc.map_or((w, w), |(lo, hi)| (lo.min(w), hi.max(w))))
        })
        .map_or(0, |(lo, hi)| hi - lo);
    let mut rng = ChaCha8Rng::seed_from_u64(config.metrics_seed);
    let communities = partition(
        stats,
        &roster,
        &config.community_graph,
        config.resolution,
        &mut rng,
    )?
    .all(&roster);
    Ok(TurnMetrics {
        speaking_time_error: spread_time,
        word_count_error: spread_words,
        number_of_communities: communities.len(),
        communities,
    })
}
