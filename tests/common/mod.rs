//! Helpers of the integration tests: the real services on free loopback ports, in one
//! process (`cair::system`), separately (each service's own `run`), or as the `cair serve`
//! binary; and a four-speaker session driven by the simulated Pepper client.

#![allow(dead_code, unreachable_pub)]

use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use cair::system::{System, SystemConfig};
use dialogue_state::{DialogueStatistics, Piece, Turn};
use pepper_client::{ClientConfig, Gender, PepperClient, RobotAnswer};
use test_support::service::{Service, closed_url, free_port, wait_for_port};

/// `PUT {hub}/CAIR_hub` with `body` zlib-compressed, as the robot clients send it; the answer,
/// which must be a success.
pub async fn put_hub(hub: &str, body: &serde_json::Value) -> serde_json::Value {
    let response = reqwest::Client::new()
        .put(format!("{hub}/CAIR_hub"))
        .body(pepper_client::compress(&serde_json::to_vec(body).unwrap()))
        .send()
        .await
        .unwrap();
    assert!(response.status().is_success(), "{}", response.status());
    response.json().await.unwrap()
}

/// The whole system in this process, every port chosen by the OS, its data in a temporary
/// folder removed when it is dropped.
pub async fn start_system() -> TestSystem {
    let data = tempfile::tempdir().expect("a temporary folder");
    let system = cair::system::start(SystemConfig {
        session_logs: false,
        ..SystemConfig::on_free_ports(data.path().to_owned())
    })
    .await
    .expect("the system starts");
    TestSystem {
        system,
        _data: data,
    }
}

/// A [`System`] and its data folder.
pub struct TestSystem {
    system: System,
    _data: tempfile::TempDir,
}

impl std::ops::Deref for TestSystem {
    type Target = System;
    fn deref(&self) -> &System {
        &self.system
    }
}

impl TestSystem {
    /// Stops every service, then removes the data.
    pub async fn shutdown(self) -> anyhow::Result<()> {
        self.system.shutdown().await
    }
}

/// A turn from `(speaker, text, seconds)` pieces.
pub fn turn(pieces: &[(&str, &str, f64)]) -> Turn {
    Turn {
        pieces: pieces
            .iter()
            .map(|(id, text, s)| Piece::from_seconds(*id, *text, *s).unwrap())
            .collect(),
    }
}

/// A session with four registered speakers.
pub struct Session {
    pub client: PepperClient,
    pub ids: Vec<String>,
}

impl Session {
    pub async fn start(hub_url: &str, policy: &str, seed: u64) -> Session {
        let config = ClientConfig {
            policy: Some(policy.to_owned()),
            seed: Some(seed),
            ..ClientConfig::new(hub_url)
        };
        Self::start_with(config).await
    }

    /// A session started with `config`, the four speakers registered.
    pub async fn start_with(config: ClientConfig) -> Session {
        let (mut client, first) = PepperClient::connect(config).await.expect("session starts");
        assert!(!first.is_empty());
        let ids = [
            ("Anna", Gender::Female),
            ("Bruno", Gender::Male),
            ("Carla", Gender::Female),
            ("Dario", Gender::Male),
        ]
        .iter()
        .map(|(name, gender)| client.register_new(name, *gender).unwrap())
        .collect();
        Session { client, ids }
    }

    pub async fn say(&mut self, pieces: &[(&str, &str, f64)]) -> RobotAnswer {
        self.client
            .say(&turn(pieces))
            .await
            .expect("the hub answers")
    }
}

