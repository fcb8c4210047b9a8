//! Louvain on a handful of nodes, in fixed-size arrays.
//!
//! The Community policy runs Louvain every turn on the graph of the registered speakers
//! (four in the paper's experiments). This is the same algorithm as [`crate::louvain`],
//! step for step (same visiting order from the same seed, same candidate order, same
//! tie-breaking, same aggregation), so it gives the same partition; it only trades the
//! sparse rows and heap buffers for a dense matrix on the stack.
//!
//! Kept because it is at least 2× faster at the sizes the policy uses (issue 12's rule
//! for a second Louvain). `nice -n 10 cargo bench -p policies --bench policies --
//! louvain_speakers --warm-up-time 1 --measurement-time 2` prints the table (CPU per
//! graph, 16 simulated sessions per size, building the graph included; shared 2-core
//! machine, figures vary by ±20 % between runs):
//!
//! | speakers | paper graph: sparse / dense | whole-session graph: sparse / dense |
//! |---|---|---|
//! | 2 | 649 / 249 ns (2.6×) | 616 / 274 ns (2.2×) |
//! | 4 | 1228 / 517 ns (2.4×) | 1439 / 553 ns (2.6×) |
//! | 6 | 1325 / 583 ns (2.3×) | 2140 / 1002 ns (2.1×) |
//! | 8 | 1701 / 920 ns (1.8×) | 2527 / 1097 ns (2.3×) |
//!
//! Over 2-8 speakers and three runs the ratio was 1.8-3.3×, 2.2-2.6× at the paper's four.
//! From statistics to communities (`speaker_communities`, where the graph's weights are
//! also counted) it is 1.4-2.5×, and a whole Community decision with four speakers took
//! 1.0-1.2 µs CPU against 1.6-2.6 µs with the sparse path forced (a one-off measurement).

#![allow(
    clippy::needless_range_loop,
    reason = "dense-matrix loops index several arrays by the same node"
)]

#[cfg(test)]
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::louvain::{LEVEL_THRESHOLD, MIN_MOVE_GAIN};

/// The most nodes [`SmallGraph`] holds.
pub(crate) const MAX_SMALL: usize = 8;

/// A dense weighted undirected graph of at most [`MAX_SMALL`] nodes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SmallGraph {
    n: usize,
    /// Off-diagonal weights, symmetric; 0 is no edge.
    w: [[f64; MAX_SMALL]; MAX_SMALL],
    self_loops: [f64; MAX_SMALL],
}

/// A partition of a [`SmallGraph`], communities numbered in order of their lowest node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SmallPartition {
    pub(crate) n: usize,
    pub(crate) membership: [u8; MAX_SMALL],
    pub(crate) communities: usize,
    pub(crate) modularity: f64,
}

impl SmallGraph {
    /// An edgeless graph of `n ≤ MAX_SMALL` nodes.
    pub(crate) fn new(n: usize) -> Self {
        debug_assert!(n <= MAX_SMALL);
        Self {
            n: n.min(MAX_SMALL),
            w: [[0.0; MAX_SMALL]; MAX_SMALL],
            self_loops: [0.0; MAX_SMALL],
        }
    }

    /// Adds `weight` (finite, ≥ 0: the caller's duty) to the edge (u, v).
    pub(crate) fn add_edge(&mut self, u: usize, v: usize, weight: f64) {
        if u == v {
            self.self_loops[u] += weight;
        } else {
            self.w[u][v] += weight;
            self.w[v][u] += weight;
        }
    }

    /// Weighted degrees and the total weight m, summed in the same order as
    /// [`crate::Graph`] sums them.
    fn strengths(&self) -> ([f64; MAX_SMALL], f64) {
        let mut k = [0.0; MAX_SMALL];
        let mut row_total = 0.0;
        let mut loop_total = 0.0;
        for (i, ki) in k.iter_mut().enumerate().take(self.n) {
            let mut s = 0.0;
            for &w in &self.w[i][..self.n] {
                if w != 0.0 {
                    s += w;
                }
            }
            row_total += s;
            loop_total += self.self_loops[i];
            *ki = s + 2.0 * self.self_loops[i];
        }
        (k, row_total / 2.0 + loop_total)
    }

