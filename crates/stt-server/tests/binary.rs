//! The `stt-server` binary as a lab runs it: started on a free loopback port, it transcribes a
//! WAV for an OpenAI-style client and stops on SIGTERM.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

#[tokio::test]
async fn the_binary_serves_transcriptions_and_refuses_a_public_address() {
    let refused = Command::new(env!("CARGO_BIN_EXE_stt-server"))
        .args(["--host", "0.0.0.0", "--stt-engine", "pocketsphinx"])
        .output()
        .unwrap();
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("--insecure"), "{stderr}");

    let mut server = Command::new(env!("CARGO_BIN_EXE_stt-server"))
        .args([
            "--port",
            "0",
            "--stt-engine",
            "pocketsphinx",
            "--log-format",
            "json",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The log's JSON lines, read on a thread so that a server that never listens fails the
    // test at the deadline instead of hanging it.
    let stderr = server.stderr.take().unwrap();
    let (lines_tx, lines) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                return;
            }
        }
    });
    let address = loop {
        let Ok(line) = lines.recv_timeout(Duration::from_secs(60)) else {
            let _ = server.kill();
            panic!("stt-server did not say where it listens within 60 s");
        };
        let record: serde_json::Value = serde_json::from_str(&line).unwrap_or_default();
        if let Some(addr) = record["fields"]["addr"].as_str() {
            break addr.to_owned();
        }
    };
    let wav = std::fs::read(test_support::espeak::dir().join("en-05.wav")).unwrap();
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    let form = reqwest::multipart::Form::new()
        .text("model", "whisper-1")
        .text("language", "en")
        .part(
            "file",
            reqwest::multipart::Part::bytes(wav).file_name("turn.wav"),
        );
    let answer: serde_json::Value = client
        .post(format!("http://{address}/v1/audio/transcriptions"))
        .multipart(form)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let (status, health) =
        test_support::http::get(&client, &format!("http://{address}/health")).await;
    assert_eq!(status, 200, "{health}");
    // SIGTERM: the graceful stop a supervisor sends.
    let _ = Command::new("kill").arg(server.id().to_string()).status();
    let status = server.wait().unwrap();
    let text = answer["text"].as_str().unwrap_or_default();
    assert!(text.contains("brothers"), "{answer}");
    assert_eq!(health["engine"], "pocketsphinx", "{health}");
    assert!(status.success(), "stopped with {status}");
}
