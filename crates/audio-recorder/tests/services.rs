//! The Audio Recorder over a real socket with a real Registration service (encoder weights from
//! `scripts/setup/voice-encoder.sh`, Whisper from `scripts/setup/whisper.sh`) on FSDD
//! speech: a three-speaker turn cut into the right pieces, speakers and times by `POST /turn` and by
//! the `GET /stream` WebSocket; silence; bad audio answered with 4xx JSON while both services stay
//! up; a restart of the Registration service keeping its profiles. (`tests/voice.rs` at the
//! repository root runs the same services through the `cair mic` bridge.)

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use speech::audio::{Audio, resample, write_wav_16bit};
use test_support::http::{get, post_wav};
use test_support::signal::float_wav;
use test_support::voice::{enroll, recorder, registration};
use tokio_tungstenite::tungstenite::Message;

const RATE: u32 = 16_000;
const GENERIC: &str = "00000000-0000-0000-0000-000000000000";

fn fsdd(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    test_support::fsdd::recording(digit, speaker, index, RATE)
}

fn noise(seconds: f64, seed: u64) -> Vec<f32> {
    test_support::signal::noise(seconds, seed, RATE)
}

fn wav(samples: &[f32]) -> Vec<u8> {
    test_support::voice::wav(samples, RATE)
}

