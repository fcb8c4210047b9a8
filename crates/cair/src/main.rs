//! The `cair` command. Run `cair serve` for the whole server (Hub on port 5000), or
//! `cair --help` for the other subcommands.

use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use policies::PolicyKind;

#[derive(Debug, Parser)]
#[command(
    name = "cair",
    version,
    about = "CAIR-rs: a conversation server for social robots that moderates group conversations"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Starts every service in one process: hub, dialogue manager, plan manager,
    /// registration and audio recorder.
    Serve(Box<ServeArgs>),
    /// Chat with a running server from the terminal, as a Pepper would (typed text stands
    /// in for speech; `NAME: words`, `/register NAME f|m|nb`, `/quit`).
    Client(ClientArgs),
    /// Runs the paper's experiment with simulated groups through the real server, then
    /// analyses it: OUT/sessions/*.jsonl, results.json, table.md, figures/.
    Experiment(cair::experiment::ExperimentArgs),
    /// Analyses session logs (files or directories), simulated or recorded with people; with
    /// `--client-logs DIR` (or a DATA_DIR/client-logs folder beside them) also the robot
    /// client's timings that `cair mic` kept.
    Analyze(AnalyzeCommand),
    /// The microphone-side bridge for the existing robot clients: serves their TCP recorder
    /// (9090), registration (9091) and client log (9092) protocols through the Audio Recorder
    /// and Registration services; audio from `--wav FILE|DIR` or a sound input `--device [NAME]`
    /// (`--list-devices`).
    Mic(mic::MicArgs),
    /// The ontology: check a file.
    Ontology {
        #[command(subcommand)]
        command: OntologyCommand,
    },
    /// Tokens for `--auth FILE`: `cair auth token --site S --name N --scope robot`.
    Auth {
        #[command(subcommand)]
        command: AuthCommand,
    },
    /// A data subject's request: export or delete a site's profiles (and their traces in
    /// the site's session logs) straight from the data directory.
    Profiles {
        #[command(subcommand)]
        command: ProfilesCommand,
    },
}

#[derive(Debug, Subcommand)]
enum AuthCommand {
    /// Prints a new random token (give it to the robot or person) and the `[[site.token]]`
    /// lines for the auth file, which hold only its SHA-256.
    Token {
        /// The site the token belongs to.
        #[arg(long)]
        site: String,
        /// The token's name (who, in the audit log).
        #[arg(long)]
        name: String,
        /// Its scopes: robot, enrol, admin (repeat or comma-separate).
        #[arg(long = "scope", value_delimiter = ',', required = true)]
        scopes: Vec<String>,
    },
}

#[derive(Debug, Subcommand)]
enum ProfilesCommand {
    /// Prints as JSON what the site holds about its profiles (or one): metadata, enrolment
    /// status, audit rows and the session log records that name them.
    Export {
        #[command(flatten)]
        target: ProfileTarget,
    },
    /// Erases the site's profile (`--profile ID`) or every profile of the site (`--all`),
    /// and replaces their ids in the site's session logs by a pseudonym.
    Delete {
        #[command(flatten)]
        target: ProfileTarget,
        /// Every profile of the site (instead of `--profile`).
        #[arg(long, conflicts_with = "profile")]
        all: bool,
    },
}

#[derive(Debug, Args)]
struct ProfileTarget {
    /// The data directory of `cair serve`.
    #[arg(long, env = "CAIR_DATA_DIR", default_value = "data")]
    data_dir: PathBuf,
    /// The site (`local` when the server runs without --auth).
    #[arg(long)]
    site: String,
    /// One profile's id.
    #[arg(long)]
    profile: Option<uuid::Uuid>,
}

#[derive(Debug, Subcommand)]
enum OntologyCommand {
    /// Validates an ontology file (Turtle or RDF/XML) and says what is missing or malformed.
    Check {
        /// The file to check.
        file: PathBuf,
    },
}

#[derive(Debug, Args)]
struct ClientArgs {
    /// The Hub's base URL.
    #[arg(long, env = "CAIR_HUB_URL", default_value = "http://127.0.0.1:5000")]
    hub: String,
    /// The session's language (en-US, it-IT).
    #[arg(long, default_value = "en-US")]
    language: String,
    /// The session's policy (N, BH, BS, CH, CS); the server's default when absent.
    #[arg(long)]
    policy: Option<PolicyKind>,
    /// Seeds the session's random choices.
    #[arg(long)]
    seed: Option<u64>,
    /// Speakers to register before the first line, as NAME:GENDER (e.g. Anna:f).
    #[arg(long = "speaker", value_name = "NAME:GENDER")]
    speakers: Vec<String>,
}

