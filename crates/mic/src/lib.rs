//! `cair mic`: the microphone-side bridge that lets the existing robot clients run unchanged.
//!
//! The original CAIR ran small TCP socket programs next to the microphone; this crate serves
//! their three protocols and does the work through our HTTP services (the two recorder
//! protocols side by side are in `docs/protocol-sockets.md`):
//! - **recorder** ([`recorder`], port 9090): the client sends its `sentence_type`; the bridge
//!   records one turn, has the Audio Recorder cut, transcribe and identify it (WebSocket
//!   `GET /stream`), and answers the turn XML (`<response>...</response>`). With the 2024
//!   client (default, [`ClientProtocol::Y2024`]) it first sends `user finished talking` as
//!   soon as the turn's final silence is seen and waits for the client's `ack`; the 2023 client
//!   gets the XML directly. A turn without words is not answered: the bridge keeps listening.
//! - **registration** ([`registration`], port 9091): `new_profile_id`, `new_profile_name`,
//!   `new_profile_gender`, `new_profile_age`, `new_profile_enrollment`, each answered with at
//!   most 256 bytes (the client's `recv(256)`); `enrollment_completed` only once the
//!   Registration service says the profile holds enough speech.
//! - **client log** ([`log_service`], port 9092): the 2024 client's `d#key:value` timing lines,
//!   kept as JSON Lines under `<data-dir>/client-logs/` ([`client_log`]), one file per
//!   connection, read back by `cair analyze --client-logs`.
//!
//! # Framing
//!
//! The robot exchanges short UTF-8 strings with one `send` and one `recv` each, with no
//! delimiter or length prefix. The bridge reads one command per read of at most
//! [`MAX_COMMAND_BYTES`] bytes (trimmed of whitespace and NULs; a read that is a strict prefix
//! of a known registration command waits briefly for the rest) and answers with one write of
//! UTF-8 text, never empty. Input that is not a command (binary, control characters, too long)
//! is logged and the connection closed; every listener keeps accepting.
//!
//! # Audio
//!
//! `--wav FILE`: each request consumes the next turn of the file (the Audio Recorder says where
//! the turn ended; the next request starts there); enrollment takes the next
//! `--enrollment-seconds`. `--wav DIR`: each request (turn or enrollment round) consumes the
//! next `.wav` file of the directory, in name order. When the audio is used up the bridge closes
//! the client's connection (there is nothing more to hear). Files are streamed at `--wav-speed`
//! times real time (default 20). `--device [NAME]` records from a sound input (the default one,
//! or the first whose ALSA name or description contains NAME; `--list-devices` lists them): cpal
//! on ALSA, the default cargo feature `microphone` (`libasound2-dev`, `scripts/setup/microphone.sh`).
//! The tests play a WAV through a virtual ALSA capture device (the `file` plugin's `infile`), so
//! no sound hardware is needed.

pub mod audio;
pub mod cli;
pub mod client_log;
#[cfg(feature = "microphone")]
pub mod device;
pub mod log_service;
pub mod recorder;
pub mod registration;
mod slots;
pub mod words;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

pub use audio::{AudioSource, Bridge, Enrollment, RecordedTurn};
pub use cli::{MicArgs, mic_command};
pub use dialogue_state::LanguageChoice;
pub use slots::Slot;
pub use words::{Gender, Language, age_from_words, gender_from_words};

/// The most bytes one command read takes (the original clients' `recv(1024)`).
pub const MAX_COMMAND_BYTES: usize = 1024;
/// Connections served at once per port (one robot needs one each), so idle or stuck clients
/// cannot use up the file descriptors; at the cap the connection silent the longest (its client
/// never sent anything) is closed to make room, or the newcomer when there is none such.
pub const MAX_CONNECTIONS_PER_PORT: usize = 32;

/// Why the bridge failed.
#[derive(Debug, thiserror::Error)]
pub enum MicError {
    /// A WAV source could not be read.
    #[error("cannot read audio {path}: {reason}")]
    Source {
        /// The file or directory.
        path: String,
        /// What failed.
        reason: String,
    },
    /// One of our services failed or answered an error.
    #[error("{service}: {detail}")]
    Service {
        /// Which service.
        service: &'static str,
        /// What happened.
        detail: String,
    },
    /// The client sent something that is not part of the protocol.
    #[error("bad input from the client: {0}")]
    BadInput(String),
    /// The client did not answer in time.
    #[error("the client did not answer within {0:?}")]
    Timeout(Duration),
    /// The client's connection failed.
    #[error("client connection: {0}")]
    Io(#[from] std::io::Error),
}

pub(crate) fn service(service: &'static str, detail: impl ToString) -> MicError {
    MicError::Service {
        service,
        detail: detail.to_string(),
    }
}

/// Which robot client's recorder exchange the bridge speaks on port 9090.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ClientProtocol {
    /// The 2023 client: `sentence_type` → turn XML.
    #[value(name = "2023")]
    Y2023,
    /// The 2024 client (lucregrassi/cair-client-naoqi-2.5, `CAIRclient_multiparty`):
    /// `sentence_type` → `user finished talking` → `ack` → turn XML.
    #[default]
    #[value(name = "2024")]
    Y2024,
}

