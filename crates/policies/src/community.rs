//! The speakers' graph of the Community policy and its Louvain partition.
//!
//! From `latest_turns` (the speakers of the latest pieces, oldest first), every two
//! consecutive entries a, b that are both registered speakers and differ count one
//! transition a→b. An entry of the generic speaker (or of anyone no longer registered)
//! *breaks* the chain: we do not know who spoke there, so neither the transition into it
//! nor the one out of it is attributed. Self-transitions (a→a, one speaker ending a turn
//! and starting the next) are ignored. Then
//!
//! - P(b|a) = count(a→b) / Σ_{c≠a} count(a→c), 0 when a was never followed by anyone;
//! - the undirected weight is w(a, b) = P(b|a) + P(a|b), an edge only when positive.
//!
//! The nodes are all registered speakers, in mapping order; one who never appears in a
//! transition is a community of its own.

use dialogue_state::DialogueStatistics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::louvain::louvain_with;
use crate::small::{MAX_SMALL, SmallGraph};
use crate::speakers::Roster;
use crate::{Graph, PolicyError};

/// A partition of the registered speakers.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SpeakerPartition {
    /// Community of each roster index, numbered in order of their first member.
    pub(crate) membership: Vec<usize>,
    pub(crate) communities: usize,
}

impl SpeakerPartition {
    pub(crate) fn members(&self, community: usize, roster: &Roster<'_>) -> Vec<String> {
        self.membership
            .iter()
            .enumerate()
            .filter(|&(_, &c)| c == community)
            .map(|(i, _)| roster.id(i).to_owned())
            .collect()
    }

    pub(crate) fn all(&self, roster: &Roster<'_>) -> Vec<Vec<String>> {
        (0..self.communities)
            .map(|c| self.members(c, roster))
            .collect()
    }
}

/// Calls `edge(a, b, w)` for every a < b with w(a, b) > 0, by increasing (a, b).
fn for_each_edge(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    edge: impl FnMut(usize, usize, f64),
) {
    let n = roster.len();
    if n < 2 {
        return;
    }
    if n <= MAX_SMALL {
        // The usual case, a handful of speakers: counts on the stack.
        let mut counts = [0u32; MAX_SMALL * MAX_SMALL];
        let mut out = [0u32; MAX_SMALL];
        weights(stats, roster, &mut counts[..n * n], &mut out[..n], edge);
    } else {
        let mut counts = vec![0u32; n * n];
        let mut out = vec![0u32; n];
        weights(stats, roster, &mut counts, &mut out, edge);
    }
}

/// Counts the transitions into `counts` (n × n, row = from) and `out`, then reports the
/// weights.
fn weights(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    counts: &mut [u32],
    out: &mut [u32],
    mut edge: impl FnMut(usize, usize, f64),
) {
    let n = roster.len();
    let mut previous: Option<usize> = None;
    for id in &stats.latest_turns {
        let current = roster.index(id);
        if let (Some(a), Some(b)) = (previous, current)
            && a != b
        {
            counts[a * n + b] += 1;
            out[a] += 1;
        }
        previous = current;
    }
    let p = |a: usize, b: usize| {
        if out[a] == 0 {
            0.0
        } else {
            f64::from(counts[a * n + b]) / f64::from(out[a])
        }
    };
    for a in 0..n {
        for b in a + 1..n {
            let w = p(a, b) + p(b, a);
            if w > 0.0 {
                edge(a, b, w);
            }
        }
    }
}

/// The Community policy's graph: the registered speakers (mapping order) and the graph on
/// them (node i = `speakers[i]`).
pub fn community_graph(stats: &DialogueStatistics) -> Result<(Vec<String>, Graph), PolicyError> {
    let roster = Roster::new(stats)?;
    let mut edges = Vec::new();
    for_each_edge(stats, &roster, |a, b, w| edges.push((a, b, w)));
    let graph = Graph::from_edges(roster.len(), edges)?;
    let speakers = (0..roster.len()).map(|i| roster.id(i).to_owned()).collect();
    Ok((speakers, graph))
}

/// Louvain on the speakers' graph, drawing from `rng`: in fixed arrays for up to 8 speakers (the same
/// algorithm, see `small`), in sparse rows beyond.
pub(crate) fn partition(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    resolution: f64,
    rng: &mut ChaCha8Rng,
) -> Result<SpeakerPartition, PolicyError> {
    let n = roster.len();
    if n <= MAX_SMALL {
        let mut graph = SmallGraph::new(n);
        for_each_edge(stats, roster, |a, b, w| graph.add_edge(a, b, w));
        let p = graph.louvain_with(resolution, rng);
        Ok(SpeakerPartition {
            membership: p.membership[..n].iter().map(|&c| usize::from(c)).collect(),
            communities: p.communities,
        })
    } else {
        let mut edges = Vec::new();
        for_each_edge(stats, roster, |a, b, w| edges.push((a, b, w)));
        let graph = Graph::from_edges(n, edges)?;
        let r = louvain_with(&graph, resolution, rng)?;
        Ok(SpeakerPartition {
            membership: r.membership,
            communities: r.communities,
        })
    }
}

/// The communities of the registered speakers (Louvain on [`community_graph`]), each in
/// mapping order, communities in order of their first member.
pub fn speaker_communities(
    stats: &DialogueStatistics,
    resolution: f64,
    seed: u64,
) -> Result<Vec<Vec<String>>, PolicyError> {
    crate::louvain::check_resolution(resolution)?;
    let roster = Roster::new(stats)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok(partition(stats, &roster, resolution, &mut rng)?.all(&roster))
}
