//! The Plan Manager service. Run: `cargo run -p plan-manager -- --port 5002`
//! (or set `CAIR_PLAN_MANAGER_PORT` / `CAIR_HOST`).

use std::process::ExitCode;

use clap::Parser;

/// Configuration, from flags or the environment.
#[derive(Debug, Parser)]
#[command(
    name = "plan-manager",
    version,
    about = "CAIR-rs Plan Manager: recognises requests for robot actions"
)]
struct Config {
    /// Port to listen on; 0 picks a free one.
    #[arg(long, env = "CAIR_PLAN_MANAGER_PORT", default_value_t = 5002)]
    port: u16,
    #[command(flatten)]
    listen: service_kit::ListenArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let config = Config::parse();
    service_kit::init_tracing(config.listen.log.log_format);
    let result = async {
        // The request files are checked before serving: a broken one names its file and line.
        plan_manager::Recognizer::shipped()?;
        // No tokens here: beyond loopback only with --insecure (the Hub is its one client).
        let listener = config.listen.bind(config.port, false).await?;
        tracing::info!(addr = %listener.local_addr()?, "plan-manager listening");
        plan_manager::run(
            listener,
            plan_manager::AppState::new(),
            service_kit::shutdown_signal(),
        )
        .await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("plan-manager", result)
}
