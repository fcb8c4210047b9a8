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
    /// Port to listen on (0: any free port).
    #[arg(long, env = "CAIR_REGISTRATION_PORT", default_value_t = 5003)]
    port: u16,
    /// Directory of registration.sqlite3.
    #[arg(long, env = "CAIR_DATA_DIR", default_value = "data")]
    data_dir: PathBuf,
    /// Voice encoder weights (default: models/voice-encoder/pretrained.pt).
    #[arg(long, env = "CAIR_VOICE_ENCODER")]
    voice_encoder: Option<PathBuf>,
    /// Identification threshold on the cosine score for clean audio, -1 to 1 (default: the
    /// calibrated one); the thresholds for noisier audio move by the same amount.
    #[arg(long, env = "CAIR_IDENTIFY_THRESHOLD", value_parser = registration::cosine_threshold)]
    threshold: Option<f32>,
    #[command(flatten)]
    auth: service_kit::auth::AuthArgs,
    #[command(flatten)]
    listen: service_kit::ListenArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    service_kit::init_tracing(args.listen.log.log_format);
    let mut config = registration::RegistrationConfig::new(args.data_dir);
    config.model_path = args.voice_encoder;
    if let Some(t) = args.threshold {
        config.identifier = config.identifier.with_threshold(t);
    }
    let result = async {
        config.auth = args.auth.load()?;
        let authenticated = config.auth.is_some();
        args.listen.check(authenticated)?;
        let state = registration::AppState::new(config)?;
        let listener = args.listen.bind(args.port, authenticated).await?;
        registration::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("registration", result)
}
