//! The statistics update of one turn, as the server or client does it before each PUT:
//! `cargo bench -p dialogue-state`. Measured with 4 and 20 registered speakers, on
//! statistics already warmed by 200 turns (so the moving window is full), for
//! XML parse + update alone and with the JSON decode/encode of the statistics around it.
//!
//! Criterion's figures are wall-clock; on a shared, loaded machine they overstate the cost,
//! so the bench also prints the CPU time per turn of the benchmarking thread (Linux
//! `/proc/thread-self/schedstat`), which other processes do not inflate.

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

/// Nanoseconds this thread has run on a CPU, where Linux tells it.
fn thread_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    stat.split_whitespace().next()?.parse().ok()
}

fn cpu_time_figures(_: &mut Criterion) {
    let config = StatisticsConfig::default();
    const TURNS: u32 = 20_000;
    for n in [4, 20] {
        let (statistics, ids) = warmed(n);
        let xml = turn_xml(&ids, 9_999);
        let json = serde_json::to_string(&statistics).expect("serialises");
        let mut s = statistics.clone();
        let (Some(t0), ()) = (thread_cpu_ns(), ()) else {
            println!("CPU time per turn: not available on this system");
            return;
        };
        for _ in 0..TURNS {
            let turn = Turn::from_xml(black_box(&xml)).expect("valid turn");
            s.update(&turn, Some(&ids[0]), &config)
                .expect("valid update");
        }
        let t1 = thread_cpu_ns().unwrap_or(t0);
        for _ in 0..TURNS / 4 {
            let mut s = DialogueStatistics::from_json(black_box(&json)).expect("valid json");
            let turn = Turn::from_xml(black_box(&xml)).expect("valid turn");
            s.update(&turn, Some(&ids[0]), &config)
                .expect("valid update");
            black_box(serde_json::to_string(&s).expect("serialises"));
        }
        let t2 = thread_cpu_ns().unwrap_or(t1);
        println!(
            "CPU time per turn, {n} speakers: xml_parse+update {:.2} µs, json+xml+update+json {:.2} µs (JSON {} bytes)",
            (t1 - t0) as f64 / f64::from(TURNS) / 1e3,
            (t2 - t1) as f64 / f64::from(TURNS / 4) / 1e3,
            json.len(),
        );
    }
}

criterion_group!(benches, bench_update, cpu_time_figures);
criterion_main!(benches);
