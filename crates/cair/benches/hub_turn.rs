//! The Hub turn, end to end: median and p99 latency of a `PUT /CAIR_hub` with four
//! speakers, built exactly as the 2023 client builds it (statistics counted by the client,
//! zlib body), and turns per second with concurrent clients.
//!
//! Two set-ups:
//! - in process: `cair::system::start` (Hub, Dialogue Manager, Plan Manager in one
//!   process, HTTP over loopback between them);
//! - separate processes: the `hub`, `dialogue-manager` and `plan-manager` binaries, found
//!   next to this bench's own target directory. Build them first:
//!   `cargo build --release -p hub -p dialogue-manager -p plan-manager`.
//!
//! Run: `cargo bench -p cair --bench hub_turn`.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use dialogue_state::{Piece, Turn};
use pepper_client::{ClientConfig, Gender, PepperClient};
use test_support::service::{free_port, wait_for_port};

const WARMUP: usize = 50;
const TURNS: usize = 1000;
const CONCURRENT_CLIENTS: usize = 8;
const TURNS_PER_CLIENT: usize = 150;

const LINES: [&str; 6] = [
    "i love football and i play every saturday with my team",
    "yes i do",
    "i like drawing and painting with my friends at school",
    "no not really",
    "my favourite subject is science because of the experiments",
    "i have a dog and two cats at home",
];

async fn session(hub_url: &str, seed: u64) -> (PepperClient, Vec<String>) {
    let config = ClientConfig {
        policy: Some(["BS", "CH", "N", "CS", "BH"][seed as usize % 5].into()),
        seed: Some(seed),
        ..ClientConfig::new(hub_url)
    };
    let (mut client, _) = PepperClient::connect(config).await.expect("hub answers");
    let ids = ["Anna", "Bruno", "Carla", "Dario"]
        .iter()
        .map(|n| client.register_new(n, Gender::Female).unwrap())
        .collect();
    (client, ids)
}

fn turn(ids: &[String], t: usize) -> Turn {
    let a = &ids[(t * 7 + t / 3) % 4];
    let b = &ids[(t * 3 + 1) % 4];
    let mut pieces = vec![Piece::from_seconds(a, LINES[t % 6], 2.0 + (t % 7) as f64).unwrap()];
    if t.is_multiple_of(3) && a != b {
        pieces.push(Piece::from_seconds(b, LINES[(t + 2) % 6], 1.5).unwrap());
    }
    Turn { pieces }
}

/// Latencies of sequential turns from one client (a new session every 60 turns, so the
/// state stays the size of a 15-minute session).
async fn latencies(hub_url: &str) -> Vec<Duration> {
    let mut out = Vec::with_capacity(TURNS);
    let (mut client, mut ids) = session(hub_url, 1).await;
    for t in 0..WARMUP + TURNS {
        if t % 60 == 59 {
            (client, ids) = session(hub_url, t as u64).await;
        }
        let turn = turn(&ids, t);
        let start = Instant::now();
        client.say(&turn).await.expect("turn answered");
        if t >= WARMUP {
            out.push(start.elapsed());
        }
    }
    out
}

async fn throughput(hub_url: &str) -> f64 {
    let start = Instant::now();
    let mut tasks = Vec::new();
    for c in 0..CONCURRENT_CLIENTS {
        let url = hub_url.to_owned();
        tasks.push(tokio::spawn(async move {
            let (mut client, mut ids) = session(&url, 100 + c as u64).await;
            for t in 0..TURNS_PER_CLIENT {
                if t % 60 == 59 {
                    (client, ids) = session(&url, (1000 * c + t) as u64).await;
                }
                client.say(&turn(&ids, t)).await.expect("turn answered");
            }
        }));
    }
    for task in tasks {
        task.await.unwrap();
    }
    (CONCURRENT_CLIENTS * TURNS_PER_CLIENT) as f64 / start.elapsed().as_secs_f64()
}

fn report(name: &str, mut latencies: Vec<Duration>, turns_per_second: f64) {
    latencies.sort();
    let at = |q: f64| latencies[((latencies.len() - 1) as f64 * q).round() as usize];
    println!(
        "{name}: {} turns, median {:.3} ms, p90 {:.3} ms, p99 {:.3} ms, max {:.3} ms; {CONCURRENT_CLIENTS} concurrent clients: {turns_per_second:.0} turns/s",
        latencies.len(),
        at(0.5).as_secs_f64() * 1e3,
        at(0.9).as_secs_f64() * 1e3,
        at(0.99).as_secs_f64() * 1e3,
        at(1.0).as_secs_f64() * 1e3,
    );
}

struct Processes(Vec<Child>);

impl Drop for Processes {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn binary_dir() -> PathBuf {
    // target/<profile>/deps/hub_turn-xxxx → target/<profile>
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .and_then(|deps| deps.parent())
        .unwrap()
        .to_path_buf()
}

fn spawn_separate() -> Option<(Processes, String)> {
    let dir = binary_dir();
    let (hub, dm, pm) = (
        dir.join("hub"),
        dir.join("dialogue-manager"),
        dir.join("plan-manager"),
    );
    for binary in [&hub, &dm, &pm] {
        if !binary.exists() {
            println!(
                "separate processes: skipped, {} is missing: run `cargo build --release -p hub -p dialogue-manager -p plan-manager` first",
                binary.display()
            );
            return None;
        }
    }
    let (hub_port, dm_port, pm_port) = (free_port(), free_port(), free_port());
    let quiet = |mut c: Command| {
        c.env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap()
    };
    let mut processes = Processes(Vec::new());
    let mut dm_cmd = Command::new(dm);
    dm_cmd.args(["--port", &dm_port.to_string()]);
    processes.0.push(quiet(dm_cmd));
    let mut pm_cmd = Command::new(pm);
    pm_cmd.args(["--port", &pm_port.to_string()]);
    processes.0.push(quiet(pm_cmd));
    let mut hub_cmd = Command::new(hub);
    hub_cmd
        .args(["--port", &hub_port.to_string()])
        .args([
            "--dialogue-manager-url",
            &format!("http://127.0.0.1:{dm_port}"),
        ])
        .args(["--plan-manager-url", &format!("http://127.0.0.1:{pm_port}")]);
    processes.0.push(quiet(hub_cmd));
    for port in [dm_port, pm_port, hub_port] {
        wait_for_port(port, Duration::from_secs(20));
    }
    Some((processes, format!("http://127.0.0.1:{hub_port}")))
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: run a short
    // smoke pass there so the bench stays compiled and working.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        let system = cair::system::start(cair::system::SystemConfig {
            hub_port: 0,
            dialogue_manager_port: 0,
            plan_manager_port: 0,
            registration_port: 0,
            audio_recorder_port: 0,
            session_logs: false,
            ..Default::default()
        })
        .await
        .expect("system starts");
        let url = system.hub_url();
        let lat = latencies(&url).await;
        let tps = throughput(&url).await;
        report(
            "in process (3 services, loopback HTTP between them)",
            lat,
            tps,
        );
        system.shutdown().await.unwrap();

        if let Some((processes, url)) = spawn_separate() {
            let lat = latencies(&url).await;
            let tps = throughput(&url).await;
            report(
                "separate processes (hub, dialogue-manager, plan-manager)",
                lat,
                tps,
            );
            drop(processes);
        }
    });
}
