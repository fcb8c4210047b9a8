//! Louvain community detection (Blondel et al. 2008) and modularity, on [`Graph`].
//!
//! Each level runs the local moving phase (every node, in an order shuffled once per level
//! by a seeded ChaCha8 generator, moves to the neighbouring community of best modularity
//! gain, sweep after sweep until a sweep moves nobody), then the communities become the
//! nodes of the next level's graph (internal weight as a self-loop). Levels repeat until one
//! moves nobody or gains no more than [`LEVEL_THRESHOLD`], as networkx's
//! `louvain_communities` does.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::{Graph, PolicyError};

/// A level that gains no more modularity than this ends the run (networkx's default).
pub const LEVEL_THRESHOLD: f64 = 1e-7;

/// A node moves only when the move gains more modularity than this: rounding noise must
/// not make nodes hop back and forth between equally good communities.
pub(crate) const MIN_MOVE_GAIN: f64 = 1e-12;

/// What one level of Louvain reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Modularity of the partition after this level, on the original graph.
    pub modularity: f64,
    /// Number of communities after this level.
    pub communities: usize,
    /// The community of each original node after this level (numbered as in
    /// [`LouvainResult::membership`]).
    pub membership: Vec<usize>,
}

/// A Louvain partition.
#[derive(Debug, Clone, PartialEq)]
pub struct LouvainResult {
    /// The community of each node, numbered `0..communities` in order of each community's
    /// lowest node.
    pub membership: Vec<usize>,
    /// Number of communities.
    pub communities: usize,
    /// Modularity of `membership`.
    pub modularity: f64,
    /// Modularity of the starting partition (every node alone).
    pub initial_modularity: f64,
    /// One entry per level kept (as networkx's `louvain_partitions`); modularity strictly
    /// increases along it, from `initial_modularity` on.
    pub levels: Vec<Level>,
}

impl LouvainResult {
    /// The communities as lists of nodes, each sorted, in community order.
    pub fn communities(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.communities];
        for (node, &c) in self.membership.iter().enumerate() {
            out[c].push(node);
        }
        out
    }
}

pub(crate) fn check_resolution(resolution: f64) -> Result<(), PolicyError> {
    if resolution.is_finite() && resolution >= 0.0 {
        Ok(())
    } else {
        Err(PolicyError::InvalidConfig {
            field: "resolution",
            reason: format!("{resolution} is not a finite number ≥ 0"),
        })
    }
}

/// Runs Louvain on `graph` at the given `resolution` (1 is the classic modularity; higher
/// values give smaller communities). The same `seed` always gives the same partition.
pub fn louvain(graph: &Graph, resolution: f64, seed: u64) -> Result<LouvainResult, PolicyError> {
    louvain_with(graph, resolution, &mut ChaCha8Rng::seed_from_u64(seed))
}

/// [`louvain`] drawing from `rng` (untouched when the graph has no edge).
pub(crate) fn louvain_with(
    graph: &Graph,
    resolution: f64,
    rng: &mut ChaCha8Rng,
) -> Result<LouvainResult, PolicyError> {
    check_resolution(resolution)?;
    let n = graph.nodes();
    let identity: Vec<u32> = (0..n as u32).collect();
    let initial_modularity = level_modularity(graph, &identity, n, resolution);
    let mut membership = identity;
    let mut levels = Vec::new();
    if graph.total_weight() > 0.0 {
        let mut previous = initial_modularity;
        let mut aggregated: Option<Graph> = None;
        loop {
            let current = aggregated.as_ref().unwrap_or(graph);
            let Some(mut comm) = one_level(current, resolution, rng) else {
                break;
            };
            let k = renumber(&mut comm);
            let q = level_modularity(current, &comm, k, resolution);
            if q <= previous {
                break;
            }
            for c in &mut membership {
                *c = comm[*c as usize];
            }
            levels.push(Level {
                modularity: q,
                communities: k,
                membership: membership.iter().map(|&c| c as usize).collect(),
            });
            if q - previous <= LEVEL_THRESHOLD {
                break;
            }
            previous = q;
            let next = aggregate(current, &comm, k);
            aggregated = Some(next);
        }
    }
    let communities = levels.last().map_or(n, |l| l.communities);
    let modularity = levels.last().map_or(initial_modularity, |l| l.modularity);
    Ok(LouvainResult {
        membership: match levels.last() {
            Some(level) => level.membership.clone(),
            None => membership.into_iter().map(|c| c as usize).collect(),
        },
        communities,
        modularity,
        initial_modularity,
        levels,
    })
}

