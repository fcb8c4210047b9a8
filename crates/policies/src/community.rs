//! The speakers' graph of the Community policy and its Louvain partition.
//!
//! # How the graph is built (the one place this is written down)
//!
//! The paper: "we use the probability that one speaker talks after another [...] derived
//! from the matrix in the dialogue state, which tracks the frequency with which each
//! speaker follows another. This data is represented in a matrix and then converted into
//! an undirected graph, where nodes represent speakers and edge weights represent
//! probabilities." It does not say which turns, nor what happens to the diagonal. The
//! public 2023 client answers the first question: its `latest_turns` is documented as
//! "used to identify communities", and its `get_latest_turns_successive_turn_matrix`
//! ("called in community detector") counts every consecutive pair of `latest_turns`,
//! **diagonal included** (a speaker followed by themselves). [`CommunityGraph`] makes each
//! choice an option:
//!
//! 1. **Which transitions** ([`TransitionSource`]): `latest_turns` (the client's list of
//!    the speakers of the latest pieces, across turn boundaries; only its last
//!    [`CommunityGraph::turns`] entries are used), or the whole session's `same_turn` +
//!    `successive_turn` matrices.
//! 2. **Unknown speakers.** An entry of the generic speaker (or of anyone no longer
//!    registered) *breaks* the chain in `latest_turns`: we do not know who spoke there, so
//!    neither the transition into it nor the one out of it is attributed. With the session
//!    matrices, the generic speaker's row and column are left out.
//! 3. **The diagonal** ([`CommunityGraph::self_transitions`]): kept, a self-transition a→a
//!    (one speaker ending a piece and starting the next) counts in a's row like any other
//!    and becomes a self-loop; or dropped.
//! 4. **Weights** ([`EdgeWeights`]): with `probability`, P(b|a) = count(a→b) / Σ_c
//!    count(a→c) (the sum over the counted transitions: c = a included only when
//!    self-transitions are kept), 0 when a was never followed by anyone, and the
//!    undirected weight is w(a, b) = P(b|a) + P(a|b) for a ≠ b, and the self-loop of a is
//!    P(a|a) (so a's weighted degree is the row sum of P + Pᵀ, as for the symmetric
//!    matrix). With `count`, the same with counts in place of probabilities.
//! 5. **Speakers not yet heard.** Every registered speaker is a node, in mapping order;
//!    one who has no transition is a community of their own, so before anyone has spoken
//!    the number of communities is the number of registered speakers (the paper's "from
//!    four").
//!
//! The default, [`CommunityGraph::PAPER`], is the public client's construction: the latest
//! 20 transitions of `latest_turns`, diagonal kept, probabilities. It was chosen by
//! evidence (`docs/research-fidelity.md`; `cair experiment`'s report compares the
//! variants on the same sessions): with it, on the Neutral sessions of the fitted
//! simulator (unseen seeds 21-25), the number of communities starts at the number of
//! speakers (93-100 % of the sessions) and averages 2.72-2.91 (paper: 3.0 ± 0.5, "never
//! below three"), while the former variant
//! ([`CommunityGraph::LATEST_TURNS_WITHOUT_SELF_TRANSITIONS`]) merges a speaker who
//! mostly follows themselves into others and gives 1.93-2.13 on the same sessions.

use dialogue_state::DialogueStatistics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::louvain::louvain_with;
use crate::small::{MAX_SMALL, SmallGraph};
use crate::speakers::Roster;
use crate::{Graph, PolicyError};

/// Where the transitions of the speakers' graph come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransitionSource {
    /// Consecutive entries of `latest_turns` (pieces, across turn boundaries), the latest
    /// [`CommunityGraph::turns`] of them.
    LatestTurns,
    /// The whole session: `same_turn` (within a turn) plus `successive_turn` (last speaker
    /// of a turn to the first of the next).
    SessionMatrices,
}

/// What an edge weighs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeWeights {
    /// w(a, b) = P(b|a) + P(a|b), the row-normalised transition probabilities.
    Probability,
    /// w(a, b) = count(a→b) + count(b→a).
    Count,
}

/// How the Community policy's graph is built; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommunityGraph {
    pub source: TransitionSource,
    /// With [`TransitionSource::LatestTurns`]: how many of the latest entries are used
    /// (their consecutive pairs give up to `turns − 1` transitions). At least 2. The 2023
    /// client keeps 21 entries, so more than 21 means all of them.
    pub turns: usize,
    /// Whether a→a transitions count (the diagonal, as self-loops).
    pub self_transitions: bool,
    pub weights: EdgeWeights,
}

impl Default for CommunityGraph {
    fn default() -> Self {
        Self::PAPER
    }
}

impl CommunityGraph {
    /// The public client's construction (see the module documentation): the default.
    pub const PAPER: Self = Self {
        source: TransitionSource::LatestTurns,
        turns: 21,
        self_transitions: true,
        weights: EdgeWeights::Probability,
    };

    /// The variant used before the paper's was established: the same transitions with
    /// self-transitions dropped.
    pub const LATEST_TURNS_WITHOUT_SELF_TRANSITIONS: Self = Self {
        self_transitions: false,
        ..Self::PAPER
    };

