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
    /// The Audio Recorder's speech-to-text engine (Whisper by default).
    pub stt: speech_to_text::SttConfig,
    /// The sites and their tokens (`--auth FILE`); `None`: every caller is the local site.
    /// The Hub, the Registration service and the Audio Recorder check them; the Dialogue
    /// and Plan Managers, which hold no site's data, listen on loopback only.
    pub auth: Option<Arc<service_kit::auth::Auth>>,
    /// Session logs and robot client logs older than this are deleted; `None`: kept.
    pub retention: Option<std::time::Duration>,
    /// Each site's session-log caps.
    pub site_limits: hub::session_log::SiteLimits,
    /// TLS on the Hub's ports (`--tls-cert`, `--tls-key`); none: plain HTTP.
    pub hub_tls: service_kit::tls::TlsArgs,
    /// Whether the Registration service and the Audio Recorder must start.
    pub voice: VoiceServices,
    /// The voice encoder's weights; the installed ones (`models/voice-encoder`) when `None`.
    pub voice_encoder: Option<PathBuf>,
    /// The identification threshold on the cosine score; the calibrated one when `None`.
    pub identify_threshold: Option<f32>,
}

impl SystemConfig {
    /// Every service on a free loopback port (the system picks), data under `data_dir`: for
    /// tests and for embedding the server in another program.
    pub fn on_free_ports(data_dir: impl Into<PathBuf>) -> Self {
        Self {
            hub_port: 0,
            dialogue_manager_port: 0,
            plan_manager_port: 0,
            registration_port: 0,
            audio_recorder_port: 0,
            data_dir: data_dir.into(),
            ..Self::default()
        }
    }
}

/// What `start` does about the voice services (Registration and the Audio Recorder).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VoiceServices {
    /// Both must start: a missing model is an error naming it (`cair serve`).
    Required,
    /// Started when their models are installed, else left out with a warning (the text
    /// conversation does not need them; tests that need no voice run anywhere).
    IfInstalled,
    /// Not started (`cair serve --no-voice`).
    Off,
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
            stt: speech_to_text::SttConfig::default(),
            auth: None,
            retention: None,
            site_limits: hub::session_log::SiteLimits::default(),
            hub_tls: service_kit::tls::TlsArgs::default(),
            voice: VoiceServices::IfInstalled,
            voice_encoder: None,
            identify_threshold: None,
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

    /// The base URLs of the Hub's extra ports (`hub_extra_ports`: reply first, the rest on
    /// `req_type` 2, as the 2024 client with `openai = True` asks).
    pub fn hub_extra_urls(&self) -> Vec<String> {
        self.hub_extra
            .iter()
            .map(|address| format!("http://{address}"))
            .collect()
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
    let hub_tls = config.hub_tls.acceptor()?;
    let ontology = match &config.ontology {
        Some(path) => Ontology::from_path(path)
            .with_context(|| format!("loading the ontology {}", path.display()))?,
        None => Ontology::shipped().context("loading the shipped ontology")?,
    };
    let (stop, stop_rx) = watch::channel(false);
    let mut tasks = JoinSet::new();

    // The Dialogue and Plan Managers are the Hub's alone (no token of their own): loopback.
    let internal_host = if service_kit::protect::is_loopback(&config.host) {
        config.host.as_str()
    } else {
        "127.0.0.1"
    };
    let dm_listener = bind(
        internal_host,
        config.dialogue_manager_port,
        "dialogue manager",
    )
    .await?;
    let pm_listener = bind(internal_host, config.plan_manager_port, "plan manager").await?;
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
        auth: config.auth.clone(),
        retention: config.retention,
        site_limits: config.site_limits,
        ..hub::HubConfig::default()
    };
    let hub_state = hub::AppState::new(hub_config)?;
    if let Some(max_age) = config.retention {
        let (state, stop) = (hub_state.clone(), stop_rx.clone());
        tasks.spawn(async move {
            hub::retention(state, stopped(stop)).await;
            Ok(())
        });
        tasks.spawn(sweep_client_logs(
            config.data_dir.join("client-logs"),
            max_age,
            stopped(stop_rx.clone()),
        ));
    }
    // The extra ports are the 2024 client's `openai` port (5005): reply first, the rest on
    // `req_type` 2. The main port answers a `req_type` 1 whole, as its `openai = False` asks once.
    for listener in hub_extra_listeners {
        tasks.spawn(hub::run_with(
            service_kit::Listener::new(listener, hub_tls.clone()),
            hub_state.clone(),
            hub::compat::ReplyMode::ReplyThenRest,
            stopped(stop_rx.clone()),
        ));
    }
    tasks.spawn(hub::run(
        service_kit::Listener::new(hub_listener, hub_tls),
        hub_state,
        stopped(stop_rx.clone()),
    ));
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

