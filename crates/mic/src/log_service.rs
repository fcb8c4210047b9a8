//! Port 9092: the 2024 client's log service. The client connects in the same `try` as the
//! recorder (with nothing listening it stops) and sends timing lines for the whole session;
//! nothing is answered. One connection = one file `<dir>/<unix-ms>-<port>.ndjson`, made at
//! the first record, bounded by [`crate::MicConfig::max_client_log_bytes`].

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::client_log::{EXTENSION, LogAssembler, LogEvent};
use crate::{MicConfig, MicError, Slot};

/// What one connection left.
#[derive(Debug, Default)]
pub struct LogStats {
    /// Records written (or that would have been, without a log directory).
    pub records: usize,
    /// Lines skipped.
    pub bad_lines: usize,
    /// The file written, if any.
    pub file: Option<PathBuf>,
}

struct Sink<'a> {
    config: &'a MicConfig,
    peer: SocketAddr,
    file: Option<tokio::fs::File>,
    written: u64,
    full: bool,
    stats: LogStats,
}

impl Sink<'_> {
    async fn take(&mut self, events: Vec<LogEvent>) -> Result<(), MicError> {
        for event in events {
            match event {
                LogEvent::BadLine(reason) => {
                    self.stats.bad_lines += 1;
                    tracing::warn!(peer = %self.peer, reason, "client log: bad line skipped");
                }
                LogEvent::Record(record) => {
                    self.stats.records += 1;
                    self.write(&record.to_string()).await?;
                }
            }
        }
        Ok(())
    }

    async fn write(&mut self, line: &str) -> Result<(), MicError> {
        let Some(dir) = &self.config.client_log_dir else {
            return Ok(());
        };
        if self.full {
            return Ok(());
        }
        let bytes = line.len() as u64 + 1;
        if self.written + bytes > self.config.max_client_log_bytes {
            self.full = true;
            tracing::warn!(peer = %self.peer, file = ?self.stats.file, limit = self.config.max_client_log_bytes, "client log: file full, later records dropped");
            return Ok(());
        }
        if self.file.is_none() {
            tokio::fs::create_dir_all(dir).await?;
            let ms = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_millis());
            let path = dir.join(format!("{ms}-{}.{EXTENSION}", self.peer.port()));
            self.file = Some(
                tokio::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&path)
                    .await?,
            );
            tracing::info!(peer = %self.peer, file = %path.display(), "client log: writing");
            self.stats.file = Some(path);
        }
        if let Some(file) = &mut self.file {
            file.write_all(format!("{line}\n").as_bytes()).await?;
            file.flush().await?;
        }
        self.written += bytes;
        Ok(())
    }
}

/// Reads one client's log lines until it closes the connection.
pub async fn serve(
    config: &MicConfig,
    mut stream: TcpStream,
    peer: SocketAddr,
    slot: &Slot,
) -> Result<LogStats, MicError> {
    let mut assembler = LogAssembler::new();
    let mut sink = Sink {
        config,
        peer,
        file: None,
        written: 0,
        full: false,
        stats: LogStats::default(),
    };
    let mut buf = vec![0u8; 8192];
    loop {
        let Some(read) = slot.waiting_for_client(stream.read(&mut buf)).await else {
            tracing::warn!(%peer, "client log: closed to make room for a new connection");
            break;
        };
        let n = match read {
            Ok(n) => n,
            Err(e) => {
                // Reset by the peer: keep what came.
                sink.take(assembler.finish()).await?;
                return Err(e.into());
            }
        };
        if n == 0 {
            break;
        }
        let events = assembler.feed(&buf[..n]);
        sink.take(events).await?;
    }
    sink.take(assembler.finish()).await?;
    Ok(sink.stats)
}
