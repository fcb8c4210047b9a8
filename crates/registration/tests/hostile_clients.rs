//! The `registration` binary on a loopback port, fed what a careless or hostile client (or
//! operator) does: every upload answers a 4xx JSON error or a normal answer, the process stays
//! up, and nothing is acknowledged that would be lost.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::Value;
use speech::audio::{Audio, write_wav_16bit};
use test_support::fsdd;
use test_support::service::{free_port, wait_for_port};
use test_support::signal::float_wav;

/// One server at a time in this file: two tests choosing their ports at once could be handed
/// the same one, and one test would then talk to the other's server (the likely cause of one
/// failure under the full suite's load: no answer to the first request, 0.14 s into the run).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The binary, killed when dropped.
struct Server {
    child: Child,
    port: u16,
    dir: tempfile::TempDir,
    _turn: std::sync::MutexGuard<'static, ()>,
}

impl Server {
    fn start() -> Self {
        // A test that failed while holding the lock leaves nothing to protect.
        let turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let port = free_port();
        let mut child = Command::new(env!("CARGO_BIN_EXE_registration"))
            .args(["--port", &port.to_string(), "--data-dir"])
            .arg(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        wait_for_port(port, Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(100));
        assert!(
            child.try_wait().unwrap().is_none(),
            "registration exited at start (port {port} taken by another process?)"
        );
        Self {
            child,
            port,
            dir,
            _turn: turn,
        }
    }

    /// `(status, JSON body)`; `None` when the connection broke without an answer.
    fn call(
        &self,
        method: &str,
        path: &str,
        content_type: &str,
        body: &[u8],
    ) -> Option<(u16, Value)> {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).ok()?;
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: {content_type}\r\ncontent-length: {}\r\nconnection: close\r\n\r\n",
            body.len()
        );
        s.write_all(head.as_bytes()).ok()?;
        s.write_all(body).ok()?;
        let mut answer = Vec::new();
        s.read_to_end(&mut answer).ok()?;
        let text = String::from_utf8_lossy(&answer);
        let status = text.split(' ').nth(1)?.parse().ok()?;
        let (_, body) = text.split_once("\r\n\r\n")?;
        Some((status, serde_json::from_str(body).unwrap_or(Value::Null)))
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// NaN, infinite or far-beyond-full-scale float samples used to reach RNNoise's FFT, whose
/// precondition they break: the whole process aborted. Now NaN and infinities are refused
/// (`bad_wav_samples`) and loud floats are clipped like integer samples.
#[test]
fn float_wavs_with_nan_infinite_or_huge_samples_do_not_kill_the_server() {
    let mut server = Server::start();
    let speech = fsdd::digits("george", 0..2, fsdd::SAMPLE_RATE);
    let (status, created) = server
        .call(
            "POST",
            "/profiles",
            "application/json",
            br#"{"name": "george", "gender": "m"}"#,
        )
        .expect("profile created");
    assert_eq!(status, 201, "{created}");
    let id = created["profile_id"].as_str().unwrap().to_owned();
    let enrolled = server.call(
        "POST",
        &format!("/profiles/{id}/enrollment"),
        "audio/wav",
        &write_wav_16bit(&Audio::new(speech.clone(), fsdd::SAMPLE_RATE)),
    );
    assert_eq!(enrolled.map(|(s, _)| s), Some(200));

    let mut with_nan = speech.clone();
    for s in with_nan.iter_mut().step_by(100) {
        *s = f32::NAN;
    }
    let refused = [
        ("all NaN", vec![f32::NAN; 16_000]),
        ("some NaN", with_nan),
        ("infinite", vec![f32::INFINITY; 16_000]),
    ];
    let loud = [
        (
            "1e30",
            (0..16_000)
                .map(|i| if i % 2 == 0 { 1e30 } else { -1e30 })
                .collect(),
        ),
        (
            "speech x 1000",
            speech.iter().map(|s| s * 1000.0).collect::<Vec<f32>>(),
        ),
    ];
    for path in ["/identify".to_owned(), format!("/profiles/{id}/enrollment")] {
        // Every upload answered and the process alive after it.
        let mut upload = |what: &str, samples: &[f32]| {
            let wav = float_wav(samples, fsdd::SAMPLE_RATE);
            let answer = server.call("POST", &path, "audio/wav", &wav);
            assert!(server.alive(), "{what} to {path} killed the server");
            answer.unwrap_or_else(|| panic!("{what} to {path}: no answer"))
        };
        for (what, samples) in &refused {
            let (status, body) = upload(what, samples);
            assert_eq!(status, 422, "{what} to {path}: {body}");
            assert_eq!(body["error"], "bad_wav_samples", "{what} to {path}: {body}");
            assert!(
                body["detail"]
                    .as_str()
                    .unwrap()
                    .contains("not a finite number"),
                "{body}"
            );
        }
        for (what, samples) in &loud {
            let (status, body) = upload(what, samples);
            assert!(
                status == 200 || status == 422,
                "{what} to {path}: {status} {body}"
            );
        }
    }
    let (status, one) = server
        .call("GET", &format!("/profiles/{id}"), "application/json", b"")
        .expect("the profile is still there");
    assert_eq!(status, 200, "{one}");
}

/// The database file deleted while the service runs: SQLite went on writing into the unlinked
/// file, answering 201 for profiles that a restart would not find, and `/ready` said `ok`. Now
/// every call fails (`500 store_error`, the log naming the problem), and `/ready` says the database is not usable.
#[test]
fn a_database_file_deleted_while_running_is_not_written_into() {
    let server = Server::start();
    let new_profile = br#"{"name": "ada", "gender": "f"}"#;
    let created = server.call("POST", "/profiles", "application/json", new_profile);
    assert_eq!(created.map(|(s, _)| s), Some(201));
    for entry in std::fs::read_dir(server.dir.path()).unwrap() {
        std::fs::remove_file(entry.unwrap().path()).unwrap();
    }
    let (status, body) = server
        .call("POST", "/profiles", "application/json", new_profile)
        .expect("an answer");
    assert_eq!(status, 500, "{body}");
    assert_eq!(body["error"], "store_error", "{body}");
    let (status, body) = server
        .call("GET", "/ready", "application/json", b"")
        .expect("an answer");
    assert_eq!(status, 503, "{body}");
}
