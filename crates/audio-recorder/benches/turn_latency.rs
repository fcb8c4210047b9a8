//! A turn's latency through the real services: the Registration service and the Audio Recorder
//! on loopback ports, four FSDD speakers enrolled, and 5 s turns of one speaker's held-out digits
//! (indices 0-4, never enrolled) followed by silence.
//!
//! Two figures per speech-to-text configuration:
//! - `POST /turn`: the whole turn's WAV posted once it is over; the time to the answer is all the
//!   work done after the turn (segmentation, then STT and speaker ID of each segment in parallel).
//! - `GET /stream`: the turn streamed in real time, 100 ms frames; the time from the recorder's
//!   "user finished talking" event (the turn-ending silence seen) to its turn answer, and from the
//!   end of the speech to the answer.
//!
//! Run: `cargo bench -p audio-recorder --bench turn_latency [-- --turns 6]`. The variants measured
//! are Whisper int8 with the full and the speech encoder window, and pocketsphinx.

use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use speech_to_text::{EncoderWindow, EngineKind, SttConfig, WhisperConfig};
use test_support::http::post_wav;
use test_support::voice::{enroll, recorder_with, registration, wav};
use tokio_tungstenite::tungstenite::Message;

const RATE: u32 = 16_000;
const SPEAKERS: [&str; 4] = ["george", "jackson", "nicolas", "theo"];

/// About 5 s of `speaker`'s held-out digits, then 2.5 s of silence (the turn-ending silence is 2 s).
fn turn(speaker: &str, seed: usize) -> (Vec<f32>, f64) {
    let mut samples = vec![0.0f32; RATE as usize / 2];
    let mut k = seed;
    while samples.len() < (5.5 * f64::from(RATE)) as usize {
        samples.extend(test_support::fsdd::recording(k % 10, speaker, k % 5, RATE));
        samples.extend(std::iter::repeat_n(0.0, RATE as usize / 10));
        k += 3;
    }
    let speech_end = samples.len() as f64 / f64::from(RATE);
    samples.extend(std::iter::repeat_n(0.0, RATE as usize * 5 / 2));
    (samples, speech_end)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

async fn stream_turn(url: &str, samples: &[f32], speech_end: f64) -> (f64, f64, Value) {
    let ws_url = format!("{}/stream?rate={RATE}", url.replace("http://", "ws://"));
    let (ws, _) = tokio_tungstenite::connect_async(ws_url)
        .await
        .expect("websocket");
    let (mut tx, mut rx) = ws.split();
    let frames: Vec<Vec<u8>> = samples
        .chunks(RATE as usize / 10)
        .map(|c| {
            c.iter()
                .flat_map(|s| ((s * 32767.0).round() as i16).to_le_bytes())
                .collect()
        })
        .collect();
    let start = Instant::now();
    let sender = tokio::spawn(async move {
        for (i, frame) in frames.into_iter().enumerate() {
            // Real time: frame i is sent when its last sample would have been spoken.
            let due = Duration::from_millis(100 * (i as u64 + 1));
            tokio::time::sleep_until(tokio::time::Instant::from_std(start + due)).await;
            if tx.send(Message::Binary(frame.into())).await.is_err() {
                return;
            }
        }
        let _ = tx
            .send(Message::Text(json!({"event": "end"}).to_string().into()))
            .await;
    });
    let (mut finished_at, mut answer) = (None, Value::Null);
    while let Some(Ok(m)) = rx.next().await {
        let Message::Text(text) = m else { continue };
        let v: Value = serde_json::from_str(&text).unwrap_or_default();
        match v["event"].as_str() {
            Some("user finished talking") => finished_at = Some(start.elapsed().as_secs_f64()),
            Some("turn") => {
                let at = start.elapsed().as_secs_f64();
                answer = v;
                sender.abort();
                let finished = finished_at.unwrap_or(f64::NAN);
                return (at - finished, at - speech_end, answer);
            }
            Some("end") => break,
            _ => {}
        }
    }
    (f64::NAN, f64::NAN, answer)
}

fn variants() -> Vec<(&'static str, SttConfig)> {
    let whisper = |window| SttConfig {
        engine: EngineKind::Whisper,
        whisper: WhisperConfig {
            window,
            ..WhisperConfig::default()
        },
        ..SttConfig::default()
    };
    vec![
        ("whisper int8, 30 s window", whisper(EncoderWindow::Full)),
        ("whisper int8, clip + 12 s", whisper(EncoderWindow::Speech)),
        (
            "pocketsphinx",
            SttConfig {
                engine: EngineKind::Pocketsphinx,
                ..SttConfig::default()
            },
        ),
    ]
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let turns: usize = std::env::args()
        .skip_while(|a| a != "--turns")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(4);
    let dir = tempfile::tempdir().expect("temp dir");
    let reg = registration(dir.path()).await;
    let http = reqwest::Client::new();
    let mut ids = Vec::new();
    for speaker in SPEAKERS {
        ids.push(enroll(&http, &reg.url, speaker).await);
    }
    println!(
        "{:<30} {:>5} {:>14} {:>14} {:>14} {:>14} {:>8}",
        "speech-to-text",
        "turns",
        "POST med (s)",
        "POST max (s)",
        "stream med (s)",
        "stream max (s)",
        "right id"
    );
    for (label, stt) in variants() {
        let rec = recorder_with(&reg.url, &stt).await;
        let (mut posted, mut streamed, mut right) = (Vec::new(), Vec::new(), 0);
        let mut after_speech = Vec::new();
        // One untimed turn: the first decode pays for page faults in the model files.
        let (warm, _) = turn(SPEAKERS[0], 0);
        let (status, answer) =
            post_wav(&http, &format!("{}/turn", rec.url), wav(&warm, RATE)).await;
        assert_eq!(status, 200, "warm-up turn: {answer}");
        for t in 0..turns {
            let speaker = t % SPEAKERS.len();
            let (samples, speech_end) = turn(SPEAKERS[speaker], t + 1);
            let body = wav(&samples, RATE);
            let start = Instant::now();
            let (status, answer) = post_wav(&http, &format!("{}/turn", rec.url), body).await;
            posted.push(start.elapsed().as_secs_f64());
            // An error answer is quick: timed, it would pass for a fast turn.
            assert_eq!(status, 200, "turn {t}: {answer}");
            let (latency, since_speech, streamed_answer) =
                stream_turn(&rec.url, &samples, speech_end).await;
            streamed.push(latency);
            after_speech.push(since_speech);
            for a in [&answer, &streamed_answer] {
                if a["pieces"].as_array().is_some_and(|p| {
                    !p.is_empty() && p.iter().all(|p| p["profile_id"] == ids[speaker].as_str())
                }) {
                    right += 1;
                }
            }
        }
        println!(
            "{label:<30} {turns:>5} {:>14.3} {:>14.3} {:>14.3} {:>14.3} {:>5}/{:<2}",
            median(posted.clone()),
            max(&posted),
            median(streamed.clone()),
            max(&streamed),
            right,
            2 * turns
        );
        println!(
            "{:<30} stream, end of speech to answer: median {:.3} s, max {:.3} s (includes the 2 s turn-ending silence)",
            "",
            median(after_speech.clone()),
            max(&after_speech)
        );
        rec.stop().await;
    }
    reg.stop().await;
}
