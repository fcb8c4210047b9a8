//! The Audio Recorder service as its own process. Run: `cargo run -p audio-recorder -- --port
//! 5004`; see `--help`.

use std::process::ExitCode;
use std::sync::Arc;

use clap::Parser;

/// The Audio Recorder's configuration.
#[derive(Debug, Parser)]
#[command(
    version,
    about = "CAIR-rs Audio Recorder: turn segmentation, speech-to-text and speaker identification"
)]
struct Args {
    /// Address to listen on.
    #[arg(long, env = "CAIR_HOST", default_value = "127.0.0.1")]
    host: String,
    /// Listen on a non-loopback address although no authentication protects the service.
    #[arg(long, env = "CAIR_INSECURE")]
    insecure: bool,
    /// Port to listen on (0: any free port).
    #[arg(long, env = "CAIR_AUDIO_RECORDER_PORT", default_value_t = 5004)]
    port: u16,
    /// Base URL of the Registration service.
    #[arg(
        long,
        env = "CAIR_REGISTRATION_URL",
        default_value = "http://127.0.0.1:5003"
    )]
    registration_url: String,
    /// Data directory (unused by the recorder, accepted so every service takes the same flags).
    #[arg(long, env = "CAIR_DATA_DIR")]
    data_dir: Option<std::path::PathBuf>,
    /// Speech-to-text engine settings.
    #[command(flatten)]
    stt: speech_to_text::SttConfig,
}

#[tokio::main]
async fn main() -> ExitCode {
    service_kit::init_tracing();
    let args = Args::parse();
    let result = async {
        let engine = speech_to_text::build_engine(&args.stt)?;
        let config = audio_recorder::RecorderConfig {
            registration_url: args.registration_url,
            ..audio_recorder::RecorderConfig::default()
        };
        let state = audio_recorder::AppState::new(config, Arc::from(engine))?;
        service_kit::protect::check_bind(&args.host, args.insecure).map_err(anyhow::Error::msg)?;
        let listener = tokio::net::TcpListener::bind((args.host.as_str(), args.port)).await?;
        audio_recorder::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("audio-recorder: {error:#}");
            ExitCode::FAILURE
        }
    }
}
