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
    /// Address to listen on; loopback by default, because only the Hub calls this service.
    #[arg(long, env = "CAIR_HOST", default_value = "127.0.0.1")]
    host: String,
    /// Optional TLS on this service's port.
    #[command(flatten)]
    tls: service_kit::tls::TlsArgs,
    #[command(flatten)]
    log: service_kit::LogArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let config = Config::parse();
    service_kit::init_tracing(config.log.log_format);
    // The request files are checked before serving: a broken one names its file and line.
    if let Err(e) = plan_manager::Recognizer::shipped() {
        tracing::error!(error = %e, "cannot load the request rules");
        return ExitCode::FAILURE;
    }
    let state = plan_manager::AppState::new();
    let listener = match tokio::net::TcpListener::bind((config.host.as_str(), config.port)).await {
        Ok(listener) => listener,
        Err(e) => {
            tracing::error!(host = %config.host, port = config.port, error = %e, "cannot bind");
            return ExitCode::FAILURE;
        }
    };
    match listener.local_addr() {
        Ok(addr) => tracing::info!(%addr, "plan-manager listening"),
        Err(e) => tracing::warn!(error = %e, "listening, address unknown"),
    }
    let listener = match config.tls.acceptor() {
        Ok(tls) => service_kit::Listener::new(listener, tls),
        Err(e) => {
            tracing::error!(error = %e, "cannot set up TLS");
            return ExitCode::FAILURE;
        }
    };
    match plan_manager::run(listener, state, service_kit::shutdown_signal()).await {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!(error = %e, "server failed");
            ExitCode::FAILURE
        }
    }
}