#[derive(Debug, Args)]
#[command(args_override_self = true)]
struct ServeArgs {
    /// A TOML file of these settings, one key per flag without `--` (`hub-port = 5000`,
    /// `no-voice = true`); a flag on the command line overrides the file, the file overrides
    /// the `CAIR_*` environment.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Address every service listens on.
    #[arg(long, env = "CAIR_HOST", default_value = "127.0.0.1")]
    host: String,
    /// Listen on a non-loopback address although no authentication protects the services
    /// (voice profiles and conversation logs are then open to the whole network).
    #[arg(
        long,
        env = "CAIR_INSECURE",
        action = clap::ArgAction::Set,
        num_args = 0..=1,
        require_equals = true,
        default_value_t = false,
        default_missing_value = "true",
        value_name = "BOOL",
        value_parser = clap::builder::BoolishValueParser::new()
    )]
    insecure: bool,
    /// Sites and tokens (`--auth`: the Hub, Registration and the Audio Recorder check them),
    /// and the session logs' retention and caps.
    #[command(flatten)]
    sites: hub::SiteArgs,
    /// TLS on the Hub's ports (the clients' entry point; the other services are in-process).
    #[command(flatten)]
    tls: service_kit::tls::TlsArgs,
    #[command(flatten)]
    log: service_kit::LogArgs,
    /// The Hub's port: the one the robot clients call.
    #[arg(long, env = "CAIR_HUB_PORT", default_value_t = 5000)]
    hub_port: u16,
    /// The Dialogue Manager's port.
    #[arg(long, env = "CAIR_DIALOGUE_MANAGER_PORT", default_value_t = 5001)]
    dialogue_manager_port: u16,
    /// The Plan Manager's port.
    #[arg(long, env = "CAIR_PLAN_MANAGER_PORT", default_value_t = 5002)]
    plan_manager_port: u16,
    /// The Registration service's port.
    #[arg(long, env = "CAIR_REGISTRATION_PORT", default_value_t = 5003)]
    registration_port: u16,
    /// The Audio Recorder's port.
    #[arg(long, env = "CAIR_AUDIO_RECORDER_PORT", default_value_t = 5004)]
    audio_recorder_port: u16,
    /// The policy of sessions that name none: N (neutral), BH/BS (balancing hard/soft),
    /// CH/CS (community hard/soft).
    #[arg(long, env = "CAIR_POLICY", default_value = "N")]
    policy: PolicyKind,
    /// The policy parameters of new sessions: `deployment` (the robot gives up on someone
    /// after 3 unanswered asks) or `paper` (the paper's rules: it never gives up).
    #[arg(long, env = "CAIR_POLICY_PRESET", default_value = "deployment")]
    policy_preset: String,
    /// Where data lives: voice profiles, session logs.
    #[arg(long, env = "CAIR_DATA_DIR", default_value = "data")]
    data_dir: PathBuf,
    /// The ontology file (Turtle or RDF/XML); the shipped one when absent.
    #[arg(long, env = "CAIR_ONTOLOGY")]
    ontology: Option<PathBuf>,
    /// Do not write session logs.
    #[arg(
        long,
        env = "CAIR_NO_SESSION_LOGS",
        action = clap::ArgAction::Set,
        num_args = 0..=1,
        require_equals = true,
        default_value_t = false,
        default_missing_value = "true",
        value_name = "BOOL",
        value_parser = clap::builder::BoolishValueParser::new()
    )]
    no_session_logs: bool,
    /// More ports the Hub answers on (comma-separated; empty for none): the 2024 client
    /// calls 5005 when its shipped `openai = True` is on.
    #[arg(long, env = "CAIR_HUB_EXTRA_PORTS", default_value = "5005")]
    hub_extra_ports: String,
    /// The language of sessions whose client names none (it-IT, en-US, or any spelling of
    /// them). Unset: Italian, until a session's first turns' words clearly say English.
    #[arg(long, env = "CAIR_LANGUAGE")]
    language: Option<dialogue_state::Language>,
    #[command(flatten)]
    llm: dialogue_manager::llm::LlmArgs,
    /// The Audio Recorder's speech-to-text engine and its settings.
    #[command(flatten)]
    stt: speech_to_text::SttConfig,
    /// Start without the voice services (Registration, Audio Recorder): text turns only.
    /// Without it a missing voice model stops `cair serve` with a message naming it.
    #[arg(
        long,
        env = "CAIR_NO_VOICE",
        action = clap::ArgAction::Set,
        num_args = 0..=1,
        require_equals = true,
        default_value_t = false,
        default_missing_value = "true",
        value_name = "BOOL",
        value_parser = clap::builder::BoolishValueParser::new()
    )]
    no_voice: bool,
    /// The voice encoder's weights (default: models/voice-encoder/pretrained.pt).
    #[arg(long, env = "CAIR_VOICE_ENCODER")]
    voice_encoder: Option<PathBuf>,
    /// The speaker identification threshold on the cosine score for clean audio, -1 to 1
    /// (default: the calibrated one); the thresholds for noisier audio move by the same amount.
    #[arg(long, env = "CAIR_IDENTIFY_THRESHOLD", value_parser = registration::cosine_threshold)]
    identify_threshold: Option<f32>,
}

