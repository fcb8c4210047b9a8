//! The speech-to-text server: one machine's engine (offline Whisper by default) behind OpenAI's
//! `POST /v1/audio/transcriptions`, for Audio Recorders started with `--stt-engine http
//! --stt-http-url http://HOST:5010/v1`. Run: `cargo run --release -p stt-server -- --port 5010`.

use std::process::ExitCode;
use std::sync::Arc;

use clap::Parser;

/// Configuration, from flags or the environment.
#[derive(Debug, Parser)]
#[command(
    name = "stt-server",
    version,
    about = "CAIR-rs speech-to-text server: an OpenAI-compatible transcription endpoint"
)]
struct Config {
    /// Port to listen on; 0 picks a free one.
    #[arg(long, env = "CAIR_STT_SERVER_PORT", default_value_t = 5010)]
    port: u16,
    /// The engine and its settings.
    #[command(flatten)]
    stt: speech_to_text::SttConfig,
    #[command(flatten)]
    listen: service_kit::ListenArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let config = Config::parse();
    service_kit::init_tracing(config.listen.log.log_format);
    let result = async {
        config.listen.check(false)?;
        // The model is loaded before the port opens: a missing one fails here, naming its file.
        let engine: Arc<dyn speech_to_text::SpeechToText> =
            Arc::from(speech_to_text::build_engine(&config.stt)?);
        let listener = config.listen.bind(config.port, false).await?;
        let addr = listener.local_addr()?;
        tracing::info!(%addr, engine = engine.name(), "stt-server listening");
        let router = stt_server::openai_compatible_router(engine);
        service_kit::serve(listener, router, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("stt-server", result)
}
