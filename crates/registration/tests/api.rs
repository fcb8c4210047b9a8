//! The Registration API through its router (no socket), with the real encoder weights
//! (`scripts/setup/voice-encoder.sh`) and FSDD speech: create, enroll in two uploads, identify,
//! reject strangers, list, delete, and every kind of bad audio answered with a 4xx JSON error.

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::{Value, json};
use speech::audio::{Audio, write_wav_16bit};
use test_support::fsdd;
use tower::ServiceExt;

fn recording(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    fsdd::recording(digit, speaker, index, fsdd::SAMPLE_RATE)
}

/// Digits 0-9 of the given indices, concatenated, as a WAV.
fn wav(speaker: &str, indices: std::ops::Range<usize>) -> Vec<u8> {
    let samples = fsdd::digits(speaker, indices, fsdd::SAMPLE_RATE);
    write_wav_16bit(&Audio::new(samples, fsdd::SAMPLE_RATE))
}

fn app(dir: &std::path::Path) -> Router {
    let config = registration::RegistrationConfig::new(dir);
    let state = registration::AppState::new(config).unwrap_or_else(|e| {
        panic!("{e}\n(the voice encoder weights are installed by scripts/setup/voice-encoder.sh)")
    });
    registration::app(state)
}

async fn call(
    app: &Router,
    method: &str,
    uri: &str,
    body: Body,
    json_body: bool,
) -> (StatusCode, Value) {
    let mut request = Request::builder().method(method).uri(uri);
    if json_body {
        request = request.header("content-type", "application/json");
    }
    let response = app
        .clone()
        .oneshot(request.body(body).unwrap())
        .await
        .unwrap();
    let status = response.status();
    let bytes = axum::body::to_bytes(response.into_body(), 1 << 20)
        .await
        .unwrap();
    let value = serde_json::from_slice(&bytes).unwrap_or_else(|_| {
        panic!(
            "{method} {uri}: not JSON ({status}): {}",
            String::from_utf8_lossy(&bytes)
        )
    });
    (status, value)
}

async fn json_call(app: &Router, method: &str, uri: &str, body: Value) -> (StatusCode, Value) {
    call(app, method, uri, Body::from(body.to_string()), true).await
}

async fn wav_call(app: &Router, uri: &str, bytes: Vec<u8>) -> (StatusCode, Value) {
    call(app, "POST", uri, Body::from(bytes), false).await
}