/// Three speakers, each saying five digits (about 2 s), with 1.2 s of noise between them, then
/// 2.5 s of noise. Returns the signal and each speaker's (start, end) in seconds.
fn three_speaker_turn() -> (Vec<f32>, Vec<(&'static str, f64, f64)>) {
    let mut signal = noise(0.8, 1);
    let mut spans = Vec::new();
    for (k, speaker) in ["george", "jackson", "theo"].into_iter().enumerate() {
        let speech: Vec<f32> = (0..8)
            .flat_map(|j| fsdd((j * 3 + k) % 10, speaker, j % 5))
            .collect();
        let start = signal.len() as f64 / f64::from(RATE);
        let bed = noise(speech.len() as f64 / f64::from(RATE) + 0.01, 10 + k as u64);
        signal.extend(speech.iter().zip(bed).map(|(s, n)| s + n));
        spans.push((speaker, start, signal.len() as f64 / f64::from(RATE)));
        signal.extend(noise(1.2, 20 + k as u64));
    }
    signal.extend(noise(1.3, 99));
    (signal, spans)
}

fn check_pieces(pieces: &[Value], ids: &[(&str, String)], spans: &[(&str, f64, f64)], what: &str) {
    let summary: Vec<String> = pieces
        .iter()
        .map(|p| {
            format!(
                "{} {:.2}-{:.2} conf {:.2} {:?}",
                p["profile_id"],
                p["start_s"].as_f64().unwrap(),
                p["end_s"].as_f64().unwrap(),
                p["confidence"].as_f64().unwrap(),
                p["sentence"]
            )
        })
        .collect();
    eprintln!("{what}: expected {spans:?}\n{what}: got {summary:#?}");
    assert_eq!(pieces.len(), 3, "{what}: {summary:#?}");
    for ((p, (speaker, start, end)), (_, id)) in pieces.iter().zip(spans).zip(ids) {
        assert_eq!(
            p["profile_id"],
            id.as_str(),
            "{what}: {speaker} misidentified: {summary:#?}"
        );
        // FSDD files keep up to ~0.2 s of quiet lead-in and tail; chunks are 23 ms.
        let (s, e) = (p["start_s"].as_f64().unwrap(), p["end_s"].as_f64().unwrap());
        assert!(
            (s - start).abs() < 0.35 && (e - end).abs() < 0.35,
            "{what}: {speaker} at {s}-{e}, expected {start}-{end}"
        );
        assert!(p["confidence"].as_f64().unwrap() > 0.3);
        assert!(
            !p["sentence"].as_str().unwrap().is_empty(),
            "{what}: {speaker} said nothing"
        );
        assert_eq!(
            p["number_of_words"].as_u64().unwrap() as usize,
            p["sentence"].as_str().unwrap().split_whitespace().count()
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_three_speaker_turn_is_cut_transcribed_and_identified() {
    let dir = tempfile::tempdir().unwrap();
    let reg = registration(dir.path()).await;
    let rec = recorder(&reg.url).await;
    let http = reqwest::Client::new();
    let mut ids = Vec::new();
    for speaker in ["george", "jackson", "theo"] {
        ids.push((speaker, enroll(&http, &reg.url, speaker).await));
    }
    let (signal, spans) = three_speaker_turn();
    // The recorder's own rate, 44.1 kHz, as the original recorded.
    let at_44k = resample(&Audio::new(signal.clone(), RATE), 44_100);
    let (status, answer) = post_wav(
        &http,
        &format!("{}/turn", rec.url),
        write_wav_16bit(&at_44k),
    )
    .await;
    assert_eq!(status, 200, "{answer}");
    check_pieces(
        answer["pieces"].as_array().unwrap(),
        &ids,
        &spans,
        "POST /turn",
    );
    let turn = dialogue_state::Turn::from_xml(answer["client_sentence"].as_str().unwrap()).unwrap();
    assert_eq!(turn.pieces.len(), 3);
    assert_eq!(turn.pieces[1].profile_id, ids[1].1);

    // The same audio live, in 100 ms frames of 16-bit PCM over the WebSocket.
    let ws_url = format!("{}/stream?rate={RATE}", rec.url.replace("http://", "ws://"));
    let (mut ws, _) = tokio_tungstenite::connect_async(ws_url).await.unwrap();
    for chunk in signal.chunks(RATE as usize / 10) {
        let bytes: Vec<u8> = chunk
            .iter()
            .flat_map(|s| ((s * 32767.0).round() as i16).to_le_bytes())
            .collect();
        ws.send(Message::Binary(bytes.into())).await.unwrap();
    }
    ws.send(Message::Text(json!({"event": "end"}).to_string().into()))
        .await
        .unwrap();
    let mut events = Vec::new();
    let mut turn_message = None;
    while let Some(m) = ws.next().await {
        let Message::Text(text) = m.unwrap() else {
            continue;
        };
        let v: Value = serde_json::from_str(&text).unwrap();
        let event = v["event"].as_str().unwrap().to_owned();
        if event == "turn" {
            turn_message = Some(v);
        }
        let end = event == "end";
        events.push(event);
        if end {
            break;
        }
    }
    let finished = events
        .iter()
        .position(|e| e == "user finished talking")
        .expect("user finished talking sent");
    let turned = events.iter().position(|e| e == "turn").expect("turn sent");
    assert!(finished < turned, "{events:?}");
    assert_eq!(
        events.iter().filter(|e| *e == "turn").count(),
        1,
        "{events:?}"
    );
    let turn_message = turn_message.unwrap();
    check_pieces(
        turn_message["pieces"].as_array().unwrap(),
        &ids,
        &spans,
        "GET /stream",
    );
    assert!(turn_message["turn_end_s"].as_f64().unwrap() > spans[2].2 + 1.9);

    // Silence only: a clear empty answer.
    let (status, empty) = post_wav(&http, &format!("{}/turn", rec.url), wav(&noise(3.0, 7))).await;
    assert_eq!(status, 200);
    assert_eq!(
        (
            empty["client_sentence"].as_str(),
            empty["pieces"].as_array().map(Vec::len)
        ),
        (Some(""), Some(0))
    );
    rec.stop().await;
    reg.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn profiles_survive_a_restart_and_deletion_is_final() {
    let dir = tempfile::tempdir().unwrap();
    let http = reqwest::Client::new();
    let reg = registration(dir.path()).await;
    let id = enroll(&http, &reg.url, "jackson").await;
    reg.stop().await;

    let reg = registration(dir.path()).await;
    let (status, listed) = get(&http, &format!("{}/profiles", reg.url)).await;
    assert_eq!(status, 200);
    assert_eq!(listed["profiles"][0]["profile_id"], id.as_str());
    assert_eq!(listed["profiles"][0]["enrollment"]["enough"], true);
    let test: Vec<f32> = (0..5).flat_map(|j| fsdd(j, "jackson", j)).collect();
    let (_, who) = post_wav(&http, &format!("{}/identify", reg.url), wav(&test)).await;
    assert_eq!(who["profile_id"], id.as_str(), "{who}");
    let r = http
        .delete(format!("{}/profiles/{id}", reg.url))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    reg.stop().await;

    let reg = registration(dir.path()).await;
    let (status, gone) = get(&http, &format!("{}/profiles/{id}", reg.url)).await;
    assert_eq!(
        (status, gone["error"].as_str()),
        (404, Some("unknown_profile"))
    );
    let (_, who) = post_wav(&http, &format!("{}/identify", reg.url), wav(&test)).await;
    assert_eq!(who["profile_id"], GENERIC);
    reg.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_audio_is_a_4xx_json_error_and_both_services_stay_up() {
    let dir = tempfile::tempdir().unwrap();
    let reg = registration(dir.path()).await;
    let rec = recorder(&reg.url).await;
    let http = reqwest::Client::new();
    // The operator can see which engine transcribes, and at which precision.
    let (status, health) = get(&http, &format!("{}/health", rec.url)).await;
    assert_eq!(status, 200);
    assert_eq!(
        health["speech_to_text"],
        json!({"engine": "whisper", "compute_type": "int8"}),
        "{health}"
    );
    let good = wav(&fsdd(4, "george", 2));
    let mut zero_channels = good.clone();
    zero_channels[22..24].copy_from_slice(&0u16.to_le_bytes());
    let mut one_hz = good.clone();
    one_hz[24..28].copy_from_slice(&1u32.to_le_bytes());
    let cases = [
        ("not a wav", b"RIFF? no, just text".to_vec(), "not_wav"),
        ("empty", Vec::new(), "not_wav"),
        ("zero channels", zero_channels, "zero_channels"),
        ("1 Hz", one_hz, "sample_rate_out_of_range"),
        (
            "truncated",
            good[..good.len() / 3].to_vec(),
            "truncated_wav",
        ),
        ("too large", vec![1u8; (16 << 20) + 10], "body_too_large"),
    ];
    for (what, bytes, error) in cases {
        for url in [format!("{}/turn", rec.url), format!("{}/identify", reg.url)] {
            let (status, body) = post_wav(&http, &url, bytes.clone()).await;
            assert!(
                (400..500).contains(&status),
                "{what} to {url}: {status} {body}"
            );
            assert_eq!(body["error"], error, "{what} to {url}: {body}");
        }
        for base in [&rec.url, &reg.url] {
            let (status, health) = get(&http, &format!("{base}/health")).await;
            assert_eq!((status, health["status"].as_str()), (200, Some("ok")));
        }
    }
    let (status, body) = post_wav(
        &http,
        &format!("{}/turn?threshold=loud", rec.url),
        good.clone(),
    )
    .await;
    assert_eq!(
        (status, body["error"].as_str()),
        (422, Some("invalid_parameter"))
    );
    let r = http
        .get(format!("{}/stream", rec.url))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 422, "no rate");
    rec.stop().await;
    reg.stop().await;
}

/// Float samples that are not numbers: infinities used to reach Whisper and answer `502
/// speech_to_text_failed`, NaN went through the segmenter as silence (`200`, no words). Both
/// are the client's bad file: `422 bad_wav_samples`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn float_audio_that_is_not_a_number_is_a_422() {
    let dir = tempfile::tempdir().unwrap();
    let reg = registration(dir.path()).await;
    let rec = recorder(&reg.url).await;
    let http = reqwest::Client::new();
    let speech = fsdd(4, "george", 2);
    let mut some_nan = speech.clone();
    for s in some_nan.iter_mut().step_by(50) {
        *s = f32::NAN;
    }
    let mut some_infinite = speech.clone();
    some_infinite[1000] = f32::NEG_INFINITY;
    for (what, samples) in [
        ("NaN", vec![f32::NAN; 16_000]),
        ("some NaN", some_nan),
        ("infinite", vec![f32::INFINITY; 16_000]),
        ("one infinite", some_infinite),
    ] {
        let (status, body) = post_wav(
            &http,
            &format!("{}/turn", rec.url),
            float_wav(&samples, RATE),
        )
        .await;
        assert_eq!(status, 422, "{what}: {body}");
        assert_eq!(body["error"], "bad_wav_samples", "{what}: {body}");
    }
    // Loud float speech is clipped like integer samples and answered as a turn.
    let loud: Vec<f32> = speech.iter().map(|s| s * 4.0).collect();
    let (status, body) =
        post_wav(&http, &format!("{}/turn", rec.url), float_wav(&loud, RATE)).await;
    assert_eq!(status, 200, "{body}");
    rec.stop().await;
    reg.stop().await;
}