    fn modularity(&self, comm: &[u8; MAX_SMALL], k: usize, resolution: f64) -> f64 {
        let (strength, m) = self.strengths();
        let m2 = 2.0 * m;
        if m2 <= 0.0 {
            return 0.0;
        }
        let mut inside = [0.0; MAX_SMALL];
        let mut total = [0.0; MAX_SMALL];
        for i in 0..self.n {
            let c = comm[i] as usize;
            total[c] += strength[i];
            inside[c] += 2.0 * self.self_loops[i];
            for j in 0..self.n {
                let w = self.w[i][j];
                if w != 0.0 && comm[j] as usize == c {
                    inside[c] += w;
                }
            }
        }
        (0..k)
            .map(|c| inside[c] / m2 - resolution * (total[c] / m2) * (total[c] / m2))
            .sum()
    }

    fn one_level(&self, resolution: f64, rng: &mut ChaCha8Rng) -> Option<[u8; MAX_SMALL]> {
        let n = self.n;
        let (strength, m) = self.strengths();
        let m2 = 2.0 * m;
        let min_gain = MIN_MOVE_GAIN * m;
        let mut comm = [0u8; MAX_SMALL];
        let mut order = [0u32; MAX_SMALL];
        for i in 0..n {
            comm[i] = i as u8;
            order[i] = i as u32;
        }
        let mut total = strength;
        order[..n].shuffle(rng);
        let mut link = [0.0; MAX_SMALL];
        let mut touched = [0u8; MAX_SMALL];
        let mut moved = false;
        let mut stale = [true; MAX_SMALL];
        let mut stale_count = n;
        loop {
            let full = stale_count == n;
            let mut moves = 0;
            for &i in &order[..n] {
                let i = i as usize;
                if !stale[i] {
                    continue;
                }
                stale[i] = false;
                stale_count -= 1;
                let ki = strength[i];
                let own = comm[i];
                let mut touched_len = 0;
                for j in 0..n {
                    let w = self.w[i][j];
                    if w == 0.0 {
                        continue;
                    }
                    let c = comm[j];
                    if link[c as usize] == 0.0 {
                        touched[touched_len] = c;
                        touched_len += 1;
                    }
                    link[c as usize] += w;
                }
                total[own as usize] -= ki;
                let scale = resolution * ki / m2;
                let mut best = own;
                let mut best_gain = link[own as usize] - scale * total[own as usize];
                for &c in &touched[..touched_len] {
                    let gain = link[c as usize] - scale * total[c as usize];
                    if gain - best_gain > min_gain {
                        best = c;
                        best_gain = gain;
                    }
                }
                total[best as usize] += ki;
                if best != own {
                    comm[i] = best;
                    moves += 1;
                    for j in 0..n {
                        if self.w[i][j] != 0.0 {
                            stale_count += usize::from(!stale[j]);
                            stale[j] = true;
                        }
                    }
                }
                for &c in &touched[..touched_len] {
                    link[c as usize] = 0.0;
                }
            }
            if moves > 0 {
                moved = true;
            } else if full {
                break;
            } else {
                stale = [true; MAX_SMALL];
                stale_count = n;
            }
        }
        moved.then_some(comm)
    }

    fn aggregate(&self, comm: &[u8; MAX_SMALL], k: usize) -> Self {
        let mut out = Self::new(k);
        // Same summation order as the sparse aggregation: communities in order, their
        // members by increasing node, each member's neighbours by increasing node.
        for c in 0..k {
            let mut own_loops = 0.0;
            let mut inside = 0.0;
            let mut link = [0.0; MAX_SMALL];
            for i in (0..self.n).filter(|&i| comm[i] as usize == c) {
                own_loops += self.self_loops[i];
                for j in 0..self.n {
                    let w = self.w[i][j];
                    if w == 0.0 {
                        continue;
                    }
                    let d = comm[j] as usize;
                    if d == c {
                        inside += w;
                    } else {
                        link[d] += w;
                    }
                }
            }
            out.w[c][..k].copy_from_slice(&link[..k]);
            out.self_loops[c] = own_loops + inside / 2.0;
        }
        out
    }

