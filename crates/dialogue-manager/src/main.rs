//! The Dialogue Manager as its own process. Run: `cargo run -p dialogue-manager`; see `--help`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use clap::Parser;
use ontology::Ontology;
use policies::{PolicyConfig, PolicyKind};

/// The Dialogue Manager's configuration.
#[derive(Debug, Parser)]
#[command(version, about = "CAIR-rs Dialogue Manager")]
struct Args {
    /// Port to listen on (0: any free port).
    #[arg(long, env = "CAIR_DIALOGUE_MANAGER_PORT", default_value_t = 5001)]
    port: u16,
    /// The policy of sessions that name none: N, BH, BS, CH or CS.
    #[arg(long, env = "CAIR_POLICY", default_value = "N")]
    policy: PolicyKind,
    /// The policy parameters every new session starts with (stored in its dialogue
    /// state): `deployment` (gives up after 3 unanswered asks) or `paper` (never gives up).
    #[arg(long, env = "CAIR_POLICY_PRESET", default_value = "deployment")]
    policy_preset: String,
    /// The ontology file (Turtle or RDF/XML); the shipped one when absent.
    #[arg(long, env = "CAIR_ONTOLOGY")]
    ontology: Option<PathBuf>,
    #[command(flatten)]
    llm: dialogue_manager::llm::LlmArgs,
    #[command(flatten)]
    listen: service_kit::ListenArgs,
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    service_kit::init_tracing(args.listen.log.log_format);
    let result = async {
        let ontology = match &args.ontology {
            Some(path) => Ontology::from_path(path)
                .with_context(|| format!("loading the ontology {}", path.display()))?,
            None => Ontology::shipped().context("loading the shipped ontology")?,
        };
        let engine = dialogue_manager::DialogueEngine::new(
            Arc::new(ontology),
            args.policy,
            PolicyConfig::preset(&args.policy_preset)?,
        )?;
        let llm = match args.llm.config().map_err(anyhow::Error::msg)? {
            Some(config) => Some(Arc::new(dialogue_manager::LlmClient::new(config)?)),
            None => None,
        };
        let state = dialogue_manager::AppState {
            engine: Arc::new(engine),
            llm,
        };
        // No tokens here: beyond loopback only with --insecure (the Hub is its one client).
        let listener = args.listen.bind(args.port, false).await?;
        dialogue_manager::run(listener, state, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    }
    .await;
    service_kit::exit_code("dialogue-manager", result)
}