/// D_i = γ1·T_i + γ2·W_i over the registered speakers, computed from the raw window.
pub fn dominance(
    stats: &DialogueStatistics,
    gamma_time: f64,
    gamma_words: f64,
) -> Vec<(String, f64)> {
    let registered = &stats.mapping_index_speaker[1..];
    let mut time = vec![0.0; registered.len()];
    let mut words = vec![0.0; registered.len()];
    for entry in &stats.moving_window {
        if let Some(i) = registered.iter().position(|id| *id == entry.profile_id) {
            time[i] += entry.speaking_time.seconds().unwrap();
            words[i] += entry.number_of_words as f64;
        }
    }
    let (total_time, total_words): (f64, f64) = (time.iter().sum(), words.iter().sum());
    registered
        .iter()
        .enumerate()
        .map(|(i, id)| {
            let t = if total_time > 0.0 {
                time[i] / total_time
            } else {
                0.0
            };
            let w = if total_words > 0.0 {
                words[i] / total_words
            } else {
                0.0
            };
            (id.clone(), gamma_time * t + gamma_words * w)
        })
        .collect()
}

/// The three conversation services started one by one, each with its own `run`, wired by
/// URL as in the split deployment.
pub struct Split {
    pub hub_url: String,
    dialogue_manager: Option<Service>,
    others: Vec<Service>,
}

/// Starts DM, Hub and (with `plan_manager`) PM separately; without it the Hub's Plan
/// Manager URL points at a port where nothing listens.
pub async fn start_split(plan_manager: bool) -> Split {
    let engine = dialogue_manager::DialogueEngine::new(
        Arc::new(ontology::Ontology::shipped().unwrap()),
        policies::PolicyKind::Neutral,
        policies::PolicyConfig::default(),
    )
    .unwrap();
    let state = dialogue_manager::AppState {
        engine: Arc::new(engine),
        llm: None,
    };
    let dm = Service::start(|l, stop| dialogue_manager::run(l, state, stop)).await;
    let mut others = Vec::new();
    let pm_url = if plan_manager {
        let pm =
            Service::start(|l, stop| plan_manager::run(l, plan_manager::AppState::new(), stop))
                .await;
        let url = pm.url.clone();
        others.push(pm);
        url
    } else {
        closed_url()
    };
    let config = hub::HubConfig {
        dialogue_manager_url: dm.url.clone(),
        plan_manager_url: pm_url,
        upstream_timeout: Duration::from_secs(5),
        ..hub::HubConfig::default()
    };
    let state = hub::AppState::new(config).unwrap();
    let hub = Service::start(|l, stop| hub::run(l, state, stop)).await;
    Split {
        hub_url: hub.url.clone(),
        dialogue_manager: Some(dm),
        others: {
            others.push(hub);
            others
        },
    }
}

impl Split {
    pub async fn stop_dialogue_manager(&mut self) {
        if let Some(dm) = self.dialogue_manager.take() {
            dm.stop().await;
        }
    }

    pub async fn stop(mut self) {
        self.stop_dialogue_manager().await;
        for service in self.others {
            service.stop().await;
        }
    }
}

/// `cair serve` as a child process on free ports; killed on drop.
pub struct CairServe {
    child: Child,
    hub_port: u16,
}

impl CairServe {
    pub fn spawn(policy: &str) -> CairServe {
        let hub_port = free_port();
        let data_dir =
            std::env::temp_dir().join(format!("cair-serve-test-{}-{hub_port}", std::process::id()));
        let child = Command::new(env!("CARGO_BIN_EXE_cair"))
            .args(["serve", "--policy", policy, "--no-session-logs"])
            .args(["--hub-port", &hub_port.to_string()])
            .args(["--dialogue-manager-port", &free_port().to_string()])
            .args(["--plan-manager-port", &free_port().to_string()])
            .args(["--registration-port", &free_port().to_string()])
            .args(["--audio-recorder-port", &free_port().to_string()])
            .arg("--data-dir")
            .arg(&data_dir)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("cair serve starts");
        let serve = CairServe { child, hub_port };
        wait_for_port(hub_port, Duration::from_secs(30));
        serve
    }

    pub fn hub_url(&self) -> String {
        format!("http://127.0.0.1:{}", self.hub_port)
    }
}

impl Drop for CairServe {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