#[tokio::test]
async fn enroll_identify_delete() {
    let dir = tempfile::tempdir().unwrap();
    let app = app(dir.path());
    let mut ids = Vec::new();
    for (name, gender) in [("george", "m"), ("jackson", "m"), ("theo", "nb")] {
        let (status, created) = json_call(
            &app,
            "POST",
            "/profiles",
            json!({"name": name, "gender": gender, "age": 30}),
        )
        .await;
        assert_eq!(status, StatusCode::CREATED, "{created}");
        let id = created["profile_id"].as_str().unwrap().to_owned();
        assert_eq!(uuid::Uuid::parse_str(&id).unwrap().get_version_num(), 4);
        assert_eq!(created["enrollment"]["enough"], false);
        // Two uploads of ~10 s each: the first is not enough, the second completes it.
        let (status, first) =
            wav_call(&app, &format!("/profiles/{id}/enrollment"), wav(name, 5..8)).await;
        assert_eq!(status, StatusCode::OK, "{first}");
        assert_eq!(first["enough"], false, "{first}");
        let (_, second) = wav_call(
            &app,
            &format!("/profiles/{id}/enrollment"),
            wav(name, 8..12),
        )
        .await;
        assert!(
            second["speech_seconds"].as_f64().unwrap()
                > first["speech_seconds"].as_f64().unwrap() + 4.0
        );
        assert_eq!(second["enough"], true, "{second}");
        ids.push(id);
    }
    let (_, one) = call(
        &app,
        "GET",
        &format!("/profiles/{}", ids[0]),
        Body::empty(),
        false,
    )
    .await;
    assert_eq!(one["name"], "george");
    assert_eq!(one["enrollment"]["enough"], true);
    assert!(one.get("voice").is_none());
    let (_, list) = call(&app, "GET", "/profiles", Body::empty(), false).await;
    assert_eq!(list["profiles"].as_array().unwrap().len(), 3);

    // Test utterances (indices 0-4, never enrolled).
    for (k, name) in ["george", "jackson", "theo"].iter().enumerate() {
        let samples: Vec<f32> = (0..5)
            .flat_map(|j| recording((j * 3 + k) % 10, name, j))
            .collect();
        let (status, answer) = wav_call(
            &app,
            "/identify",
            write_wav_16bit(&Audio::new(samples, 8000)),
        )
        .await;
        assert_eq!(status, StatusCode::OK);
        assert_eq!(answer["profile_id"], ids[k].as_str(), "{name}: {answer}");
        assert!(answer["confidence"].as_f64().unwrap() > 0.3, "{answer}");
        assert_eq!(answer["ranking"].as_array().unwrap().len(), 3);
        assert_eq!(answer["ranking"][0]["profile_id"], ids[k].as_str());
    }
    // A stranger (nicolas) mostly comes out generic, below 0.3.
    let mut generic = 0;
    for k in 0..3 {
        let samples: Vec<f32> = (0..5)
            .flat_map(|j| recording((j * 3 + k) % 10, "nicolas", j))
            .collect();
        let (_, answer) = wav_call(
            &app,
            "/identify",
            write_wav_16bit(&Audio::new(samples, 8000)),
        )
        .await;
        if answer["profile_id"] == registration::GENERIC_SPEAKER {
            assert!(answer["confidence"].as_f64().unwrap() <= 0.3);
            generic += 1;
        }
    }
    assert!(
        generic >= 2,
        "only {generic} of 3 stranger utterances generic"
    );

    let (status, _) = call(
        &app,
        "DELETE",
        &format!("/profiles/{}", ids[0]),
        Body::empty(),
        false,
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    let (status, gone) = call(
        &app,
        "GET",
        &format!("/profiles/{}", ids[0]),
        Body::empty(),
        false,
    )
    .await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(gone["error"], "unknown_profile");
    let samples: Vec<f32> = (0..5).flat_map(|j| recording(j, "george", j)).collect();
    let (_, answer) = wav_call(
        &app,
        "/identify",
        write_wav_16bit(&Audio::new(samples, 8000)),
    )
    .await;
    assert_ne!(answer["profile_id"], ids[0].as_str());
    let (_, all) = call(&app, "DELETE", "/profiles", Body::empty(), false).await;
    assert_eq!(all["deleted"], 2);
    let (_, answer) = wav_call(&app, "/identify", wav("theo", 0..1)).await;
    assert_eq!(answer["profile_id"], registration::GENERIC_SPEAKER);
    assert_eq!(answer["ranking"].as_array().unwrap().len(), 0);
}

fn with_u16(mut bytes: Vec<u8>, at: usize, v: u16) -> Vec<u8> {
    bytes[at..at + 2].copy_from_slice(&v.to_le_bytes());
    bytes
}

fn with_u32(mut bytes: Vec<u8>, at: usize, v: u32) -> Vec<u8> {
    bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
    bytes
}

#[tokio::test]
async fn bad_requests_answer_4xx_json_and_the_service_stays_up() {
    let dir = tempfile::tempdir().unwrap();
    let app = app(dir.path());
    let (_, created) = json_call(
        &app,
        "POST",
        "/profiles",
        json!({"name": "ada", "gender": "f"}),
    )
    .await;
    let id = created["profile_id"].as_str().unwrap().to_owned();
    let good = write_wav_16bit(&Audio::new(recording(3, "theo", 1), 8000));
    // Offsets of write_wav_16bit's canonical 44-byte header.
    assert_eq!(&good[12..16], b"fmt ");
    let half = good.len() / 2;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("not a wav", b"hello, this is text".to_vec(), "not_wav"),
        ("empty", Vec::new(), "not_wav"),
        (
            "zero channels",
            with_u16(good.clone(), 22, 0),
            "zero_channels",
        ),
        (
            "zero rate",
            with_u32(good.clone(), 24, 0),
            "zero_sample_rate",
        ),
        (
            "rate of 1 Hz",
            with_u32(good.clone(), 24, 1),
            "sample_rate_out_of_range",
        ),
        ("truncated", good[..half].to_vec(), "truncated_wav"),
        (
            "silence",
            write_wav_16bit(&Audio::new(vec![0.0; 16_000], 16_000)),
            "no_speech",
        ),
        (
            "too large",
            vec![0u8; registration::DEFAULT_MAX_BODY_BYTES + 1],
            "body_too_large",
        ),
    ];
    for (what, bytes, error) in cases {
        for uri in [format!("/profiles/{id}/enrollment"), "/identify".to_owned()] {
            if error == "no_speech" && uri == "/identify" {
                continue; // Silence identifies as the generic speaker, not an error.
            }
            let (status, body) = wav_call(&app, &uri, bytes.clone()).await;
            assert!(status.is_client_error(), "{what} on {uri}: {status} {body}");
            assert_eq!(body["error"], error, "{what} on {uri}: {body}");
            assert!(!body["detail"].as_str().unwrap().is_empty());
        }
        let (status, health) = call(&app, "GET", "/health", Body::empty(), false).await;
        assert_eq!(
            (status, health["status"].as_str()),
            (StatusCode::OK, Some("ok"))
        );
    }
    let unknown = "5b7c1d2e-0000-4000-8000-000000000000";
    let (status, body) = wav_call(
        &app,
        &format!("/profiles/{unknown}/enrollment"),
        good.clone(),
    )
    .await;
    assert_eq!(
        (status, body["error"].as_str()),
        (StatusCode::NOT_FOUND, Some("unknown_profile"))
    );
    let (status, _) = call(
        &app,
        "DELETE",
        &format!("/profiles/{unknown}"),
        Body::empty(),
        false,
    )
    .await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    let (status, body) = call(&app, "GET", "/profiles/not-a-uuid", Body::empty(), false).await;
    assert_eq!(
        (status, body["error"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("bad_profile_id"))
    );
    for bad in [
        json!({"name": "", "gender": "f"}),
        json!({"name": "x", "gender": "x"}),
        json!({"name": "x", "gender": "m", "age": 400}),
        json!({"gender": "m"}),
    ] {
        let (status, body) = json_call(&app, "POST", "/profiles", bad.clone()).await;
        assert!(status.is_client_error(), "{bad}: {status}");
        assert!(body["error"].is_string());
    }
    let (status, patched) = json_call(
        &app,
        "PATCH",
        &format!("/profiles/{id}"),
        json!({"name": "Ada L.", "age": 36}),
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(
        (patched["name"].as_str(), patched["age"].as_u64()),
        (Some("Ada L."), Some(36))
    );
}

/// An upload too noisy or too short is refused with a JSON error that asks for more, and nothing
/// is stored; a usable one answers the speech kept, its estimated SNR and what is still missing.
#[tokio::test]
async fn weak_enrollment_uploads_are_refused_with_a_clear_answer() {
    use speech::perturb::{NoiseKind, Perturbation};
    let dir = tempfile::tempdir().unwrap();
    let app = app(dir.path());
    let (_, created) = json_call(
        &app,
        "POST",
        "/profiles",
        json!({"name": "theo", "gender": "m"}),
    )
    .await;
    let id = created["profile_id"].as_str().unwrap().to_owned();
    let uri = format!("/profiles/{id}/enrollment");
    let speech: Vec<f32> = (5..8)
        .flat_map(|i| (0..10).map(move |d| (d, i)))
        .flat_map(|(d, i)| {
            let mut r = recording(d, "theo", i);
            r.extend(vec![0.0; 1600]);
            r
        })
        .collect();

    let noisy = Perturbation {
        gain_db: -6.0,
        noise: Some((NoiseKind::White, 3.0)),
        rt60: None,
    }
    .apply(&speech, 8000, &[], 1);
    let (status, body) = wav_call(&app, &uri, write_wav_16bit(&Audio::new(noisy, 8000))).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(body["error"], "too_noisy", "{body}");
    assert!(
        body["detail"].as_str().unwrap().contains("quieter"),
        "{body}"
    );

    let short = recording(3, "theo", 5);
    let (status, body) = wav_call(&app, &uri, write_wav_16bit(&Audio::new(short, 8000))).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(body["error"], "too_little_speech", "{body}");
    assert!(
        body["detail"].as_str().unwrap().contains("record more"),
        "{body}"
    );

    // Nothing was stored by the refused uploads.
    let (_, profile) = json_call(&app, "GET", &format!("/profiles/{id}"), json!({})).await;
    assert_eq!(profile["enrollment"]["speech_seconds"], 0.0, "{profile}");

    // A quiet speaker at -12 dB in a quiet room: accepted, nearly all of his speech kept.
    let quiet = Perturbation {
        gain_db: -12.0,
        noise: Some((NoiseKind::Pink, 30.0)),
        rt60: None,
    }
    .apply(&speech, 8000, &[], 2);
    let speech_seconds = (5..8)
        .flat_map(|i| (0..10).map(move |d| (d, i)))
        .map(|(d, i)| recording(d, "theo", i).len() as f64 / 8000.0)
        .sum::<f64>();
    let (status, body) = wav_call(&app, &uri, write_wav_16bit(&Audio::new(quiet, 8000))).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let kept = body["added_seconds"].as_f64().unwrap();
    assert!(
        kept >= 0.9 * speech_seconds,
        "kept {kept} of {speech_seconds} s: {body}"
    );
    let snr = body["estimated_snr_db"].as_f64().unwrap();
    assert!((20.0..45.0).contains(&snr), "{body}");
    assert_eq!(body["enough"], false);
    assert!(body["message"].as_str().unwrap().contains("more"), "{body}");
}
