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
    #[command(flatten)]
    auth: service_kit::auth::AuthArgs,
    #[command(flatten)]
    listen: service_kit::ListenArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    service_kit::init_tracing(args.listen.log.log_format);
    let result = async {
        let auth = args.auth.load()?;
        let authenticated = auth.is_some();
        args.listen.check(authenticated)?;
        let engine = speech_to_text::build_engine(&args.stt)?;
        let config = audio_recorder::RecorderConfig {
            registration_url: args.registration_url,
            default_language: args.language,
            auth,
            ..audio_recorder::RecorderConfig::default()
        };
        let state = audio_recorder::AppState::new(config, Arc::from(engine))?;
        let listener = args.listen.bind(args.port, authenticated).await?;
        audio_recorder::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("audio-recorder", result)
}