    /// Louvain, exactly as [`crate::louvain`] runs it.
    #[cfg(test)]
    pub(crate) fn louvain(&self, resolution: f64, seed: u64) -> SmallPartition {
        self.louvain_with(resolution, &mut ChaCha8Rng::seed_from_u64(seed))
    }

    /// Louvain drawing from `rng`, as `crate::louvain::louvain_with`.
    pub(crate) fn louvain_with(&self, resolution: f64, rng: &mut ChaCha8Rng) -> SmallPartition {
        let n = self.n;
        let mut membership = [0u8; MAX_SMALL];
        for (i, c) in membership.iter_mut().enumerate().take(n) {
            *c = i as u8;
        }
        let mut result = SmallPartition {
            n,
            membership,
            communities: n,
            modularity: self.modularity(&membership, n, resolution),
        };
        if self.strengths().1 <= 0.0 {
            return result;
        }
        let mut current = *self;
        let mut previous = result.modularity;
        while let Some(mut comm) = current.one_level(resolution, rng) {
            let k = renumber(&mut comm, current.n);
            let q = current.modularity(&comm, k, resolution);
            if q <= previous {
                break;
            }
            for c in &mut result.membership[..n] {
                *c = comm[*c as usize];
            }
            result.communities = k;
            result.modularity = q;
            if q - previous <= LEVEL_THRESHOLD {
                break;
            }
            previous = q;
            current = current.aggregate(&comm, k);
        }
        result
    }
}

fn renumber(comm: &mut [u8; MAX_SMALL], n: usize) -> usize {
    let mut map = [u8::MAX; MAX_SMALL];
    let mut k = 0u8;
    for c in &mut comm[..n] {
        let slot = &mut map[*c as usize];
        if *slot == u8::MAX {
            *slot = k;
            k += 1;
        }
        *c = *slot;
    }
    k as usize
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::{Graph, louvain};

    /// Random graphs of up to MAX_SMALL nodes, each pair at most once.
    fn small_graphs() -> impl Strategy<Value = (usize, Vec<(usize, usize, f64)>)> {
        (1..=MAX_SMALL).prop_flat_map(|n| {
            let pairs: Vec<(usize, usize)> =
                (0..n).flat_map(|u| (u..n).map(move |v| (u, v))).collect();
            let len = pairs.len();
            (
                Just(n),
                Just(pairs),
                proptest::collection::vec(
                    prop_oneof![Just(0.0), 0.0..3.0f64, (1u8..4).prop_map(f64::from)],
                    len,
                ),
            )
                .prop_map(|(n, pairs, ws)| {
                    let edges = pairs
                        .into_iter()
                        .zip(ws)
                        .map(|((u, v), w)| (u, v, w))
                        .collect();
                    (n, edges)
                })
        })
    }

    proptest! {
        #[test]
        fn dense_louvain_is_the_sparse_one((n, edges) in small_graphs(), seed in any::<u64>(), resolution in 0.2..2.0f64) {
            let sparse = Graph::from_edges(n, edges.iter().copied()).unwrap();
            let mut dense = SmallGraph::new(n);
            for &(u, v, w) in &edges {
                dense.add_edge(u, v, w);
            }
            let want = louvain(&sparse, resolution, seed).unwrap();
            let got = dense.louvain(resolution, seed);
            let got_membership: Vec<usize> = got.membership[..n].iter().map(|&c| c as usize).collect();
            prop_assert_eq!(got_membership, want.membership);
            prop_assert_eq!(got.communities, want.communities);
            prop_assert!((got.modularity - want.modularity).abs() < 1e-12);
        }
    }
}
