//! Every CAIR-rs service in one process, each on its own port, talking to each other over
//! loopback HTTP exactly as in the split deployment (so the embedded default and
//! `docker-compose.yml` exercise the same paths).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use dialogue_state::Language;
use ontology::Ontology;
use policies::{PolicyConfig, PolicyKind};
use tokio::net::TcpListener;
use tokio::sync::watch;
use tokio::task::JoinSet;

/// How `cair serve` runs.
#[derive(Debug, Clone)]
pub struct SystemConfig {
    /// Address every service listens on.
    pub host: String,
    pub hub_port: u16,
    /// More ports the Hub also answers on: the 2024 client calls 5005 when its shipped
    /// `openai = True` is on (the original LLM server's port).
    pub hub_extra_ports: Vec<u16>,
    pub dialogue_manager_port: u16,
    pub plan_manager_port: u16,
    pub registration_port: u16,
    pub audio_recorder_port: u16,
    /// The default policy of sessions that name none.
    pub policy: PolicyKind,
    /// The policy parameters every new session starts with (`PolicyConfig::deployment()`
    /// or `PolicyConfig::paper()`, or any other); the Dialogue Manager stores them in the
    /// session's dialogue state and the Hub logs them.
    pub policy_config: PolicyConfig,
    /// Where data lives: voice profiles, session logs (`sessions/`).
    pub data_dir: PathBuf,
    /// The ontology file; the shipped one when `None`.
    pub ontology: Option<PathBuf>,
    /// Whether the Hub writes session logs under `data_dir/sessions`.
    pub session_logs: bool,
    /// The language of sessions whose client names none; `None`: Italian until the first
    /// turns' words say otherwise.
    pub language: Option<Language>,
    /// The LLM that phrases sentences, when configured.
    pub llm: Option<dialogue_manager::LlmConfig>,
}

impl Default for SystemConfig {
    fn default() -> Self {
        Self {
            host: "127.0.0.1".into(),
            hub_port: 5000,
            hub_extra_ports: Vec::new(),
            dialogue_manager_port: 5001,
            plan_manager_port: 5002,
            registration_port: 5003,
            audio_recorder_port: 5004,
            policy: PolicyKind::Neutral,
            policy_config: PolicyConfig::deployment(),
            data_dir: PathBuf::from("data"),
            ontology: None,
            session_logs: true,
            language: None,
            llm: None,
        }
    }
}

/// The running system: the bound addresses, and the handle that stops it.
pub struct System {
    pub hub: SocketAddr,
    /// The Hub's other addresses (`hub_extra_ports`).
    pub hub_extra: Vec<SocketAddr>,
    pub dialogue_manager: SocketAddr,
    pub plan_manager: SocketAddr,
    /// The Registration service, when the voice encoder weights are installed.
    pub registration: Option<SocketAddr>,
    /// The Audio Recorder, when the Registration service and speech-to-text could start.
    pub audio_recorder: Option<SocketAddr>,
    stop: watch::Sender<bool>,
    tasks: JoinSet<std::io::Result<()>>,
}

impl System {
    /// The Hub's base URL, `http://host:port`.
    pub fn hub_url(&self) -> String {
        format!("http://{}", self.hub)
    }

    /// Stops every service gracefully and waits for them.
    pub async fn shutdown(mut self) -> anyhow::Result<()> {
        let _ = self.stop.send(true);
        while let Some(result) = self.tasks.join_next().await {
            result.context("a service task panicked")??;
        }
        Ok(())
    }

    /// Waits until a service stops on its own (an error) or `signal` resolves, then stops all.
    pub async fn run_until(
        mut self,
        signal: impl std::future::Future<Output = ()>,
    ) -> anyhow::Result<()> {
        tokio::select! {
            () = signal => {}
            Some(result) = self.tasks.join_next() => {
                result.context("a service task panicked")??;
                anyhow::bail!("a service stopped unexpectedly");
            }
        }
        self.shutdown().await
    }
}

/// Resolves once the stop flag is set (or its sender is gone).
async fn stopped(mut rx: watch::Receiver<bool>) {
    while !*rx.borrow() {
        if rx.changed().await.is_err() {
            return;
        }
    }
}

async fn bind(host: &str, port: u16, what: &str) -> anyhow::Result<TcpListener> {
    TcpListener::bind((host, port))
        .await
        .with_context(|| format!("binding the {what} to {host}:{port}"))
}

