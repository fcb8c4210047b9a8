//! The robot's side of the microphone sockets, as the robot clients' Python does it, for tests
//! of `cair mic`: blocking `std::net` sockets, one `send` per message and `recv(N)` reads.
//!
//! - recorder (9090): send the `sentence_type`; the 2024 client then reads one message (`user
//!   finished talking`), sends `ack`, and reads the turn XML in `recv(1024)` chunks until it
//!   parses; the 2023 client reads the XML right after the `sentence_type`.
//! - registration (9091): `new_profile_id`, `new_profile_name`, `new_profile_gender`,
//!   `new_profile_age` each answered in one `recv(256)`, `new_profile_enrollment` in one
//!   `recv(1024)`; the client maps the gender answer with its word lists.
//! - client log (9092, 2024 only): `d#key:value\n` lines, a record ended by
//!   `d#********************\n`, nothing read back.

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use dialogue_state::Turn;

/// Which client's recorder exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecorderProtocol {
    /// `sentence_type` → XML.
    Y2023,
    /// `sentence_type` → `user finished talking` → `ack` → XML.
    Y2024,
}

/// Why an exchange failed.
#[derive(Debug, thiserror::Error)]
pub enum SocketError {
    /// The socket failed (or a read timed out).
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
    /// The bridge closed the connection (`recv` returned `""`): the client says "there was a
    /// problem with the connection to the external microphone".
    #[error("the bridge closed the connection")]
    Closed,
    /// The XML never parsed.
    #[error("the XML is not complete after {0} bytes")]
    Incomplete(usize),
    /// A chunk was not UTF-8 on its own (a character cut at the chunk's end): the client's
    /// `.decode('utf-8')` raises `UnicodeDecodeError`.
    #[error("a {0}-byte chunk is not UTF-8 on its own: the client would raise UnicodeDecodeError")]
    NotUtf8(usize),
}

/// Python's `socket.recv(n).decode('utf-8')`: one read of at most `n` bytes.
fn recv(stream: &mut TcpStream, n: usize) -> Result<String, SocketError> {
    let mut buf = vec![0u8; n];
    let got = stream.read(&mut buf)?;
    // The client decodes each chunk on its own, strictly.
    buf.truncate(got);
    String::from_utf8(buf).map_err(|_| SocketError::NotUtf8(got))
}

fn send(stream: &mut TcpStream, text: &str) -> Result<(), SocketError> {
    stream.write_all(text.as_bytes())?;
    Ok(())
}

/// The most XML a turn may take before the replica gives up (the real client would loop on).
const MAX_XML_BYTES: usize = 1 << 20;

/// What one recorder turn gave.
#[derive(Debug, Clone)]
pub struct TurnExchange {
    /// The first message of the 2024 exchange (`user finished talking`), `None` for 2023.
    pub first_message: Option<String>,
    /// The turn XML as read.
    pub xml: String,
    /// How many `recv(1024)` it took to read the XML.
    pub xml_reads: usize,
    /// The parsed turn.
    pub turn: Turn,
}

/// The robot's recorder socket (9090).
pub struct RecorderSocket {
    stream: TcpStream,
    protocol: RecorderProtocol,
}

impl RecorderSocket {
    /// Connects; `timeout` bounds each read (the real client has none).
    pub fn connect(
        addr: impl ToSocketAddrs,
        protocol: RecorderProtocol,
        timeout: Duration,
    ) -> Result<Self, SocketError> {
        let stream = TcpStream::connect(addr)?;
        stream.set_read_timeout(Some(timeout))?;
        Ok(Self { stream, protocol })
    }