    /// The whole session's matrices, diagonal kept.
    pub const SESSION_MATRICES: Self = Self {
        source: TransitionSource::SessionMatrices,
        ..Self::PAPER
    };

    /// The whole session's matrices, self-transitions dropped.
    pub const SESSION_MATRICES_WITHOUT_SELF_TRANSITIONS: Self = Self {
        source: TransitionSource::SessionMatrices,
        self_transitions: false,
        ..Self::PAPER
    };

    /// The named variants, for comparisons and command lines.
    pub const NAMED: [(&'static str, Self); 4] = [
        ("latest_turns", Self::PAPER),
        (
            "latest_turns_without_self_transitions",
            Self::LATEST_TURNS_WITHOUT_SELF_TRANSITIONS,
        ),
        ("session_matrices", Self::SESSION_MATRICES),
        (
            "session_matrices_without_self_transitions",
            Self::SESSION_MATRICES_WITHOUT_SELF_TRANSITIONS,
        ),
    ];

    /// The variant of this name (see [`CommunityGraph::NAMED`]).
    pub fn named(name: &str) -> Result<Self, PolicyError> {
        Self::NAMED
            .iter()
            .find(|(n, _)| *n == name.trim())
            .map(|(_, g)| *g)
            .ok_or_else(|| PolicyError::InvalidConfig {
                field: "community_graph",
                reason: format!(
                    "unknown variant {name:?}; expected one of {}",
                    Self::NAMED.map(|(n, _)| n).join(", ")
                ),
            })
    }

    /// A short description, e.g. `latest 21 entries of latest_turns, diagonal kept,
    /// probabilities`.
    pub fn describe(&self) -> String {
        let source = match self.source {
            TransitionSource::LatestTurns => {
                format!("latest {} entries of latest_turns", self.turns)
            }
            TransitionSource::SessionMatrices => {
                "same_turn + successive_turn (whole session)".to_owned()
            }
        };
        let diagonal = if self.self_transitions {
            "diagonal kept"
        } else {
            "self-transitions dropped"
        };
        let weights = match self.weights {
            EdgeWeights::Probability => "w = P(b|a) + P(a|b)",
            EdgeWeights::Count => "w = count(a→b) + count(b→a)",
        };
        format!("{source}, {diagonal}, {weights}")
    }

    pub fn validate(&self) -> Result<(), PolicyError> {
        if self.turns < 2 {
            return Err(PolicyError::InvalidConfig {
                field: "community_graph.turns",
                reason: format!("{} entries hold no transition; use at least 2", self.turns),
            });
        }
        Ok(())
    }
}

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

/// Calls `edge(a, b, w)` for every a ≤ b with w(a, b) > 0, by increasing (a, b) (a = b:
/// a self-loop).
fn for_each_edge(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    config: &CommunityGraph,
    edge: impl FnMut(usize, usize, f64),
) {
    let n = roster.len();
    if n == 0 {
        return;
    }
    if n <= MAX_SMALL {
        // The usual case, a handful of speakers: counts on the stack.
        let mut counts = [0u64; MAX_SMALL * MAX_SMALL];
        let mut out = [0u64; MAX_SMALL];
        weights(
            stats,
            roster,
            config,
            &mut counts[..n * n],
            &mut out[..n],
            edge,
        );
    } else {
        let mut counts = vec![0u64; n * n];
        let mut out = vec![0u64; n];
        weights(stats, roster, config, &mut counts, &mut out, edge);
    }
}

/// Counts the transitions into `counts` (n × n, row = from) and `out` (row sums), then
/// reports the weights.
fn weights(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    config: &CommunityGraph,
    counts: &mut [u64],
    out: &mut [u64],
    mut edge: impl FnMut(usize, usize, f64),
) {
    let n = roster.len();
    let mut count = |a: usize, b: usize, c: u64| {
        if c > 0 && (a != b || config.self_transitions) {
            counts[a * n + b] = counts[a * n + b].saturating_add(c);
            out[a] = out[a].saturating_add(c);
        }
    };
    match config.source {
        TransitionSource::LatestTurns => {
            let skip = stats.latest_turns.len().saturating_sub(config.turns);
            let mut previous: Option<usize> = None;
            for id in &stats.latest_turns[skip..] {
                let current = roster.index(id);
                if let (Some(a), Some(b)) = (previous, current) {
                    count(a, b, 1);
                }
                previous = current;
            }
        }
        TransitionSource::SessionMatrices => {
            // Roster index of each statistics index (None: generic or unregistered).
            let rows: Vec<Option<usize>> = stats
                .mapping_index_speaker
                .iter()
                .map(|id| roster.index(id))
                .collect();
            for (i, a) in rows.iter().enumerate() {
                let Some(a) = *a else { continue };
                for (j, b) in rows.iter().enumerate() {
                    let Some(b) = *b else { continue };
                    let cell = |m: &Vec<Vec<u64>>| m.get(i).and_then(|r| r.get(j)).copied();
                    let c = cell(&stats.same_turn)
                        .unwrap_or(0)
                        .saturating_add(cell(&stats.successive_turn).unwrap_or(0));
                    count(a, b, c);
                }
            }
        }
    }
    let p = |a: usize, b: usize| {
        let c = counts[a * n + b] as f64;
        match config.weights {
            EdgeWeights::Count => c,
            EdgeWeights::Probability if out[a] == 0 => 0.0,
            EdgeWeights::Probability => c / out[a] as f64,
        }
    };
    for a in 0..n {
        let w = p(a, a);
        if w > 0.0 {
            edge(a, a, w);
        }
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
pub fn community_graph(
    stats: &DialogueStatistics,
    config: &CommunityGraph,
) -> Result<(Vec<String>, Graph), PolicyError> {
    config.validate()?;
    let roster = Roster::new(stats)?;
    let mut edges = Vec::new();
    for_each_edge(stats, &roster, config, |a, b, w| edges.push((a, b, w)));
    let graph = Graph::from_edges(roster.len(), edges)?;
    let speakers = (0..roster.len()).map(|i| roster.id(i).to_owned()).collect();
    Ok((speakers, graph))
}

/// Louvain on the speakers' graph, drawing from `rng`: in fixed arrays for up to 8 speakers (the same
/// algorithm, see `small`), in sparse rows beyond.
pub(crate) fn partition(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    config: &CommunityGraph,
    resolution: f64,
    rng: &mut ChaCha8Rng,
) -> Result<SpeakerPartition, PolicyError> {
    if roster.len() <= MAX_SMALL {
        Ok(partition_dense(stats, roster, config, resolution, rng))
    } else {
        partition_sparse(stats, roster, config, resolution, rng)
    }
}

fn partition_dense(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    config: &CommunityGraph,
    resolution: f64,
    rng: &mut ChaCha8Rng,
) -> SpeakerPartition {
    let n = roster.len();
    let mut graph = SmallGraph::new(n);
    for_each_edge(stats, roster, config, |a, b, w| graph.add_edge(a, b, w));
    let p = graph.louvain_with(resolution, rng);
    SpeakerPartition {
        membership: p.membership[..n].iter().map(|&c| usize::from(c)).collect(),
        communities: p.communities,
    }
}

fn partition_sparse(
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
    config: &CommunityGraph,
    resolution: f64,
    rng: &mut ChaCha8Rng,
) -> Result<SpeakerPartition, PolicyError> {
    let mut edges = Vec::new();
    for_each_edge(stats, roster, config, |a, b, w| edges.push((a, b, w)));
    let graph = Graph::from_edges(roster.len(), edges)?;
    let r = louvain_with(&graph, resolution, rng)?;
    Ok(SpeakerPartition {
        membership: r.membership,
        communities: r.communities,
    })
}

/// [`speaker_communities`] with the sparse Louvain at every size, for the benchmark that
/// compares it with the fixed-array path.
#[doc(hidden)]
pub fn speaker_communities_sparse(
    stats: &DialogueStatistics,
    config: &CommunityGraph,
    resolution: f64,
    seed: u64,
) -> Result<Vec<Vec<String>>, PolicyError> {
    communities_by(partition_sparse, stats, config, resolution, seed)
}

type Partitioner = fn(
    &DialogueStatistics,
    &Roster<'_>,
    &CommunityGraph,
    f64,
    &mut ChaCha8Rng,
) -> Result<SpeakerPartition, PolicyError>;

/// The checks and the seeded run that both entry points share.
fn communities_by(
    partition: Partitioner,
    stats: &DialogueStatistics,
    config: &CommunityGraph,
    resolution: f64,
    seed: u64,
) -> Result<Vec<Vec<String>>, PolicyError> {
    crate::louvain::check_resolution(resolution)?;
    config.validate()?;
    let roster = Roster::new(stats)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok(partition(stats, &roster, config, resolution, &mut rng)?.all(&roster))
}

/// The fixed-array Louvain as [`partition`] runs it (graph built edge by edge, membership
/// collected), for the benchmark; `edges` as `for_each_edge` reports them, `n ≤ 8`.
#[doc(hidden)]
pub fn dense_louvain(
    n: usize,
    edges: &[(usize, usize, f64)],
    resolution: f64,
    seed: u64,
) -> (Vec<usize>, usize) {
    let mut graph = SmallGraph::new(n);
    for &(a, b, w) in edges {
        graph.add_edge(a, b, w);
    }
    let p = graph.louvain_with(resolution, &mut ChaCha8Rng::seed_from_u64(seed));
    (
        p.membership[..n].iter().map(|&c| usize::from(c)).collect(),
        p.communities,
    )
}

/// The communities of the registered speakers (Louvain on [`community_graph`]), each in
/// mapping order, communities in order of their first member.
pub fn speaker_communities(
    stats: &DialogueStatistics,
    config: &CommunityGraph,
    resolution: f64,
    seed: u64,
) -> Result<Vec<Vec<String>>, PolicyError> {
    communities_by(partition, stats, config, resolution, seed)
}