/// Starts every service; ports may be 0 (any free port, as the tests do).
pub async fn start(config: SystemConfig) -> anyhow::Result<System> {
    let ontology = match &config.ontology {
        Some(path) => Ontology::from_path(path)
            .with_context(|| format!("loading the ontology {}", path.display()))?,
        None => Ontology::shipped().context("loading the shipped ontology")?,
    };
    let (stop, stop_rx) = watch::channel(false);
    let mut tasks = JoinSet::new();

    let dm_listener = bind(
        &config.host,
        config.dialogue_manager_port,
        "dialogue manager",
    )
    .await?;
    let pm_listener = bind(&config.host, config.plan_manager_port, "plan manager").await?;
    let hub_listener = bind(&config.host, config.hub_port, "hub").await?;
    let dialogue_manager = dm_listener.local_addr()?;
    let plan_manager = pm_listener.local_addr()?;
    let hub = hub_listener.local_addr()?;
    let mut hub_extra_listeners = Vec::new();
    for &port in &config.hub_extra_ports {
        hub_extra_listeners.push(bind(&config.host, port, "hub (extra port)").await?);
    }
    let hub_extra = hub_extra_listeners
        .iter()
        .map(TcpListener::local_addr)
        .collect::<Result<Vec<_>, _>>()?;

    let engine = dialogue_manager::DialogueEngine::new(
        Arc::new(ontology),
        config.policy,
        config.policy_config.clone(),
    )?;
    let llm = match &config.llm {
        Some(llm) => Some(Arc::new(dialogue_manager::LlmClient::new(llm.clone())?)),
        None => None,
    };
    let dm_state = dialogue_manager::AppState {
        engine: Arc::new(engine),
        llm,
    };
    tasks.spawn(dialogue_manager::run(
        dm_listener,
        dm_state,
        stopped(stop_rx.clone()),
    ));
    tasks.spawn(plan_manager::run(
        pm_listener,
        plan_manager::AppState::new(),
        stopped(stop_rx.clone()),
    ));

    let (registration, audio_recorder) = start_voice(&config, &mut tasks, &stop_rx).await?;
    let hub_config = hub::HubConfig {
        dialogue_manager_url: format!("http://{dialogue_manager}"),
        registration_url: registration.map(|a| format!("http://{a}")),
        plan_manager_url: format!("http://{plan_manager}"),
        default_policy: Some(config.policy.code().to_owned()),
        default_language: config.language.unwrap_or(Language::It),
        detect_language: config.language.is_none(),
        session_log_dir: config
            .session_logs
            .then(|| config.data_dir.join("sessions")),
        ..hub::HubConfig::default()
    };
    let hub_state = hub::AppState::new(hub_config)?;
    for listener in hub_extra_listeners {
        tasks.spawn(hub::run(
            listener,
            hub_state.clone(),
            stopped(stop_rx.clone()),
        ));
    }
    tasks.spawn(hub::run(hub_listener, hub_state, stopped(stop_rx.clone())));
    tracing::info!(%hub, %dialogue_manager, %plan_manager, policy = %config.policy.code(), "cair is serving");

    Ok(System {
        hub,
        hub_extra,
        dialogue_manager,
        plan_manager,
        registration,
        audio_recorder,
        stop,
        tasks,
    })
}

/// Starts the Registration service and the Audio Recorder. Their models (voice encoder weights,
/// pocketsphinx) are installed by scripts/setup; when one is missing the service is left out with
/// a warning, since the text conversation does not need it.
async fn start_voice(
    config: &SystemConfig,
    tasks: &mut JoinSet<std::io::Result<()>>,
    stop_rx: &watch::Receiver<bool>,
) -> anyhow::Result<(Option<SocketAddr>, Option<SocketAddr>)> {
    let state = match registration::AppState::new(registration::RegistrationConfig::new(
        &config.data_dir,
    )) {
        Ok(state) => state,
        Err(error) => {
            tracing::warn!(%error, "registration and audio recorder not started");
            return Ok((None, None));
        }
    };
    let listener = bind(
        &config.host,
        config.registration_port,
        "registration service",
    )
    .await?;
    let registration = listener.local_addr()?;
    tasks.spawn(registration::run(listener, state, stopped(stop_rx.clone())));
    let engine = match speech_to_text::build_engine(&speech_to_text::SttConfig::default()) {
        Ok(engine) => engine,
        Err(error) => {
            tracing::warn!(%error, "audio recorder not started");
            return Ok((Some(registration), None));
        }
    };
    let recorder_config = audio_recorder::RecorderConfig {
        registration_url: format!("http://{registration}"),
        ..audio_recorder::RecorderConfig::default()
    };
    let state = audio_recorder::AppState::new(recorder_config, Arc::from(engine))?;
    let listener = bind(&config.host, config.audio_recorder_port, "audio recorder").await?;
    let audio_recorder = listener.local_addr()?;
    tasks.spawn(audio_recorder::run(
        listener,
        state,
        stopped(stop_rx.clone()),
    ));
    tracing::info!(%registration, %audio_recorder, "voice services serving");
    Ok((Some(registration), Some(audio_recorder)))
}