/// The bridge's settings.
#[derive(Debug, Clone)]
pub struct MicConfig {
    /// Base URL of the Audio Recorder (`http://127.0.0.1:5004`).
    pub audio_recorder_url: String,
    /// Base URL of the Registration service (`http://127.0.0.1:5003`).
    pub registration_url: String,
    /// The recorder exchange on port 9090.
    pub client_protocol: ClientProtocol,
    /// The speech-to-text language; under detection, the registration answers are in the
    /// language each answer was heard in.
    pub language: LanguageChoice,
    /// Seconds recorded per enrollment round.
    pub enrollment_seconds: f64,
    /// Enrollment rounds before answering `enrollment_incomplete`.
    pub enrollment_rounds: usize,
    /// Extra query of the Audio Recorder (`threshold=40&turn_end_silence=2`, ...), without `?`.
    pub recorder_query: String,
    /// How much faster than real time WAV files are streamed.
    pub wav_speed: f64,
    /// Where the client logs (port 9092) are kept; `None` keeps none (they are still read).
    pub client_log_dir: Option<PathBuf>,
    /// The largest client log file; later records are dropped (and said so in the logs).
    pub max_client_log_bytes: u64,
    /// How long the 2024 client may take to answer `user finished talking` with its `ack`.
    pub ack_timeout: Duration,
    /// How long a registration client may stay silent between commands.
    pub registration_idle_timeout: Duration,
    /// The only addresses served (the robot's); empty serves any. The robot protocol has no
    /// authentication, and 32 idle connections from anyone would fill a port's slots.
    pub allowed_peers: Vec<std::net::IpAddr>,
}

impl Default for MicConfig {
    fn default() -> Self {
        Self {
            audio_recorder_url: "http://127.0.0.1:5004".into(),
            registration_url: "http://127.0.0.1:5003".into(),
            client_protocol: ClientProtocol::Y2024,
            language: LanguageChoice::Detect {
                fallback: Language::It,
            },
            enrollment_seconds: 25.0,
            enrollment_rounds: 4,
            recorder_query: String::new(),
            wav_speed: 20.0,
            client_log_dir: None,
            max_client_log_bytes: 16 << 20,
            ack_timeout: Duration::from_secs(120),
            registration_idle_timeout: Duration::from_secs(600),
            allowed_peers: Vec::new(),
        }
    }
}

/// One read of the client: `None` when it closed the connection, else the raw bytes.
pub(crate) async fn read_some(stream: &mut TcpStream) -> Result<Option<Vec<u8>>, MicError> {
    let mut buf = [0u8; MAX_COMMAND_BYTES];
    let n = stream.read(&mut buf).await?;
    Ok((n > 0).then(|| buf[..n].to_vec()))
}

/// The bytes as a command: UTF-8, trimmed of whitespace and NULs, printable.
pub(crate) fn command_text(bytes: &[u8]) -> Result<String, MicError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| MicError::BadInput(format!("{} bytes that are not UTF-8", bytes.len())))?;
    let text = text.trim_matches(|c: char| c.is_whitespace() || c == '\0');
    if text.chars().any(char::is_control) {
        return Err(MicError::BadInput(format!(
            "control characters in {:?}",
            text.chars().take(40).collect::<String>()
        )));
    }
    Ok(text.to_owned())
}

/// What a connection closed to make room for a newcomer ([`Slot::waiting_for_client`]) read: nothing,
/// as if the client had closed it.
pub(crate) fn closed_to_make_room<T>() -> Result<Option<T>, MicError> {
    tracing::warn!(
        "connection whose client never spoke, the longest waiting at the cap; closed to make room for a new one"
    );
    Ok(None)
}

pub(crate) async fn send(stream: &mut TcpStream, text: &str) -> Result<(), MicError> {
    stream.write_all(text.as_bytes()).await?;
    stream.flush().await?;
    Ok(())
}

/// The three listeners.
pub struct Listeners {
    /// Port 9090.
    pub recorder: TcpListener,
    /// Port 9091.
    pub registration: TcpListener,
    /// Port 9092 (the 2024 client's log service).
    pub client_log: TcpListener,
}

