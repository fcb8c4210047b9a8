//! Policy decisions with 4 speakers, Louvain on planted graphs of 1,000 to 100,000 nodes,
//! and the sparse against the fixed-array Louvain on the speakers' graphs of 2 to 8
//! speakers. Run: `cargo bench -p policies` (prints the modularity of each graph and a
//! table of the small-graph figures first).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use dialogue_state::{DialogueStatistics, GENERIC_SPEAKER, Piece, SpeakingTime, Turn, WindowEntry};
use policies::{
    CommunityGraph, Graph, ModerationState, Moderator, PendingQuestion, PolicyConfig, PolicyKind,
    community_graph, dense_louvain, louvain, speaker_communities, speaker_communities_sparse,
    synthetic::planted_partition,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Map;

const SPEAKERS: [&str; 4] = [
    "52e6b438-f2a7-4269-8651-0c5ca6a3a450",
    "128b2f33-d23f-4892-8181-95315d9dc9f8",
    "0ed90475-e8e2-481e-836f-1600099950d8",
    "6f03675a-6b0d-411e-83d9-8d111738f7d9",
];

/// Statistics as in a real session: a full moving window (50 pieces) and 21 latest turns,
/// a few of them by the generic speaker.
fn four_speaker_statistics() -> DialogueStatistics {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let moving_window = (0..50)
        .map(|_| WindowEntry {
            profile_id: SPEAKERS[rng.random_range(0..4)].to_owned(),
            speaking_time: SpeakingTime::Text(format!("{:.3}", rng.random_range(0.5..12.0))),
            number_of_words: rng.random_range(1..30),
            extra: Map::new(),
        })
        .collect();
    let latest_turns = (0..21)
        .map(|_| {
            if rng.random_bool(0.1) {
                GENERIC_SPEAKER.to_owned()
            } else {
                // Two pairs that tend to follow each other: planted communities.
                let a = rng.random_range(0..2) * 2;
                SPEAKERS[a + usize::from(rng.random_bool(0.5))].to_owned()
            }
        })
        .collect();
    let mut stats = DialogueStatistics::new(&SPEAKERS).expect("distinct ids");
    stats.moving_window = moving_window;
    stats.latest_turns = latest_turns;
    stats
}

fn decisions(c: &mut Criterion) {
    let stats = four_speaker_statistics();
    // The addressed person answers, so every policy makes a full choice.
    let turn = Turn {
        pieces: vec![Piece {
            profile_id: SPEAKERS[2].to_owned(),
            text: "i like football and books".to_owned(),
            speaking_time: "2.051".to_owned(),
        }],
    };
    let state = ModerationState::new(42).ask(
        SPEAKERS[2],
        PendingQuestion::new("q1", "do you like sport?"),
    );
    let mut group = c.benchmark_group("decision_4_speakers");
    for kind in PolicyKind::ALL {
        let moderator = Moderator::new(kind, PolicyConfig::default()).expect("default config");
        let decision = moderator
            .decide(&stats, &turn, &state)
            .expect("valid statistics");
        println!(
            "{kind}: addresses {:?}, community {:?}",
            decision.address.as_ref().map(|a| &a.speaker),
            decision.address.as_ref().and_then(|a| a.community.as_ref())
        );
        let cpu = cpu_per_call(20_000, || {
            black_box(moderator.decide(black_box(&stats), black_box(&turn), black_box(&state)))
        });
        println!("{kind}: {}", describe_cpu(cpu));
        group.bench_function(kind.code(), |b| {
            b.iter(|| moderator.decide(black_box(&stats), black_box(&turn), black_box(&state)))
        });
    }
    group.finish();
}

fn louvain_planted(c: &mut Criterion) {
    let mut group = c.benchmark_group("louvain_planted");
    for nodes in [1_000usize, 10_000, 100_000] {
        let graph = Graph::from_edges(nodes, planted_partition(nodes, 50, 12, 1)).expect("valid");
        let r = louvain(&graph, 1.0, 0).expect("valid resolution");
        println!(
            "louvain {nodes} nodes, {} edges: modularity {:.6}, {} communities, {} levels",
            graph.edges(),
            r.modularity,
            r.communities,
            r.levels.len()
        );
        let runs = 1_000_000 / nodes as u32;
        let cpu = cpu_per_call(runs.max(1), || {
            black_box(louvain(black_box(&graph), 1.0, 0))
        });
        println!("louvain {nodes}: {}", describe_cpu(cpu));
        if nodes >= 10_000 {
            group.sample_size(10);
            group.warm_up_time(Duration::from_millis(500));
            group.measurement_time(Duration::from_secs(3));
        }
        group.bench_function(format!("{nodes}"), |b| {
            b.iter(|| louvain(black_box(&graph), 1.0, 0))
        });
    }
    group.finish();
}

/// Statistics of `n` registered speakers after a long session: speakers in pairs that tend
/// to follow each other (planted communities), a few pieces by the generic speaker; the 21
/// latest entries in `latest_turns`, the whole session in `same_turn` + `successive_turn`.
fn session_statistics(n: usize, seed: u64) -> DialogueStatistics {
    let ids: Vec<String> = (0..n).map(|i| format!("speaker-{i}")).collect();
    let mut stats = DialogueStatistics::new(&ids).expect("distinct ids");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Statistics index of each piece's speaker (0: generic).
    let mut previous = 1usize;
    let mut pieces = Vec::new();
    for _ in 0..300 {
        let next = if rng.random_bool(0.05) {
            0
        } else if previous > 0 && rng.random_bool(0.6) {
            // Self or partner in the same pair.
            let pair = (previous - 1) / 2 * 2;
            (pair + rng.random_range(0..2)).min(n - 1) + 1
        } else {
            rng.random_range(1..=n)
        };
        let matrix = if rng.random_bool(0.5) {
            &mut stats.same_turn
        } else {
            &mut stats.successive_turn
        };
        matrix[previous][next] += 1;
        pieces.push(next);
        previous = next;
    }
    stats.latest_turns = pieces[pieces.len() - 21..]
        .iter()
        .map(|&i| stats.mapping_index_speaker[i].clone())
        .collect();
    stats
}

/// The edges of `graph` as the Community policy reports them: by increasing (a, b),
/// a = b a self-loop.
fn edge_list(graph: &Graph) -> Vec<(usize, usize, f64)> {
    let mut edges = Vec::new();
    for a in 0..graph.nodes() {
        if graph.self_loop(a) > 0.0 {
            edges.push((a, a, graph.self_loop(a)));
        }
        edges.extend(
            graph
                .neighbors(a)
                .filter(|&(b, _)| b > a)
                .map(|(b, w)| (a, b, w)),
        );
    }
    edges
}

/// The sparse Louvain as the Community policy runs it beyond 8 speakers: edges pushed into
/// a Vec, a `Graph` built from them, Louvain, its membership.
fn sparse_louvain(n: usize, edges: &[(usize, usize, f64)], seed: u64) -> (Vec<usize>, usize) {
    let mut list = Vec::new();
    for &e in edges {
        list.push(e);
    }
    let graph = Graph::from_edges(n, list).expect("valid weights");
    let r = louvain(&graph, 1.0, seed).expect("valid resolution");
    (r.membership, r.communities)
}

/// A session's statistics and its speakers' graph as an edge list.
type Session = (DialogueStatistics, Vec<(usize, usize, f64)>);

/// Sparse against fixed-array Louvain on the speakers' graphs (2 to 8 speakers, the
/// paper's graph and the whole-session one): each alone (graph building included), and
/// through `speaker_communities` (statistics to communities).
fn louvain_speakers(c: &mut Criterion) {
    const SEEDS: u64 = 16;
    let graphs = [
        ("latest_turns", CommunityGraph::PAPER),
        ("session", CommunityGraph::SESSION_MATRICES),
    ];
    let mut rows = Vec::new();
    let mut group = c.benchmark_group("louvain_speakers");
    for (name, config) in graphs {
        for n in 2..=8 {
            // Several sessions per size, so one lucky graph does not decide.
            let inputs: Vec<Session> = (0..SEEDS)
                .map(|seed| {
                    let stats = session_statistics(n, seed);
                    let (_, graph) = community_graph(&stats, &config).expect("valid");
                    let edges = edge_list(&graph);
                    (stats, edges)
                })
                .collect();
            let pairs = n * (n - 1) / 2;
            let (edges, loops) = inputs.iter().fold((0, 0), |(e, l), (_, edges)| {
                let loops = edges.iter().filter(|(a, b, _)| a == b).count();
                (e + edges.len() - loops, l + loops)
            });
            for (seed, (stats, edges)) in inputs.iter().enumerate() {
                let seed = seed as u64;
                assert_eq!(
                    sparse_louvain(n, edges, seed),
                    dense_louvain(n, edges, 1.0, seed),
                    "same partition"
                );
                assert_eq!(
                    speaker_communities(stats, &config, 1.0, seed).expect("valid"),
                    speaker_communities_sparse(stats, &config, 1.0, seed).expect("valid"),
                );
            }
            let all = |f: &dyn Fn(&Session, u64)| {
                for (seed, input) in inputs.iter().enumerate() {
                    f(black_box(input), seed as u64);
                }
            };
            let sparse = || {
                all(&|(_, e), s| {
                    black_box(sparse_louvain(n, e, s));
                })
            };
            let dense = || {
                all(&|(_, e), s| {
                    black_box(dense_louvain(n, e, 1.0, s));
                })
            };
            let whole_sparse = || {
                all(&|(st, _), s| {
                    black_box(speaker_communities_sparse(st, &config, 1.0, s).ok());
                })
            };
            let whole_dense = || {
                all(&|(st, _), s| {
                    black_box(speaker_communities(st, &config, 1.0, s).ok());
                })
            };
            let per_graph = |cpu: Option<Duration>| cpu.map(|d| d / SEEDS as u32);
            // Rounds alternate between the two ways, so a load change on the shared
            // machine hits both alike.
            let (louvain_sparse, louvain_dense) = cpu_per_call_pair(20_000, sparse, dense);
            let (sc_sparse, sc_dense) = cpu_per_call_pair(20_000, whole_sparse, whole_dense);
            rows.push((
                name,
                n,
                edges as f64 / SEEDS as f64 / pairs as f64,
                loops as f64 / SEEDS as f64,
                per_graph(louvain_sparse),
                per_graph(louvain_dense),
                per_graph(sc_sparse),
                per_graph(sc_dense),
            ));
            group.bench_function(format!("{name}/{n}/sparse"), |b| b.iter(sparse));
            group.bench_function(format!("{name}/{n}/dense"), |b| b.iter(dense));
            group.bench_function(format!("{name}/{n}/speaker_communities_sparse"), |b| {
                b.iter(whole_sparse)
            });
            group.bench_function(format!("{name}/{n}/speaker_communities_dense"), |b| {
                b.iter(whole_dense)
            });
        }
    }
    group.finish();
    println!(
        "\nLouvain on the speakers' graph, CPU per call (best of 5 rounds, mean over {SEEDS} \
         sessions); louvain = graph building + Louvain + membership; \
         speaker_communities = statistics to communities"
    );
    println!(
        "{:<13} {:>2} {:>6} {:>6} {:>10} {:>10} {:>6} {:>10} {:>10} {:>6}",
        "graph",
        "n",
        "pairs",
        "loops",
        "sparse",
        "dense",
        "ratio",
        "sc sparse",
        "sc dense",
        "ratio"
    );
    let ns = |d: Option<Duration>| d.map_or(f64::NAN, |d| d.as_nanos() as f64);
    for (name, n, pairs, loops, sparse, dense, whole_sparse, whole_dense) in rows {
        println!(
            "{name:<13} {n:>2} {:>5.0}% {loops:>6.1} {:>8.0}ns {:>8.0}ns {:>5.2}× {:>8.0}ns {:>8.0}ns {:>5.2}×",
            pairs * 100.0,
            ns(sparse),
            ns(dense),
            ns(sparse) / ns(dense),
            ns(whole_sparse),
            ns(whole_dense),
            ns(whole_sparse) / ns(whole_dense),
        );
    }
}

/// CPU time of this thread in ns (Linux `/proc/thread-self/schedstat`), `None` elsewhere.
/// The machine is shared: wall-clock figures include time other processes held the core.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// CPU time of one call of `f`: the mean over `calls` calls, the best of 5 such rounds
/// (the machine is shared: the best round is the least disturbed by other processes).
fn cpu_per_call<T>(calls: u32, mut f: impl FnMut() -> T) -> Option<Duration> {
    let mut best = u64::MAX;
    for _ in 0..5 {
        let start = thread_cpu_ns()?;
        for _ in 0..calls {
            black_box(f());
        }
        let end = thread_cpu_ns()?;
        best = best.min(end.saturating_sub(start) / u64::from(calls));
    }
    Some(Duration::from_nanos(best))
}

/// [`cpu_per_call`] of `f` and `g`, their rounds alternating.
fn cpu_per_call_pair<T, U>(
    calls: u32,
    mut f: impl FnMut() -> T,
    mut g: impl FnMut() -> U,
) -> (Option<Duration>, Option<Duration>) {
    let mut best = (u64::MAX, u64::MAX);
    let round = |h: &mut dyn FnMut()| -> Option<u64> {
        let start = thread_cpu_ns()?;
        for _ in 0..calls {
            h();
        }
        Some(thread_cpu_ns()?.saturating_sub(start) / u64::from(calls))
    };
    for _ in 0..5 {
        let (Some(a), Some(b)) = (
            round(&mut || {
                black_box(f());
            }),
            round(&mut || {
                black_box(g());
            }),
        ) else {
            return (None, None);
        };
        best = (best.0.min(a), best.1.min(b));
    }
    (
        Some(Duration::from_nanos(best.0)),
        Some(Duration::from_nanos(best.1)),
    )
}

fn describe_cpu(cpu: Option<Duration>) -> String {
    cpu.map_or_else(
        || "CPU time unavailable".to_owned(),
        |d| format!("{d:.3?} CPU per call (best of 5 rounds)"),
    )
}

criterion_group!(benches, decisions, louvain_planted, louvain_speakers);
criterion_main!(benches);