#[derive(Debug, Args)]
#[command(mut_arg("paths", |a| a.required(false).required_unless_present("client_logs")))]
struct AnalyzeCommand {
    #[command(flatten)]
    sessions: cair::experiment::AnalyzeArgs,
    /// A folder of robot client logs kept by `cair mic` (DATA_DIR/client-logs): prints their
    /// timing figures (mean, median, p90 per key). Found by itself when a folder given holds
    /// `client-logs/` or is named so.
    #[arg(long, value_name = "DIR")]
    client_logs: Option<PathBuf>,
}

/// The client log folders to summarise: the one given, else those beside the session logs.
fn client_log_dirs(args: &AnalyzeCommand) -> Vec<PathBuf> {
    if let Some(dir) = &args.client_logs {
        return vec![dir.clone()];
    }
    let mut dirs = Vec::new();
    for path in &args.sessions.paths {
        for candidate in [
            Some(path.join("client-logs")),
            path.parent().map(|p| p.join("client-logs")),
            Some(path.clone()).filter(|p| p.file_name().is_some_and(|n| n == "client-logs")),
        ]
        .into_iter()
        .flatten()
        {
            if candidate.is_dir() && !dirs.contains(&candidate) {
                dirs.push(candidate);
            }
        }
    }
    dirs
}

fn analyze(args: &AnalyzeCommand) -> anyhow::Result<ExitCode> {
    for dir in client_log_dirs(args) {
        let summary = mic::client_log::read_dir(&dir)
            .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
        println!("{}:", dir.display());
        print!("{}", summary.table_markdown());
        for bad in summary.bad_lines.iter().take(10) {
            eprintln!("skipped {bad}");
        }
        println!();
    }
    if !args.sessions.paths.is_empty() {
        cair::experiment::analyze_command(&args.sessions)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let args = match expand_config_file(std::env::args_os().collect()) {
        Ok(args) => args,
        Err(error) => {
            eprintln!("cair: {error}");
            return ExitCode::from(2);
        }
    };
    let cli = Cli::parse_from(args);
    let result = match cli.command {
        Command::Serve(args) => serve(*args),
        Command::Client(args) => client(args),
        Command::Experiment(args) => {
            cair::experiment::experiment_command(&args).map(|()| ExitCode::SUCCESS)
        }
        Command::Analyze(args) => analyze(&args),
        Command::Mic(args) => mic::mic_command(args).map(|()| ExitCode::SUCCESS),
        Command::Ontology {
            command: OntologyCommand::Check { file },
        } => check_ontology(&file),
        Command::Auth {
            command: AuthCommand::Token { site, name, scopes },
        } => auth_token(&site, &name, &scopes),
        Command::Profiles { command } => profiles(command),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("cair: {}", service_kit::error_text(error.as_ref()));
            ExitCode::FAILURE
        }
    }
}

/// `cair serve --config FILE`: the file's settings put before the command line's.
fn expand_config_file(args: Vec<std::ffi::OsString>) -> Result<Vec<std::ffi::OsString>, String> {
    let command = <Cli as clap::CommandFactory>::command();
    let known: Vec<&str> = command
        .find_subcommand("serve")
        .map(|serve| serve.get_arguments().filter_map(|a| a.get_long()).collect())
        .unwrap_or_default();
    cair::config_file::expand_serve_args(args, &known)
}

fn auth_token(site: &str, name: &str, scopes: &[String]) -> anyhow::Result<ExitCode> {
    if !service_kit::auth::valid_site_name(site) {
        anyhow::bail!("--site {site:?} is not a site name (1-64 of a-z, 0-9, '-', '_')");
    }
    for scope in scopes {
        if !["robot", "enrol", "admin"].contains(&scope.as_str()) {
            anyhow::bail!("--scope {scope:?} is not robot, enrol or admin");
        }
    }
    let token = service_kit::auth::new_token();
    let lines = format!(
        "[[site]]\nname = {site:?}\n\n[[site.token]]\nname = {name:?}\nsha256 = \"{}\"\nscopes = {scopes:?}\n",
        service_kit::auth::hash_token(&token)
    );
    // Checked as the server will read it.
    service_kit::auth::Auth::parse(&lines, "the printed lines")?;
    eprintln!("token (shown once; the file keeps only its hash):");
    println!("{token}");
    eprintln!("\nfor the auth file (add the [[site.token]] part under an existing [[site]]):\n");
    eprint!("{lines}");
    Ok(ExitCode::SUCCESS)
}

