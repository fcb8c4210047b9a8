//! Policy decisions with 4 speakers and Louvain on planted graphs of 1,000 to 100,000
//! nodes. Run: `cargo bench -p policies` (prints the modularity of each graph first).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use dialogue_state::{DialogueStatistics, GENERIC_SPEAKER, Piece, SpeakingTime, Turn, WindowEntry};
use policies::{
    Graph, ModerationState, Moderator, PendingQuestion, PolicyConfig, PolicyKind, louvain,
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

fn describe_cpu(cpu: Option<Duration>) -> String {
    cpu.map_or_else(
        || "CPU time unavailable".to_owned(),
        |d| format!("{d:.3?} CPU per call (best of 5 rounds)"),
    )
}

criterion_group!(benches, decisions, louvain_planted);
criterion_main!(benches);
