//! The statistics update of one turn, as the server or client does it before each PUT:
//! `cargo bench -p dialogue-state`. Measured with 4 and 20 registered speakers, on
//! statistics already warmed by 200 turns (so the moving window is full), for
//! XML parse + update alone and with the JSON decode/encode of the statistics around it.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dialogue_state::{DialogueStatistics, Piece, StatisticsConfig, Turn};

/// Deterministic pseudo-random turns (an LCG: no dependency needed for this).
fn turn_xml(ids: &[String], seed: u64) -> String {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = |m: u64| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) % m
    };
    let pieces = (0..3)
        .map(|_| {
            let id = &ids[next(ids.len() as u64) as usize];
            let words = vec!["football"; 3 + next(20) as usize].join(" ");
            Piece::new(
                id.clone(),
                words,
                format!("{}.{:03}", 1 + next(12), next(1000)),
            )
        })
        .collect();
    Turn { pieces }.to_xml()
}

fn warmed(n: usize) -> (DialogueStatistics, Vec<String>) {
    let ids: Vec<String> = (0..n)
        .map(|i| format!("{i:08x}-f2a7-4269-8651-0c5ca6a3a450"))
        .collect();
    let mut s = DialogueStatistics::new(&ids).expect("distinct ids");
    let config = StatisticsConfig::default();
    let mut prev: Option<String> = None;
    for seed in 0..200 {
        let turn = Turn::from_xml(&turn_xml(&ids, seed)).expect("valid turn");
        s.update(&turn, prev.as_deref(), &config)
            .expect("valid update");
        prev = turn.last_speaker().map(str::to_owned);
    }
    (s, ids)
}

fn bench_update(c: &mut Criterion) {
    let config = StatisticsConfig::default();
    let mut group = c.benchmark_group("statistics_update_one_turn");
    for n in [4, 20] {
        let (statistics, ids) = warmed(n);
        let xml = turn_xml(&ids, 9_999);
        let prev = ids[0].clone();
        group.bench_with_input(BenchmarkId::new("xml_parse+update", n), &n, |b, _| {
            let mut s = statistics.clone();
            b.iter(|| {
                let turn = Turn::from_xml(black_box(&xml)).expect("valid turn");
                s.update(&turn, Some(&prev), &config).expect("valid update");
            });
        });
        let json = serde_json::to_string(&statistics).expect("serialises");
        group.bench_with_input(BenchmarkId::new("json+xml+update+json", n), &n, |b, _| {
            b.iter(|| {
                let mut s = DialogueStatistics::from_json(black_box(&json)).expect("valid json");
                let turn = Turn::from_xml(black_box(&xml)).expect("valid turn");
                s.update(&turn, Some(&prev), &config).expect("valid update");
                serde_json::to_string(&s).expect("serialises")
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench_update);
criterion_main!(benches);