fn profiles(command: ProfilesCommand) -> anyhow::Result<ExitCode> {
    match command {
        ProfilesCommand::Export { target } => {
            let export = cair::profiles::export(&target.data_dir, &target.site, target.profile)?;
            println!("{}", serde_json::to_string_pretty(&export)?);
        }
        ProfilesCommand::Delete { target, all } => {
            if target.profile.is_none() && !all {
                anyhow::bail!(
                    "name the profile (--profile ID) or every profile of the site (--all)"
                );
            }
            let done = cair::profiles::delete(&target.data_dir, &target.site, target.profile)?;
            println!(
                "erased {} profile(s) of site {}; {} session log(s) pseudonymised",
                done.profiles, target.site, done.logs_rewritten
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn serve(args: ServeArgs) -> anyhow::Result<ExitCode> {
    // Read into the command line before parsing (`expand_config_file`); declared for --help.
    let _ = args.config;
    service_kit::init_tracing(args.log.log_format);
    let auth = args.sites.auth.load()?;
    service_kit::protect::check_bind(&args.host, auth.is_some(), args.insecure)
        .map_err(anyhow::Error::msg)?;
    let config = cair::system::SystemConfig {
        host: args.host,
        hub_port: args.hub_port,
        dialogue_manager_port: args.dialogue_manager_port,
        plan_manager_port: args.plan_manager_port,
        registration_port: args.registration_port,
        audio_recorder_port: args.audio_recorder_port,
        policy: args.policy,
        policy_config: policies::PolicyConfig::preset(&args.policy_preset)?,
        data_dir: args.data_dir,
        ontology: args.ontology,
        session_logs: !args.no_session_logs,
        hub_extra_ports: args
            .hub_extra_ports
            .split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| {
                p.parse::<u16>().map_err(|_| {
                    anyhow::anyhow!("--hub-extra-ports: {p:?} is not a port (0-65535)")
                })
            })
            .collect::<anyhow::Result<Vec<u16>>>()?,
        language: args.language,
        llm: args.llm.config().map_err(anyhow::Error::msg)?,
        stt: args.stt,
        auth,
        retention: args.sites.retention(),
        site_limits: args.sites.site_limits(),
        hub_tls: args.tls,
        voice: if args.no_voice {
            cair::system::VoiceServices::Off
        } else {
            cair::system::VoiceServices::Required
        },
        voice_encoder: args.voice_encoder,
        identify_threshold: args.identify_threshold,
    };
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let system = cair::system::start(config).await?;
        system.run_until(service_kit::shutdown_signal()).await
    })?;
    Ok(ExitCode::SUCCESS)
}

fn client(args: ClientArgs) -> anyhow::Result<ExitCode> {
    let config = pepper_client::ClientConfig {
        language: args.language,
        policy: args.policy.map(|p| p.code().to_owned()),
        seed: args.seed,
        ..pepper_client::ClientConfig::new(args.hub)
    };
    // Registrations given as flags run as the first typed lines.
    let mut preamble = String::new();
    for speaker in &args.speakers {
        let (name, gender) = speaker.split_once(':').ok_or_else(|| {
            anyhow::anyhow!("--speaker {speaker:?}: use NAME:GENDER, e.g. Anna:f")
        })?;
        preamble.push_str(&format!("/register {name} {gender}\n"));
    }
    let stdin = std::io::stdin();
    let input = std::io::Cursor::new(preamble).chain(stdin.lock());
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(cair::client::run(config, input, std::io::stdout()))?;
    Ok(ExitCode::SUCCESS)
}

fn check_ontology(file: &std::path::Path) -> anyhow::Result<ExitCode> {
    let report = ontology::check_path(file)?;
    println!("{}:\n{report}", file.display());
    Ok(if report.is_ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn serve_args(args: &[&str]) -> ServeArgs {
        let args = args.iter().map(std::ffi::OsString::from).collect();
        let cli = Cli::try_parse_from(expand_config_file(args).unwrap()).unwrap();
        match cli.command {
            Command::Serve(args) => *args,
            other => panic!("not serve: {other:?}"),
        }
    }

    #[test]
    fn the_command_line_overrides_the_config_file() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("cair.toml");
        std::fs::write(
            &file,
            "policy = \"BS\"\nhub-port = 5100\nhub-extra-ports = [5005, 5006]\n",
        )
        .unwrap();
        let path = file.to_str().unwrap();
        let args = serve_args(&["cair", "serve", "--config", path, "--policy", "CS"]);
        assert_eq!(args.policy, PolicyKind::CommunitySoft);
        assert_eq!(
            args.hub_port, 5100,
            "the file's value where the command line is silent"
        );
        assert_eq!(args.hub_extra_ports, "5005,5006");
        let args = serve_args(&["cair", "serve", "--config", path]);
        assert_eq!(args.policy, PolicyKind::BalancingSoft);
    }
}