/// Deletes the robot client logs (`cair mic`'s `client-logs/*.ndjson`) older than `max_age`,
/// now and hourly. The services keep no audio: the recorder transcribes and forgets it.
async fn sweep_client_logs(
    dir: PathBuf,
    max_age: std::time::Duration,
    stop: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    tokio::pin!(stop);
    loop {
        if let Some(cutoff) = std::time::SystemTime::now().checked_sub(max_age) {
            let dir = dir.clone();
            let swept = tokio::task::spawn_blocking(move || {
                hub::session_log::sweep_files(&dir, "ndjson", cutoff)
            })
            .await;
            match swept {
                Ok(Ok(0)) => {}
                Ok(Ok(n)) => tracing::info!(deleted = n, "client logs past the retention deleted"),
                Ok(Err(error)) => tracing::error!(%error, "client log sweep failed"),
                Err(error) => tracing::error!(%error, "client log sweep task failed"),
            }
        }
        tokio::select! {
            () = &mut stop => return Ok(()),
            () = tokio::time::sleep(std::time::Duration::from_secs(3600)) => {}
        }
    }
}

/// Starts the Registration service and the Audio Recorder. Their models (voice encoder weights,
/// Whisper) are installed by scripts/setup; a missing one is an error under
/// [`VoiceServices::Required`], a warning (the service left out) under `IfInstalled`.
async fn start_voice(
    config: &SystemConfig,
    tasks: &mut JoinSet<std::io::Result<()>>,
    stop_rx: &watch::Receiver<bool>,
) -> anyhow::Result<(Option<SocketAddr>, Option<SocketAddr>)> {
    const HINT: &str = "install the models (bash scripts/setup.sh) or start without voice \
                        services (--no-voice)";
    if config.voice == VoiceServices::Off {
        tracing::info!(
            "voice services off (--no-voice): registration and audio recorder not started"
        );
        return Ok((None, None));
    }
    let required = config.voice == VoiceServices::Required;
    let mut registration_config = registration::RegistrationConfig {
        auth: config.auth.clone(),
        model_path: config.voice_encoder.clone(),
        ..registration::RegistrationConfig::new(&config.data_dir)
    };
    if let Some(threshold) = config.identify_threshold {
        registration_config.identifier = registration_config.identifier.with_threshold(threshold);
    }
    let state = match registration::AppState::new(registration_config) {
        Ok(state) => state,
        Err(error) if required => {
            anyhow::bail!("the Registration service cannot start: {error}; {HINT}")
        }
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
    let engine = match speech_to_text::build_engine(&config.stt) {
        Ok(engine) => engine,
        Err(error) if required => {
            anyhow::bail!("the Audio Recorder cannot start its speech-to-text: {error}; {HINT}")
        }
        Err(error) => {
            tracing::warn!(%error, "audio recorder not started");
            return Ok((Some(registration), None));
        }
    };
    // The sessions' language: pinned, or (unset) Italian until the words say otherwise, so
    // the recorder transcribes whichever of the two is spoken.
    let default_language = match config.language {
        Some(language) => speech_to_text::LanguageChoice::Given(language),
        None => speech_to_text::LanguageChoice::Detect {
            fallback: Language::It,
        },
    };
    let recorder_config = audio_recorder::RecorderConfig {
        registration_url: format!("http://{registration}"),
        default_language,
        auth: config.auth.clone(),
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