/// Newman's modularity of a partition, with resolution γ:
/// Q = Σ_c [ L_c / m − γ (d_c / 2m)² ], L_c the weight inside community c (self-loops
/// included), d_c its total weighted degree, m the graph's total weight (networkx's
/// `modularity`). `membership[i]` is node i's community, any label below the number of
/// nodes. A graph without edges has modularity 0.
pub fn modularity(
    graph: &Graph,
    membership: &[usize],
    resolution: f64,
) -> Result<f64, PolicyError> {
    check_resolution(resolution)?;
    let n = graph.nodes();
    if membership.len() != n {
        return Err(PolicyError::PartitionSize {
            expected: n,
            found: membership.len(),
        });
    }
    let mut labels = Vec::with_capacity(n);
    for (node, &label) in membership.iter().enumerate() {
        if label >= n {
            return Err(PolicyError::PartitionLabel {
                node,
                label,
                nodes: n,
            });
        }
        // Below n, which fits in u32 (checked when the graph was built).
        labels.push(label as u32);
    }
    Ok(level_modularity(graph, &labels, n, resolution))
}

/// Modularity of `comm` (labels below `k`) on a level graph.
fn level_modularity(graph: &Graph, comm: &[u32], k: usize, resolution: f64) -> f64 {
    let m2 = 2.0 * graph.total_weight();
    if m2 <= 0.0 {
        return 0.0;
    }
    let mut inside = vec![0.0; k];
    let mut total = vec![0.0; k];
    for (i, &c) in comm.iter().enumerate() {
        let c = c as usize;
        total[c] += graph.strength(i);
        inside[c] += 2.0 * graph.self_loop(i);
        let (targets, weights) = graph.row(i);
        for (&t, &w) in targets.iter().zip(weights) {
            if comm[t as usize] as usize == c {
                inside[c] += w;
            }
        }
    }
    inside
        .iter()
        .zip(&total)
        .map(|(&l, &d)| l / m2 - resolution * (d / m2) * (d / m2))
        .sum()
}

/// The local moving phase on one level; `None` when no node moved.
fn one_level(graph: &Graph, resolution: f64, rng: &mut ChaCha8Rng) -> Option<Vec<u32>> {
    let n = graph.nodes();
    let m = graph.total_weight();
    let m2 = 2.0 * m;
    let min_gain = MIN_MOVE_GAIN * m;
    let strengths = graph.strengths();
    let mut comm: Vec<u32> = (0..n as u32).collect();
    // Per community: [weight from the current node to it, its total degree]. Side by side
    // because both are read for every neighbouring community (one cache miss, not two).
    let mut slot: Vec<[f64; 2]> = strengths.iter().map(|&k| [0.0, k]).collect();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.shuffle(rng);
    // The communities the current node touches.
    let mut touched: Vec<u32> = Vec::new();
    let mut moved = false;
    // A node is re-examined only once a neighbour has moved since its last visit, so the
    // sweeps after the first few touch a small part of the graph. A community's total also
    // changes when non-neighbours join or leave it, so a sweep that moves nobody is followed
    // by a full one: the level ends, as networkx's, only when a full sweep moves nobody.
    let mut stale = vec![true; n];
    let mut stale_count = n;
    loop {
        let full = stale_count == n;
        let mut moves = 0usize;
        for &i in &order {
            let i = i as usize;
            if !stale[i] {
                continue;
            }
            stale[i] = false;
            stale_count -= 1;
            let ki = strengths[i];
            let own = comm[i];
            let (targets, weights) = graph.row(i);
            for (&t, &w) in targets.iter().zip(weights) {
                let c = comm[t as usize];
                if slot[c as usize][0] == 0.0 {
                    touched.push(c);
                }
                slot[c as usize][0] += w;
            }
            slot[own as usize][1] -= ki;
            // gain(c) · m = link(c) − γ·tot(c)·k_i / 2m: the modularity of joining c,
            // up to terms that do not depend on c.
            let scale = resolution * ki / m2;
            let mut best = own;
            let [own_link, own_total] = slot[own as usize];
            let mut best_gain = own_link - scale * own_total;
            for &c in &touched {
                let [l, t] = slot[c as usize];
                let gain = l - scale * t;
                if gain - best_gain > min_gain {
                    best = c;
                    best_gain = gain;
                }
            }
            slot[best as usize][1] += ki;
            if best != own {
                comm[i] = best;
                moves += 1;
                for &t in targets {
                    let t = t as usize;
                    stale_count += usize::from(!stale[t]);
                    stale[t] = true;
                }
            }
            for &c in &touched {
                slot[c as usize][0] = 0.0;
            }
            touched.clear();
        }
        if moves > 0 {
            moved = true;
        } else if full {
            break;
        } else {
            stale.fill(true);
            stale_count = n;
        }
    }
    moved.then_some(comm)
}