    /// One turn: tells the recorder it is ready (`sentence_type`) and reads the turn.
    pub fn turn(&mut self, sentence_type: &str) -> Result<TurnExchange, SocketError> {
        send(&mut self.stream, sentence_type)?;
        let mut first_message = None;
        if self.protocol == RecorderProtocol::Y2024 {
            let received = recv(&mut self.stream, 1024)?;
            if received.is_empty() {
                return Err(SocketError::Closed);
            }
            first_message = Some(received);
            send(&mut self.stream, "ack")?;
        }
        let mut xml = recv(&mut self.stream, 1024)?;
        if xml.is_empty() {
            return Err(SocketError::Closed);
        }
        let mut xml_reads = 1;
        // "Do not proceed until the xml string is complete and all tags are closed".
        loop {
            if let Ok(turn) = Turn::from_xml(&xml) {
                return Ok(TurnExchange {
                    first_message,
                    xml,
                    xml_reads,
                    turn,
                });
            }
            if xml.len() > MAX_XML_BYTES {
                return Err(SocketError::Incomplete(xml.len()));
            }
            let more = recv(&mut self.stream, 1024)?;
            if more.is_empty() {
                return Err(SocketError::Incomplete(xml.len()));
            }
            xml.push_str(&more);
            xml_reads += 1;
        }
    }

    /// The raw stream, to send what a broken client would.
    pub fn stream(&mut self) -> &mut TcpStream {
        &mut self.stream
    }
}

/// The gender code the client stores for an answer (its `add_speaker_statistics` word lists,
/// by substring, female first).
pub fn client_gender(answer: &str) -> &'static str {
    let a: String = answer
        .chars()
        .filter(|c| !c.is_ascii_punctuation())
        .collect::<String>()
        .to_lowercase();
    if ["female", "femmina", "femminile", "donna"]
        .iter()
        .any(|w| a.contains(w))
    {
        "f"
    } else if ["male", "maschio", "maschile", "uomo"]
        .iter()
        .any(|w| a.contains(w))
    {
        "m"
    } else {
        "nb"
    }
}

/// What the registration flow gave, answer by answer as read.
#[derive(Debug, Clone)]
pub struct RegistrationAnswers {
    /// `new_profile_id`.
    pub profile_id: String,
    /// `new_profile_name`.
    pub name: String,
    /// `new_profile_gender`, as answered.
    pub gender: String,
    /// `new_profile_age`.
    pub age: String,
    /// `new_profile_enrollment`.
    pub enrollment: String,
    /// The byte length of every answer, in order.
    pub answer_bytes: Vec<usize>,
}

/// The 2024 client's `registration_procedure` over 9091 (the robot's spoken prompts between
/// the steps are left out). `timeout` bounds each read.
pub fn register(
    addr: impl ToSocketAddrs,
    timeout: Duration,
) -> Result<RegistrationAnswers, SocketError> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(timeout))?;
    let mut sizes = Vec::new();
    let mut ask = |s: &mut TcpStream, command: &str, n: usize| -> Result<String, SocketError> {
        send(s, command)?;
        let answer = recv(s, n)?;
        if answer.is_empty() {
            return Err(SocketError::Closed);
        }
        sizes.push(answer.len());
        Ok(answer)
    };
    let profile_id = ask(&mut s, "new_profile_id", 256)?;
    let name = ask(&mut s, "new_profile_name", 256)?;
    let gender = ask(&mut s, "new_profile_gender", 256)?;
    let age = ask(&mut s, "new_profile_age", 256)?;
    let enrollment = ask(&mut s, "new_profile_enrollment", 1024)?;
    Ok(RegistrationAnswers {
        profile_id,
        name,
        gender,
        age,
        enrollment,
        answer_bytes: sizes,
    })
}

/// The 2024 client's log socket (9092).
pub struct LogSocket {
    stream: TcpStream,
}

impl LogSocket {
    /// Connects.
    pub fn connect(addr: impl ToSocketAddrs) -> Result<Self, SocketError> {
        Ok(Self {
            stream: TcpStream::connect(addr)?,
        })
    }

    /// `send_log_data`: the text as it is (the client puts `\n` at the end of each line).
    pub fn send(&mut self, text: &str) -> Result<(), SocketError> {
        send(&mut self.stream, text)
    }

    /// One turn's dialogue record as the client logs it, ended by the asterisks line.
    pub fn send_turn_record(
        &mut self,
        timestamp: &str,
        timings: &[(&str, f64)],
    ) -> Result<(), SocketError> {
        self.send(&format!("d#timestamp:{timestamp}\n"))?;
        for (key, value) in timings {
            self.send(&format!("d#{key}:{value}\n"))?;
        }
        self.send("d#********************\n")
    }
}
