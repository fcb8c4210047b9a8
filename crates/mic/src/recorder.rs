//! Port 9090: one robot session per connection, one turn per `sentence_type`.
//!
//! 2024 client: `sentence_type` → (turn recorded) `user finished talking` → `ack` → turn XML.
//! 2023 client: `sentence_type` → turn XML. The bridge keeps a read open while it records, so
//! a client that goes away stops the recording at once.

use std::sync::Arc;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::mpsc;

use crate::{
    Bridge, ClientProtocol, MAX_COMMAND_BYTES, MicError, Slot, closed_to_make_room, command_text,
    read_some,
};

/// What the 2024 client is told when the turn's final silence is seen.
pub const FINISHED_TALKING: &str = "user finished talking";
/// The longest `sentence_type` taken (the clients send one or two letters).
pub const MAX_SENTENCE_TYPE_CHARS: usize = 16;

/// Serves one recorder connection until the client closes it or the audio is used up.
pub async fn serve(
    bridge: Arc<Bridge>,
    mut stream: TcpStream,
    slot: &Slot,
) -> Result<(), MicError> {
    stream.set_nodelay(true)?;
    while let Some(bytes) = slot
        .waiting_for_client(read_some(&mut stream))
        .await
        .unwrap_or_else(closed_to_make_room)?
    {
        let sentence_type = command_text(&bytes)?;
        if sentence_type.is_empty() || sentence_type.chars().count() > MAX_SENTENCE_TYPE_CHARS {
            return Err(MicError::BadInput(format!(
                "a sentence type of 1-{MAX_SENTENCE_TYPE_CHARS} characters was expected, got {} bytes",
                bytes.len()
            )));
        }
        tracing::info!(sentence_type, "recorder: listening for a turn");
        if !answer_one_turn(&bridge, &mut stream).await? {
            return Ok(());
        }
    }
    Ok(())
}

/// Records until a turn with words, answers it; false when the connection should close (the
/// client went away or the audio is used up).
async fn answer_one_turn(bridge: &Bridge, stream: &mut TcpStream) -> Result<bool, MicError> {
    let protocol = bridge.config.client_protocol;
    let ack_timeout = bridge.config.ack_timeout;
    let (mut reader, mut writer) = stream.split();
    let mut buf = [0u8; MAX_COMMAND_BYTES];
    // Said once per answered turn, even when the first recording held no words.
    let mut announced = false;
    let mut acked = false;
    let mut ack_deadline = None;
    loop {
        let (tx, mut rx) = mpsc::unbounded_channel();
        let turn = bridge.record_turn(Some(tx));
        tokio::pin!(turn);
        let turn = loop {
            tokio::select! {
                Some(()) = rx.recv(), if protocol == ClientProtocol::Y2024 && !announced => {
                    writer.write_all(FINISHED_TALKING.as_bytes()).await?;
                    announced = true;
                    ack_deadline = Some(tokio::time::Instant::now() + ack_timeout);
                }
                read = reader.read(&mut buf) => {
                    let n = read?;
                    if n == 0 {
                        tracing::info!("recorder: the client closed the connection during the turn");
                        return Ok(false);
                    }
                    if announced && !acked {
                        acked = true;
                        tracing::debug!(ack = %String::from_utf8_lossy(&buf[..n]), "recorder: ack");
                    } else {
                        tracing::warn!(bytes = n, "recorder: unexpected message while recording, ignored");
                    }
                }
                () = sleep_until(ack_deadline), if announced && !acked => {
                    return Err(MicError::Timeout(ack_timeout));
                }
                result = &mut turn => break result?,
            }
        };
        let Some(turn) = turn else {
            tracing::info!("recorder: the audio is used up; closing the connection");
            return Ok(false);
        };
        if turn.xml().is_empty() {
            // Noise without words: the original recorder kept listening too.
            tracing::info!("recorder: a turn without words, listening on");
            continue;
        }
        if protocol == ClientProtocol::Y2024 {
            if !announced {
                // The Audio Recorder's event did not come (the stream ended inside the turn).
                writer.write_all(FINISHED_TALKING.as_bytes()).await?;
            }
            if !acked {
                let n = tokio::time::timeout(ack_timeout, reader.read(&mut buf))
                    .await
                    .map_err(|_| MicError::Timeout(ack_timeout))??;
                if n == 0 {
                    tracing::info!("recorder: the client closed the connection before its ack");
                    return Ok(false);
                }
            }
        }
        let xml = ascii_xml(turn.xml());
        tracing::info!(xml_bytes = xml.len(), "recorder: turn answered");
        writer.write_all(xml.as_bytes()).await?;
        writer.flush().await?;
        return Ok(true);
    }
}

async fn sleep_until(deadline: Option<tokio::time::Instant>) {
    match deadline {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

/// `xml` with every character beyond ASCII as a character reference (`è` as `&#232;`). The
/// clients read a turn in `recv(1024)` chunks and decode each on its own, so a character cut
/// by a chunk's end raised `UnicodeDecodeError` (an accented turn over 1 KiB); their XML
/// parsers read the references back as the characters.
pub fn ascii_xml(xml: &str) -> std::borrow::Cow<'_, str> {
    if xml.is_ascii() {
        return std::borrow::Cow::Borrowed(xml);
    }
    let mut out = String::with_capacity(xml.len() + xml.len() / 2);
    for c in xml.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            use std::fmt::Write;
            let _ = write!(out, "&#{};", u32::from(c));
        }
    }
    std::borrow::Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::ascii_xml;
    use dialogue_state::{Piece, Turn};

    #[test]
    fn the_turn_goes_out_in_ascii_and_reads_back_the_same() {
        let turn = Turn {
            pieces: vec![
                Piece::new("a1", "la città è bella perché sì", "2.5"),
                Piece::new("b2", "日本語 🙂 ok", "1.0"),
            ],
        };
        let xml = turn.to_xml();
        let wire = ascii_xml(&xml);
        assert!(wire.is_ascii(), "{wire}");
        assert!(wire.contains("citt&#224; &#232;"), "{wire}");
        assert_eq!(Turn::from_xml(&wire).unwrap(), turn);
        // Any cut of the ASCII bytes decodes on its own.
        assert!(std::str::from_utf8(&wire.as_bytes()[..wire.len() / 2]).is_ok());
        assert!(matches!(
            ascii_xml("<response/>"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