/// Relabels communities `0..k` in order of their lowest node; returns k.
fn renumber(comm: &mut [u32]) -> usize {
    let mut map = vec![u32::MAX; comm.len()];
    let mut k = 0u32;
    for c in comm.iter_mut() {
        let slot = &mut map[*c as usize];
        if *slot == u32::MAX {
            *slot = k;
            k += 1;
        }
        *c = *slot;
    }
    k as usize
}

/// The graph whose nodes are the communities of `comm` (labels `0..k`).
fn aggregate(graph: &Graph, comm: &[u32], k: usize) -> Graph {
    let n = graph.nodes();
    // Members of each community, by counting sort (so in increasing node order).
    let mut start = vec![0usize; k + 1];
    for &c in comm {
        start[c as usize + 1] += 1;
    }
    for c in 0..k {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (i, &c) in comm.iter().enumerate() {
        members[fill[c as usize]] = i as u32;
        fill[c as usize] += 1;
    }

    let mut offsets = Vec::with_capacity(k + 1);
    let mut targets = Vec::new();
    let mut weights = Vec::new();
    let mut self_loops = Vec::with_capacity(k);
    let mut link = vec![0.0; k];
    let mut touched: Vec<u32> = Vec::new();
    offsets.push(0);
    for c in 0..k {
        let mut own_loops = 0.0;
        let mut inside = 0.0;
        for &i in &members[start[c]..start[c + 1]] {
            own_loops += graph.self_loop(i as usize);
            let (ts, ws) = graph.row(i as usize);
            for (&t, &w) in ts.iter().zip(ws) {
                let d = comm[t as usize];
                if d as usize == c {
                    inside += w;
                } else {
                    if link[d as usize] == 0.0 {
                        touched.push(d);
                    }
                    link[d as usize] += w;
                }
            }
        }
        touched.sort_unstable();
        for &d in &touched {
            targets.push(d);
            weights.push(link[d as usize]);
            link[d as usize] = 0.0;
        }
        touched.clear();
        // Each internal edge was seen from both ends.
        self_loops.push(own_loops + inside / 2.0);
        offsets.push(targets.len());
    }
    Graph::from_parts(offsets, targets, weights, self_loops)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_triangles() -> Graph {
        Graph::from_edges(
            6,
            [
                (0, 1, 1.0),
                (1, 2, 1.0),
                (0, 2, 1.0),
                (3, 4, 1.0),
                (4, 5, 1.0),
                (3, 5, 1.0),
                (2, 3, 0.1),
            ],
        )
        .unwrap()
    }

    #[test]
    fn finds_two_triangles() {
        let g = two_triangles();
        for seed in 0..10 {
            let r = louvain(&g, 1.0, seed).unwrap();
            assert_eq!(r.membership, vec![0, 0, 0, 1, 1, 1], "seed {seed}");
            let q = modularity(&g, &r.membership, 1.0).unwrap();
            assert!((q - r.modularity).abs() < 1e-12);
        }
    }

    #[test]
    fn modularity_matches_hand_computation() {
        // Two triangles joined by an edge of 0.1: m = 6.1; each side has L = 3, d = 6.1.
        let g = two_triangles();
        let expected = 2.0 * (3.0 / 6.1 - (6.1_f64 / 12.2).powi(2));
        let q = modularity(&g, &[0, 0, 0, 1, 1, 1], 1.0).unwrap();
        assert!((q - expected).abs() < 1e-12, "{q} vs {expected}");
        // Everything in one community: Q = 1 − γ.
        let q = modularity(&g, &[0; 6], 0.5).unwrap();
        assert!((q - 0.5).abs() < 1e-12);
    }

    #[test]
    fn graph_without_edges_stays_singletons() {
        let g = Graph::from_edges(3, []).unwrap();
        let r = louvain(&g, 1.0, 1).unwrap();
        assert_eq!(r.membership, vec![0, 1, 2]);
        assert_eq!(r.modularity, 0.0);
        assert!(r.levels.is_empty());
    }

    #[test]
    fn zero_resolution_merges_everything() {
        let g = two_triangles();
        let r = louvain(&g, 0.0, 3).unwrap();
        assert_eq!(r.communities, 1, "γ = 0 rewards one big community");
    }

    #[test]
    fn rejects_bad_input() {
        let g = two_triangles();
        assert!(louvain(&g, f64::NAN, 0).is_err());
        assert!(louvain(&g, -1.0, 0).is_err());
        assert_eq!(
            modularity(&g, &[0, 0], 1.0),
            Err(PolicyError::PartitionSize {
                expected: 6,
                found: 2
            })
        );
        assert_eq!(
            modularity(&g, &[0, 0, 0, 0, 0, 6], 1.0),
            Err(PolicyError::PartitionLabel {
                node: 5,
                label: 6,
                nodes: 6
            })
        );
    }
}
