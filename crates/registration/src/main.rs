//! The Registration service as its own process. Run: `cargo run -p registration -- --port 5003`;
//! see `--help`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// The Registration service's configuration.
#[derive(Debug, Parser)]
#[command(
    version,
    about = "CAIR-rs Registration: voice profiles, enrollment and identification"
)]
struct Args {
    /// Address to listen on.
    #[arg(long, env = "CAIR_HOST", default_value = "127.0.0.1")]
    host: String,
    /// Listen on a non-loopback address although no authentication protects the service.
    #[arg(long, env = "CAIR_INSECURE")]
    insecure: bool,
    /// The sites and their tokens (TOML, see `cair auth token`); every call then needs a token.
    #[arg(long, env = "CAIR_AUTH_FILE")]
    auth: Option<PathBuf>,
    /// Port to listen on (0: any free port).
    #[arg(long, env = "CAIR_REGISTRATION_PORT", default_value_t = 5003)]
    port: u16,
    /// Directory of registration.sqlite3.
    #[arg(long, env = "CAIR_DATA_DIR", default_value = "data")]
    data_dir: PathBuf,
    /// Voice encoder weights (default: models/voice-encoder/pretrained.pt).
    #[arg(long, env = "CAIR_VOICE_ENCODER")]
    voice_encoder: Option<PathBuf>,
    /// Identification threshold on the cosine score (default: the calibrated one).
    #[arg(long, env = "CAIR_IDENTIFY_THRESHOLD")]
    threshold: Option<f32>,
    /// Optional TLS on this service's port.
    #[command(flatten)]
    tls: service_kit::tls::TlsArgs,
    #[command(flatten)]
    log: service_kit::LogArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    service_kit::init_tracing(args.log.log_format);
    let mut config = registration::RegistrationConfig::new(args.data_dir);
    config.model_path = args.voice_encoder;
    if let Some(t) = args.threshold {
        config.identifier.threshold = t;
    }
    let result = async {
        if let Some(path) = &args.auth {
            config.auth = Some(std::sync::Arc::new(service_kit::auth::Auth::load(path)?));
        }
        service_kit::protect::check_bind(&args.host, config.auth.is_some(), args.insecure)
            .map_err(anyhow::Error::msg)?;
        let state = registration::AppState::new(config)?;
        let listener = service_kit::bind(&args.host, args.port, &args.tls).await?;
        registration::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("registration", result)
}
