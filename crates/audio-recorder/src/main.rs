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
    /// The sites and their tokens (TOML, see `cair auth token`); every call then needs a token.
    #[arg(long, env = "CAIR_AUTH_FILE")]
    auth: Option<std::path::PathBuf>,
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
    /// Language of requests that name none: it-IT, en-US, or auto (whichever of the two is
    /// spoken, English where the engine cannot tell).
    #[arg(
        long,
        env = "CAIR_RECORDER_LANGUAGE",
        default_value = "auto",
        value_parser = speech_to_text::LanguageChoice::cli_parser(speech_to_text::Language::En)
    )]
    language: speech_to_text::LanguageChoice,
    /// Speech-to-text engine settings.
    #[command(flatten)]
    stt: speech_to_text::SttConfig,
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
    let result = async {
        let engine = speech_to_text::build_engine(&args.stt)?;
        let auth = match &args.auth {
            Some(path) => Some(Arc::new(service_kit::auth::Auth::load(path)?)),
            None => None,
        };
        service_kit::protect::check_bind(&args.host, auth.is_some(), args.insecure)
            .map_err(anyhow::Error::msg)?;
        let config = audio_recorder::RecorderConfig {
            registration_url: args.registration_url,
            default_language: args.language,
            auth,
            ..audio_recorder::RecorderConfig::default()
        };
        let state = audio_recorder::AppState::new(config, Arc::from(engine))?;
        let listener = service_kit::bind(&args.host, args.port, &args.tls).await?;
        audio_recorder::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("audio-recorder", result)
}