/// Accepts connections on every listener until `shutdown` resolves. A connection that fails
/// (bad input, disconnect, service error) is logged and the listener goes on.
pub async fn run(
    bridge: Arc<Bridge>,
    listeners: Listeners,
    shutdown: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    tracing::info!(
        recorder = ?listeners.recorder.local_addr().ok(),
        registration = ?listeners.registration.local_addr().ok(),
        client_log = ?listeners.client_log.local_addr().ok(),
        protocol = ?bridge.config.client_protocol,
        language = bridge.config.language.tag(),
        "cair mic listening"
    );
    tokio::pin!(shutdown);
    let (recorder_slots, registration_slots, log_slots) = (
        slots::PortSlots::new(),
        slots::PortSlots::new(),
        slots::PortSlots::new(),
    );
    loop {
        tokio::select! {
            () = &mut shutdown => return Ok(()),
            accepted = listeners.recorder.accept() => {
                let Some((stream, peer)) = accepted_or_log(accepted, "recorder").await else { continue };
                if !admitted(&bridge.config, peer, "recorder") { continue }
                let Some(slot) = slot_or_refuse(&recorder_slots, peer, "recorder") else { continue };
                let bridge = bridge.clone();
                tokio::spawn(async move {
                    match recorder::serve(bridge, stream, &slot).await {
                        Ok(()) => tracing::info!(%peer, "recorder connection closed"),
                        Err(e) => tracing::warn!(%peer, error = %e, "recorder connection ended"),
                    }
                });
            }
            accepted = listeners.registration.accept() => {
                let Some((stream, peer)) = accepted_or_log(accepted, "registration").await else { continue };
                if !admitted(&bridge.config, peer, "registration") { continue }
                let Some(slot) = slot_or_refuse(&registration_slots, peer, "registration") else { continue };
                let bridge = bridge.clone();
                tokio::spawn(async move {
                    match registration::serve(bridge, stream, &slot).await {
                        Ok(()) => tracing::info!(%peer, "registration connection closed"),
                        Err(e) => tracing::warn!(%peer, error = %e, "registration connection ended"),
                    }
                });
            }
            accepted = listeners.client_log.accept() => {
                let Some((stream, peer)) = accepted_or_log(accepted, "client log").await else { continue };
                if !admitted(&bridge.config, peer, "client log") { continue }
                let Some(slot) = slot_or_refuse(&log_slots, peer, "client log") else { continue };
                let bridge = bridge.clone();
                tokio::spawn(async move {
                    match log_service::serve(&bridge.config, stream, peer, &slot).await {
                        Ok(stats) => tracing::info!(%peer, records = stats.records, bad_lines = stats.bad_lines, file = ?stats.file, "client log connection closed"),
                        Err(e) => tracing::warn!(%peer, error = %e, "client log connection ended"),
                    }
                });
            }
        }
    }
}

/// Whether `peer` may be served (`MicConfig::allowed_peers`); a refused one is dropped, i.e.
/// closed, and logged.
fn admitted(config: &MicConfig, peer: std::net::SocketAddr, which: &str) -> bool {
    // Canonical on both sides: an IPv4 robot may reach a dual-stack listener as ::ffff:a.b.c.d.
    let ip = peer.ip().to_canonical();
    let ok = config.allowed_peers.is_empty()
        || config.allowed_peers.iter().any(|a| a.to_canonical() == ip);
    if !ok {
        tracing::warn!(%peer, listener = which, "not an allowed peer (--allow-peer); closed");
    }
    ok
}

/// A connection slot, or `None` (the connection is dropped, i.e. closed) when the port is full
/// of connections whose clients have spoken.
fn slot_or_refuse(
    slots: &Arc<slots::PortSlots>,
    peer: std::net::SocketAddr,
    which: &str,
) -> Option<Slot> {
    let slot = slots.admit();
    if slot.is_none() {
        tracing::warn!(%peer, listener = which, limit = MAX_CONNECTIONS_PER_PORT, "too many connections, none of them silent; closed");
    }
    slot
}

/// An accept error (too many open files, ...) is logged and waited out, not fatal.
async fn accepted_or_log(
    accepted: std::io::Result<(TcpStream, std::net::SocketAddr)>,
    which: &str,
) -> Option<(TcpStream, std::net::SocketAddr)> {
    match accepted {
        Ok(pair) => Some(pair),
        Err(e) => {
            tracing::warn!(listener = which, error = %e, "accept failed");
            tokio::time::sleep(Duration::from_millis(100)).await;
            None
        }
    }
}
