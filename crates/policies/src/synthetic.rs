//! Seeded synthetic graphs with planted communities, for benchmarks and tests.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Edges of a planted-partition graph: `nodes` nodes in communities of `community_size`
/// consecutive ids (before a seeded relabelling, so communities are not contiguous ranges),
/// each node drawing `average_degree / 2` edges, 80 % inside its community and 20 % to
/// anyone, with weights uniform in [0.1, 1). Repeated pairs may occur ([`crate::Graph`]
/// adds them up); self-pairs do not.
pub fn planted_partition(
    nodes: usize,
    community_size: usize,
    average_degree: usize,
    seed: u64,
) -> Vec<(usize, usize, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let size = community_size.clamp(1, nodes.max(1));
    let mut label: Vec<usize> = (0..nodes).collect();
    label.shuffle(&mut rng);
    let draws = average_degree / 2;
    let mut edges = Vec::with_capacity(nodes * draws);
    if nodes < 2 {
        return edges;
    }
    for u in 0..nodes {
        let start = u / size * size;
        let end = (start + size).min(nodes);
        for _ in 0..draws {
            let v = if end - start > 1 && rng.random_bool(0.8) {
                rng.random_range(start..end)
            } else {
                rng.random_range(0..nodes)
            };
            if v != u {
                edges.push((label[u], label[v], rng.random_range(0.1..1.0)));
            }
        }
    }
    edges
}
