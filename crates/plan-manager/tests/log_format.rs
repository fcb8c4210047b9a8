//! `--log-format json`: the real binary writes one JSON object a line on stderr.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn json_logs_are_one_object_a_line() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_plan-manager"))
        .args(["--port", "0", "--log-format", "json"])
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (lines_tx, lines_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seen = Vec::new();
    let listening = loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let Ok(line) = lines_rx.recv_timeout(left) else {
            break None;
        };
        let event: serde_json::Value = serde_json::from_str(&line)
            .unwrap_or_else(|e| panic!("not a JSON line ({e}): {line:?}"));
        seen.push(line);
        if event["fields"]["message"] == "plan-manager listening" {
            break Some(event);
        }
    };
    let _ = child.kill();
    let _ = child.wait();
    let event = listening.unwrap_or_else(|| panic!("no listening event in {seen:?}"));
    assert_eq!(event["level"], "INFO", "{event}");
    assert!(event["timestamp"].is_string(), "{event}");
    assert!(
        event["fields"]["addr"]
            .as_str()
            .is_some_and(|a| a.starts_with("127.0.0.1:")),
        "{event}"
    );
}
