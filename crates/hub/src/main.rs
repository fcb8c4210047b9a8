//! The Hub as its own process. Run: `cargo run -p hub -- --port 5000`; see `--help`.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;

/// The Hub's configuration.
#[derive(Debug, Parser)]
#[command(version, about = "CAIR-rs Hub: the robot client's entry point")]
struct Args {
    #[command(flatten)]
    listen: service_kit::ListenArgs,
    #[command(flatten)]
    sites: hub::SiteArgs,
    /// Port to listen on (0: any free port).
    #[arg(long, env = "CAIR_HUB_PORT", default_value_t = 5000)]
    port: u16,
    /// More ports, comma-separated, where a `req_type` 1 gets the reply alone and the rest
    /// comes with `req_type` 2: the 2024 client's port with its shipped `openai = True` (5005).
    #[arg(long, env = "CAIR_HUB_EXTRA_PORTS", value_delimiter = ',')]
    extra_ports: Vec<u16>,
    /// Base URL of the Dialogue Manager.
    #[arg(
        long,
        env = "CAIR_DIALOGUE_MANAGER_URL",
        default_value = "http://127.0.0.1:5001"
    )]
    dialogue_manager_url: String,
    /// Base URL of the Plan Manager.
    #[arg(
        long,
        env = "CAIR_PLAN_MANAGER_URL",
        default_value = "http://127.0.0.1:5002"
    )]
    plan_manager_url: String,
    /// The policy of sessions that name none: N, BH, BS, CH or CS.
    #[arg(long, env = "CAIR_POLICY")]
    policy: Option<String>,
    /// Directory of the session logs (JSON Lines); logging is off when absent.
    #[arg(long, env = "CAIR_SESSION_LOG_DIR")]
    session_log_dir: Option<std::path::PathBuf>,
    /// Timeout of one call to a service behind the Hub, in milliseconds.
    #[arg(long, env = "CAIR_UPSTREAM_TIMEOUT_MS", default_value_t = 10_000)]
    upstream_timeout_ms: u64,
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    service_kit::init_tracing(args.listen.log.log_format);
    let result = async {
        let auth = args.sites.auth.load()?;
        let authenticated = auth.is_some();
        let config = hub::HubConfig {
            dialogue_manager_url: args.dialogue_manager_url,
            plan_manager_url: args.plan_manager_url,
            default_policy: args.policy,
            session_log_dir: args.session_log_dir,
            upstream_timeout: Duration::from_millis(args.upstream_timeout_ms),
            auth,
            retention: args.sites.retention(),
            site_limits: args.sites.site_limits(),
            ..hub::HubConfig::default()
        };
        let state = hub::AppState::new(config)?;
        tokio::spawn(hub::retention(state.clone(), std::future::pending()));
        let listener = args.listen.bind(args.port, authenticated).await?;
        let mut servers = tokio::task::JoinSet::new();
        for port in args.extra_ports {
            let extra = args.listen.bind(port, authenticated).await?;
            servers.spawn(hub::run_with(
                extra,
                state.clone(),
                hub::compat::ReplyMode::ReplyThenRest,
                service_kit::shutdown_signal(),
            ));
        }
        servers.spawn(hub::run(listener, state, service_kit::shutdown_signal()));
        while let Some(served) = servers.join_next().await {
            served??;
        }
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("hub", result)
}
