//! Louvain against networkx 3.6.1 on `louvain_networkx.json` of `test_support::reference` (path
//! overridable with `CAIR_LOUVAIN_REFERENCE`).

use policies::{Graph, louvain, modularity};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    nodes: usize,
    edges: Vec<(usize, usize, f64)>,
    networkx_best_modularity: f64,
    networkx_partition: Vec<Vec<usize>>,
}

fn reference() -> Reference {
    let file = test_support::reference::path("louvain_networkx.json", "CAIR_LOUVAIN_REFERENCE");
    let path = file.display();
    let text = std::fs::read_to_string(&file)
        .unwrap_or_else(|e| panic!("cannot read the Louvain reference {path}: {e}"));
    let reference: Reference = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("malformed Louvain reference {path}: {e}"));
    assert!(!reference.cases.is_empty(), "{path} has no cases");
    reference
}

/// The reference is networkx's best of seeds 0-9, and a single Louvain run (networkx's or
/// ours) is a greedy local optimum that depends on the visiting order: on the Davis graph
/// networkx's own seeds range from 0.309 to 0.336. So, like for like, we keep our best of
/// seeds 0-9, and require every single run to be within 0.05.
#[test]
fn reaches_networkx_modularity_on_every_case() {
    for case in reference().cases {
        let graph = Graph::from_edges(case.nodes, case.edges.iter().copied()).unwrap();
        let mut best = f64::NEG_INFINITY;
        for seed in 0..10 {
            let r = louvain(&graph, 1.0, seed).unwrap();
            assert_eq!(r.membership.len(), case.nodes);
            let q = modularity(&graph, &r.membership, 1.0).unwrap();
            assert!(
                (q - r.modularity).abs() < 1e-9,
                "{}: reported {} vs {q}",
                case.name,
                r.modularity
            );
            assert!(
                q >= case.networkx_best_modularity - 0.05,
                "{} seed {seed}: modularity {q}, networkx's best {}",
                case.name,
                case.networkx_best_modularity
            );
            best = best.max(q);
        }
        assert!(
            best >= case.networkx_best_modularity - 0.005,
            "{}: best modularity {best} < networkx {}",
            case.name,
            case.networkx_best_modularity
        );
    }
}

#[test]
fn modularity_agrees_with_networkx_on_its_own_partition() {
    for case in reference().cases {
        let graph = Graph::from_edges(case.nodes, case.edges.iter().copied()).unwrap();
        let mut membership = vec![usize::MAX; case.nodes];
        for (c, nodes) in case.networkx_partition.iter().enumerate() {
            for &v in nodes {
                membership[v] = c;
            }
        }
        assert!(
            membership.iter().all(|&c| c != usize::MAX),
            "{}: partition misses nodes",
            case.name
        );
        let q = modularity(&graph, &membership, 1.0).unwrap();
        assert!(
            (q - case.networkx_best_modularity).abs() < 1e-9,
            "{}: {q} vs networkx {}",
            case.name,
            case.networkx_best_modularity
        );
    }
}
