//! A weighted undirected graph in compressed sparse row form.

use crate::PolicyError;

/// A weighted undirected graph, stored as compressed sparse rows: the neighbours of node
/// `i` are `targets[offsets[i]..offsets[i + 1]]`, sorted, each undirected edge appearing
/// in both rows. Self-loops are kept apart (Louvain's aggregated graphs are full of them).
///
/// Weights are finite and positive; an edge of weight 0 is no edge.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    offsets: Vec<usize>,
    targets: Vec<u32>,
    weights: Vec<f64>,
    self_loops: Vec<f64>,
    /// Weighted degree: the row's weights plus twice the self-loop (networkx's convention).
    strengths: Vec<f64>,
    /// m: every undirected edge once, self-loops once.
    total_weight: f64,
}

impl Graph {
    /// Builds a graph of `nodes` nodes from undirected `(u, v, weight)` edges. Repeated
    /// edges (in either direction) add up; weight-0 edges are dropped.
    pub fn from_edges<I>(nodes: usize, edges: I) -> Result<Self, PolicyError>
    where
        I: IntoIterator<Item = (usize, usize, f64)>,
    {
        if u32::try_from(nodes).is_err() {
            return Err(PolicyError::TooManyNodes(nodes));
        }
        let mut self_loops = vec![0.0; nodes];
        let mut pairs: Vec<(u32, u32, f64)> = Vec::new();
        for (u, v, weight) in edges {
            if u >= nodes || v >= nodes {
                return Err(PolicyError::NodeOutOfRange { u, v, nodes });
            }
            if !weight.is_finite() || weight < 0.0 {
                return Err(PolicyError::InvalidWeight { u, v, weight });
            }
            if weight == 0.0 {
                continue;
            }
            if u == v {
                self_loops[u] += weight;
            } else {
                // Both fit in u32: checked against `nodes` above.
                pairs.push((u as u32, v as u32, weight));
            }
        }

        // Counting sort of both directions into rows.
        let mut counts = vec![0usize; nodes + 1];
        for &(u, v, _) in &pairs {
            counts[u as usize + 1] += 1;
            counts[v as usize + 1] += 1;
        }
        for i in 0..nodes {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut row_entries = vec![(0u32, 0.0f64); pairs.len() * 2];
        for &(u, v, w) in &pairs {
            row_entries[fill[u as usize]] = (v, w);
            fill[u as usize] += 1;
            row_entries[fill[v as usize]] = (u, w);
            fill[v as usize] += 1;
        }
        drop(pairs);

        // Sort each row by target and merge repeated edges.
        let mut offsets = Vec::with_capacity(nodes + 1);
        let mut targets = Vec::with_capacity(row_entries.len());
        let mut weights = Vec::with_capacity(row_entries.len());
        offsets.push(0);
        for i in 0..nodes {
            let row = &mut row_entries[counts[i]..counts[i + 1]];
            row.sort_unstable_by_key(|&(t, _)| t);
            for &(t, w) in row.iter() {
                if targets.len() > offsets[i] && targets.last() == Some(&t) {
                    if let Some(last) = weights.last_mut() {
                        *last += w;
                    }
                } else {
                    targets.push(t);
                    weights.push(w);
                }
            }
            offsets.push(targets.len());
        }
        Ok(Self::from_parts(offsets, targets, weights, self_loops))
    }

    /// Assembles a graph from rows already sorted and merged (Louvain's aggregation).
    pub(crate) fn from_parts(
        offsets: Vec<usize>,
        targets: Vec<u32>,
        weights: Vec<f64>,
        self_loops: Vec<f64>,
    ) -> Self {
        let nodes = self_loops.len();
        let mut strengths = Vec::with_capacity(nodes);
        let mut row_total = 0.0;
        let mut loop_total = 0.0;
        for i in 0..nodes {
            let mut k = 0.0;
            for &w in &weights[offsets[i]..offsets[i + 1]] {
                k += w;
            }
            row_total += k;
            loop_total += self_loops[i];
            strengths.push(k + 2.0 * self_loops[i]);
        }
        Self {
            offsets,
            targets,
            weights,
            self_loops,
            strengths,
            total_weight: row_total / 2.0 + loop_total,
        }
    }

    /// The number of nodes.
    pub fn nodes(&self) -> usize {
        self.self_loops.len()
    }

    /// The number of distinct undirected edges between two different nodes.
    pub fn edges(&self) -> usize {
        self.targets.len() / 2
    }

    /// The neighbours of `node` (itself excluded) with the edge weights, by increasing id.
    pub fn neighbors(&self, node: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (targets, weights) = self.row(node);
        targets
            .iter()
            .map(|&t| t as usize)
            .zip(weights.iter().copied())
    }

    /// The weight of `node`'s self-loop (0 when none).
    pub fn self_loop(&self, node: usize) -> f64 {
        self.self_loops[node]
    }

    /// The weighted degree of `node`, a self-loop counting twice.
    pub fn strength(&self, node: usize) -> f64 {
        self.strengths[node]
    }

    /// The total edge weight m (each edge once, self-loops included).
    pub fn total_weight(&self) -> f64 {
        self.total_weight
    }

    pub(crate) fn row(&self, node: usize) -> (&[u32], &[f64]) {
        let range = self.offsets[node]..self.offsets[node + 1];
        (&self.targets[range.clone()], &self.weights[range])
    }

    pub(crate) fn strengths(&self) -> &[f64] {
        &self.strengths
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_repeated_edges_and_keeps_self_loops_apart() {
        let g = Graph::from_edges(3, [(0, 1, 1.0), (1, 0, 2.0), (2, 2, 0.5), (1, 2, 0.0)]).unwrap();
        assert_eq!(g.edges(), 1);
        assert_eq!(g.neighbors(0).collect::<Vec<_>>(), vec![(1, 3.0)]);
        assert_eq!(g.neighbors(2).count(), 0);
        assert_eq!(g.self_loop(2), 0.5);
        assert_eq!(g.strength(2), 1.0);
        assert_eq!(g.total_weight(), 3.5);
    }

    #[test]
    fn rejects_bad_edges() {
        assert_eq!(
            Graph::from_edges(2, [(0, 2, 1.0)]),
            Err(PolicyError::NodeOutOfRange {
                u: 0,
                v: 2,
                nodes: 2
            })
        );
        assert!(matches!(
            Graph::from_edges(2, [(0, 1, f64::NAN)]),
            Err(PolicyError::InvalidWeight { .. })
        ));
        assert!(matches!(
            Graph::from_edges(2, [(0, 1, -1.0)]),
            Err(PolicyError::InvalidWeight { .. })
        ));
    }
}
