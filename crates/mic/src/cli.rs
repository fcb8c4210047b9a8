//! `cair mic`: arguments and the command.

use std::path::PathBuf;
use std::sync::Arc;

use tokio::net::TcpListener;

use crate::{
    AudioSource, Bridge, ClientProtocol, Language, LanguageChoice, Listeners, MicConfig, run,
};

/// `cair mic` arguments.
#[derive(Debug, clap::Args)]
pub struct MicArgs {
    #[command(flatten)]
    pub log: service_kit::LogArgs,
    /// Address the three TCP ports listen on (the robot connects to it).
    #[arg(long, env = "CAIR_MIC_HOST", default_value = "0.0.0.0")]
    pub host: String,
    /// The recorder protocol's port.
    #[arg(long, env = "CAIR_MIC_RECORDER_PORT", default_value_t = 9090)]
    pub recorder_port: u16,
    /// The registration protocol's port.
    #[arg(long, env = "CAIR_MIC_REGISTRATION_PORT", default_value_t = 9091)]
    pub registration_port: u16,
    /// The client log service's port (the 2024 client stops when nothing listens there).
    #[arg(long, env = "CAIR_MIC_CLIENT_LOG_PORT", default_value_t = 9092)]
    pub client_log_port: u16,
    /// Which robot client's recorder exchange to speak: 2024 (`user finished talking`, `ack`,
    /// then the XML) or 2023 (the XML directly).
    #[arg(long, env = "CAIR_MIC_CLIENT_PROTOCOL", value_enum, default_value_t = ClientProtocol::Y2024)]
    pub client_protocol: ClientProtocol,
    /// Speech-to-text language of the turns and of the registration answers: it-IT, en-US, or
    /// auto (whichever of the two is spoken; Italian where it cannot be told).
    #[arg(long, env = "CAIR_MIC_LANGUAGE", default_value = "auto", value_parser = LanguageChoice::cli_parser(Language::It))]
    pub language: LanguageChoice,
    /// Base URL of the Audio Recorder.
    #[arg(
        long,
        env = "CAIR_AUDIO_RECORDER_URL",
        default_value = "http://127.0.0.1:5004"
    )]
    pub audio_recorder_url: String,
    /// Base URL of the Registration service.
    #[arg(
        long,
        env = "CAIR_REGISTRATION_URL",
        default_value = "http://127.0.0.1:5003"
    )]
    pub registration_url: String,
    /// The robot client's logs (port 9092) are kept in DATA_DIR/client-logs/.
    #[arg(long, env = "CAIR_DATA_DIR", default_value = "data")]
    pub data_dir: PathBuf,
    /// The largest client log file, in bytes.
    #[arg(long, default_value_t = 16 << 20)]
    pub max_client_log_bytes: u64,
    /// Audio from a WAV file (one turn per request) or a directory of WAVs (one file per
    /// request) instead of a sound device.
    #[arg(long, value_name = "FILE|DIR")]
    pub wav: Option<PathBuf>,
    /// Record from a sound input device: `--device` alone takes the default one, `--device
    /// NAME` the first whose name contains NAME (see --list-devices). Needs the `microphone`
    /// cargo feature.
    #[arg(long, value_name = "NAME", num_args = 0..=1, default_missing_value = "", conflicts_with = "wav")]
    pub device: Option<String>,
    /// Lists the sound input devices and exits.
    #[arg(long)]
    pub list_devices: bool,
    /// Seconds recorded per enrollment round.
    #[arg(long, default_value_t = 25.0)]
    pub enrollment_seconds: f64,
    /// Enrollment rounds before giving up with `enrollment_incomplete`.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=20))]
    pub enrollment_rounds: u16,
    /// Extra Audio Recorder query, e.g. `threshold=40&turn_end_silence=2`.
    #[arg(long, default_value = "")]
    pub recorder_query: String,
    /// How much faster than real time WAV files are streamed.
    #[arg(long, default_value_t = 20.0)]
    pub wav_speed: f64,
    /// Serve only connections from this address (the robot's; repeatable, or comma-separated in
    /// the variable). Default: any address, as the robot protocol has no authentication.
    #[arg(
        long = "allow-peer",
        value_name = "IP",
        env = "CAIR_MIC_ALLOW_PEERS",
        value_delimiter = ','
    )]
    pub allow_peers: Vec<std::net::IpAddr>,
}

#[cfg(feature = "microphone")]
fn device_source(args: &MicArgs) -> anyhow::Result<Option<AudioSource>> {
    if args.list_devices {
        for name in crate::device::input_device_names().map_err(anyhow::Error::msg)? {
            println!("{name}");
        }
        return Ok(None);
    }
    Ok(args.device.as_ref().map(|name| {
        AudioSource::Device(crate::device::Device::new(
            (!name.is_empty()).then(|| name.clone()),
        ))
    }))
}

#[cfg(not(feature = "microphone"))]
fn device_source(args: &MicArgs) -> anyhow::Result<Option<AudioSource>> {
    if args.list_devices || args.device.is_some() {
        anyhow::bail!(
            "this cair was built without its `microphone` feature (on by default; it needs libasound2-dev, scripts/setup/microphone.sh): rebuild with it or use --wav"
        );
    }
    Ok(None)
}

/// Runs `cair mic` until Ctrl-C or SIGTERM.
pub fn mic_command(args: MicArgs) -> anyhow::Result<()> {
    service_kit::init_tracing(args.log.log_format);
    let source = match &args.wav {
        Some(path) => AudioSource::from_path(path)?,
        None => match device_source(&args)? {
            Some(source) => source,
            None if args.list_devices => return Ok(()),
            None => {
                anyhow::bail!("say where the audio comes from: --wav FILE|DIR or --device [NAME]")
            }
        },
    };
    let config = MicConfig {
        audio_recorder_url: args.audio_recorder_url,
        registration_url: args.registration_url,
        client_protocol: args.client_protocol,
        language: args.language,
        enrollment_seconds: args.enrollment_seconds,
        enrollment_rounds: usize::from(args.enrollment_rounds),
        recorder_query: args.recorder_query,
        wav_speed: args.wav_speed,
        client_log_dir: Some(args.data_dir.join("client-logs")),
        max_client_log_bytes: args.max_client_log_bytes,
        allowed_peers: args.allow_peers,
        ..MicConfig::default()
    };
    let bridge = Arc::new(Bridge::new(config, source)?);
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let host = args.host.as_str();
        let listeners = Listeners {
            recorder: TcpListener::bind((host, args.recorder_port)).await?,
            registration: TcpListener::bind((host, args.registration_port)).await?,
            client_log: TcpListener::bind((host, args.client_log_port)).await?,
        };
        run(bridge, listeners, service_kit::shutdown_signal()).await?;
        anyhow::Ok(())
    })
}
