//! The HTTP engine (`speech_to_text::HttpEngine`) against real loopback servers: this crate's
//! router serving pocketsphinx, or small misbehaving servers for the error paths; and the
//! router's own request validation and OpenAPI document.

use std::net::SocketAddr;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::extract::Multipart;
use axum::http::{HeaderMap, Request, StatusCode};
use axum::routing::post;
use speech::audio::{Audio, load_wav, write_wav_16bit};
use speech_to_text::{
    HttpConfig, HttpEngine, Language, LanguageChoice, PocketsphinxConfig, PocketsphinxEngine,
    SpeechToText, SttError, Transcript,
};
use stt_server::{TRANSCRIPTIONS_PATH, openai_compatible_router};
use tower::ServiceExt;

use test_support::espeak::{assert_words, audio as fixture};

/// One engine for the whole binary: loading the model takes a while.
fn pocketsphinx() -> Arc<PocketsphinxEngine> {
    static ENGINE: OnceLock<Arc<PocketsphinxEngine>> = OnceLock::new();
    ENGINE
        .get_or_init(|| Arc::new(PocketsphinxEngine::new(&PocketsphinxConfig::default()).unwrap()))
        .clone()
}

/// Serves `router` on a free loopback port from its own thread and runtime, so that the
/// blocking HTTP engine can be called from the test thread; returns the base URL with `/v1`.
fn serve(router: Router) -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let addr: SocketAddr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            axum::serve(listener, router).await.unwrap();
        });
    });
    format!("http://{addr}/v1")
}

fn http_engine(base_url: String, timeout_secs: f64, api_key: Option<&str>) -> HttpEngine {
    HttpEngine::new(&HttpConfig {
        base_url,
        timeout_secs,
        api_key: api_key.map(str::to_owned),
        ..HttpConfig::default()
    })
    .unwrap()
}

// ---- HTTP engine against real servers ----

#[test]
fn http_engine_matches_pocketsphinx_through_the_router() {
    let url = serve(openai_compatible_router(pocketsphinx()));
    let engine = http_engine(url, 60.0, None);
    let audio = fixture("en-05.wav");
    let remote = engine.transcribe(&audio, Language::En).unwrap();
    assert_words(&remote.text, &["brothers", "sisters"]);
    // The engine uploads 16 kHz 16-bit audio; pocketsphinx works at that rate, so the remote and
    // the local transcripts agree exactly.
    let local = pocketsphinx().transcribe(&audio, Language::En).unwrap();
    assert_eq!(remote, local);
}

#[test]
fn http_engine_reports_the_servers_refusal() {
    let url = serve(openai_compatible_router(pocketsphinx()));
    let err = http_engine(url, 60.0, None)
        .transcribe(&fixture("it-01.wav"), Language::It)
        .unwrap_err();
    match err {
        SttError::Status { status, body } => {
            assert_eq!(status, 400);
            assert!(body.contains("it-IT"), "{body}");
            assert!(body.contains("invalid_request_error"), "{body}");
        }
        other => panic!("expected Status, got {other:?}"),
    }
}

#[test]
fn http_engine_reports_an_unreachable_server() {
    // A port that was free a moment ago and has no listener now.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let err = http_engine(format!("http://127.0.0.1:{port}/v1"), 5.0, None)
        .transcribe(&fixture("en-08.wav"), Language::En)
        .unwrap_err();
    assert!(matches!(err, SttError::Unreachable { .. }), "{err:?}");
}

/// Reads every field of an upload.
async fn drain(mut form: Multipart) {
    while let Some(field) = form.next_field().await.unwrap() {
        field.bytes().await.unwrap();
    }
}

#[test]
fn http_engine_reports_bad_answers() {
    // Each reads the whole upload first, as real servers do: answering before it is read
    // makes the client see a broken pipe instead of the answer.
    let router = Router::new()
        .route(
            "/bad/v1/audio/transcriptions",
            post(|form: Multipart| async {
                drain(form).await;
                "this is not json"
            }),
        )
        .route(
            "/notext/v1/audio/transcriptions",
            post(|form: Multipart| async {
                drain(form).await;
                axum::Json(serde_json::json!({"transcript": "hi"}))
            }),
        )
        .route(
            "/fail/v1/audio/transcriptions",
            post(|form: Multipart| async {
                drain(form).await;
                (StatusCode::SERVICE_UNAVAILABLE, "overloaded ".repeat(100))
            }),
        );
    let base = serve(router);
    let base = base.trim_end_matches("/v1");
    let audio = fixture("en-08.wav");
    for path in ["bad", "notext"] {
        let err = http_engine(format!("{base}/{path}/v1"), 5.0, None)
            .transcribe(&audio, Language::En)
            .unwrap_err();
        assert!(matches!(err, SttError::BadResponse(_)), "{path}: {err:?}");
    }
    match http_engine(format!("{base}/fail/v1"), 5.0, None).transcribe(&audio, Language::En) {
        Err(SttError::Status { status, body }) => {
            assert_eq!(status, 503);
            assert!(body.starts_with("overloaded overloaded"));
            assert!(body.chars().count() <= 300, "{} characters", body.len());
        }
        other => panic!("expected Status, got {other:?}"),
    }
}

#[test]
fn http_engine_times_out() {
    let router = Router::new().route(
        TRANSCRIPTIONS_PATH,
        post(|form: Multipart| async {
            drain(form).await;
            tokio::time::sleep(Duration::from_secs(5)).await;
            axum::Json(serde_json::json!({"text": "too late"}))
        }),
    );
    let err = http_engine(serve(router), 0.3, None)
        .transcribe(&fixture("en-08.wav"), Language::En)
        .unwrap_err();
    assert!(matches!(err, SttError::Timeout { .. }), "{err:?}");
}

#[test]
fn http_engine_sends_the_key_model_and_language() {
    // Echoes what it received, so the normalised transcript shows the request's fields.
    let router = Router::new().route(
        TRANSCRIPTIONS_PATH,
        post(
            |headers: HeaderMap, mut form: axum::extract::Multipart| async move {
                let mut seen = vec![
                    headers
                        .get("authorization")
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("no key")
                        .to_owned(),
                ];
                while let Some(field) = form.next_field().await.unwrap() {
                    let name = field.name().unwrap().to_owned();
                    if name == "file" {
                        let audio = load_wav(&field.bytes().await.unwrap()).unwrap();
                        seen.push(format!("file at {}", audio.sample_rate));
                    } else {
                        seen.push(format!("{name} {}", field.text().await.unwrap()));
                    }
                }
                axum::Json(serde_json::json!({"text": seen.join(", ")}))
            },
        ),
    );
    let url = serve(router);
    let t = http_engine(url.clone(), 5.0, Some("sk-test"))
        .transcribe(&fixture("it-01.wav"), Language::It)
        .unwrap();
    assert_eq!(
        t.text,
        "bearer sk test file at 16000 model whisper 1 language it response format json"
    );
    let t = http_engine(url, 5.0, None)
        .transcribe(&fixture("en-08.wav"), Language::En)
        .unwrap();
    assert!(t.text.starts_with("no key file at 16000"), "{}", t.text);
}

#[test]
fn http_engine_lets_the_server_detect_the_language() {
    // Echoes the fields it received and, asked without a language, says it heard Italian.
    let router = Router::new().route(
        TRANSCRIPTIONS_PATH,
        post(|mut form: axum::extract::Multipart| async move {
            let mut fields = Vec::new();
            while let Some(field) = form.next_field().await.unwrap() {
                let name = field.name().unwrap().to_owned();
                let value = field.bytes().await.unwrap();
                if name != "file" {
                    fields.push(format!("{name}={}", String::from_utf8_lossy(&value)));
                }
            }
            let heard = if fields.iter().any(|f| f.starts_with("language=")) {
                serde_json::Value::Null
            } else {
                "italian".into()
            };
            axum::Json(serde_json::json!({"text": fields.join(" "), "language": heard}))
        }),
    );
    let engine = http_engine(serve(router), 5.0, None);
    let detect = LanguageChoice::Detect {
        fallback: Language::En,
    };
    let t = engine.transcribe_in(&fixture("it-01.wav"), detect).unwrap();
    assert_eq!(t.text, "model whisper 1 response format verbose json");
    assert_eq!(
        t.language,
        Language::It,
        "the server's language, not the fallback"
    );
    let t = engine
        .transcribe_in(&fixture("en-08.wav"), LanguageChoice::Given(Language::En))
        .unwrap();
    assert_eq!(t.text, "model whisper 1 language en response format json");
    assert_eq!(t.language, Language::En);
}

#[test]
fn http_engine_reports_the_language_our_server_heard() {
    // Pocketsphinx cannot tell languages apart: under `auto` the server answers its English
    // fallback, named as OpenAI names it, and the engine reads that name back.
    let url = serve(openai_compatible_router(pocketsphinx()));
    let t = http_engine(url, 60.0, None)
        .transcribe_in(
            &fixture("en-05.wav"),
            LanguageChoice::Detect {
                fallback: Language::It,
            },
        )
        .unwrap();
    assert_eq!(t.language, Language::En, "{t:?}");
    assert_words(&t.text, &["brothers", "sisters"]);
}

// ---- the router's validation ----

const BOUNDARY: &str = "cair-test-boundary";

fn multipart(parts: &[(&str, &[u8])]) -> Request<Body> {
    let mut body = Vec::new();
    for (name, value) in parts {
        let filename = if *name == "file" {
            "; filename=\"a.wav\""
        } else {
            ""
        };
        body.extend_from_slice(
            format!(
                "--{BOUNDARY}\r\nContent-Disposition: form-data; name=\"{name}\"{filename}\r\n\r\n"
            )
            .as_bytes(),
        );
        body.extend_from_slice(value);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{BOUNDARY}--\r\n").as_bytes());
    Request::post(TRANSCRIPTIONS_PATH)
        .header(
            "content-type",
            format!("multipart/form-data; boundary={BOUNDARY}"),
        )
        .body(Body::from(body))
        .unwrap()
}

async fn call(request: Request<Body>) -> (StatusCode, String) {
    let response = openai_compatible_router(pocketsphinx())
        .oneshot(request)
        .await
        .unwrap();
    let status = response.status();
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .unwrap();
    (status, String::from_utf8(bytes.to_vec()).unwrap())
}

fn error_message(body: &str) -> String {
    let v: serde_json::Value = serde_json::from_str(body).unwrap();
    assert_eq!(v["error"]["type"], "invalid_request_error", "{body}");
    v["error"]["message"].as_str().unwrap().to_owned()
}

#[tokio::test]
async fn router_answers_json_and_text() {
    let wav = write_wav_16bit(&fixture("en-05.wav"));
    let (status, body) = call(multipart(&[
        ("model", b"any"),
        ("file", &wav),
        ("language", b"en-US"),
    ]))
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_words(v["text"].as_str().unwrap(), &["brothers", "sisters"]);

    let (status, body) = call(multipart(&[("file", &wav), ("response_format", b"text")])).await;
    assert_eq!(status, StatusCode::OK);
    assert_words(&body, &["brothers", "sisters"]);

    let (status, body) = call(multipart(&[
        ("file", &wav),
        ("language", b"auto"),
        ("response_format", b"verbose_json"),
    ]))
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["language"], "english", "{body}");
    assert_words(v["text"].as_str().unwrap(), &["brothers", "sisters"]);
}

/// Our OpenAI-compatible router over pocketsphinx on a free loopback port.
async fn serve_pocketsphinx_router() -> (std::net::SocketAddr, tokio::task::JoinHandle<()>) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let server = tokio::spawn(async move {
        axum::serve(listener, openai_compatible_router(pocketsphinx()))
            .await
            .unwrap();
    });
    (addr, server)
}

#[tokio::test]
async fn every_documented_route_answers() {
    let (addr, server) = serve_pocketsphinx_router().await;
    let called = test_support::openapi::check_documented_routes(&format!("http://{addr}")).await;
    assert_eq!(called, 4, "transcriptions, health, ready, openapi.json");
    server.abort();
}

#[tokio::test]
async fn router_health_names_the_engine() {
    let (status, body) = call(Request::get("/health").body(Body::empty()).unwrap()).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["service"], "stt-server", "{body}");
    assert_eq!(v["engine"], "pocketsphinx", "{body}");
}

#[tokio::test]
async fn router_refuses_bad_requests() {
    let wav = write_wav_16bit(&fixture("en-08.wav"));
    let cases: Vec<(Request<Body>, &str)> = vec![
        (multipart(&[("model", b"whisper-1")]), "`file` is missing"),
        (multipart(&[("file", b"RIFF....WAVEnope")]), "invalid WAV"),
        (multipart(&[("file", b"")]), "invalid WAV"),
        (multipart(&[("file", &wav), ("language", b"fr")]), "\"fr\""),
        (
            multipart(&[("file", &wav), ("response_format", b"srt")]),
            "srt",
        ),
        (
            Request::post(TRANSCRIPTIONS_PATH)
                .header("content-type", "application/json")
                .body(Body::from("{}"))
                .unwrap(),
            "multipart",
        ),
    ];
    for (request, expected) in cases {
        let (status, body) = call(request).await;
        assert_eq!(status, StatusCode::BAD_REQUEST, "{body}");
        let message = error_message(&body);
        assert!(
            message.contains(expected),
            "{expected:?} not in {message:?}"
        );
    }
}

/// An engine that works in 20 ms steps for up to 20 s and notes when it was told to stop.
struct SlowEngine {
    stopped: std::sync::Mutex<Option<std::time::Instant>>,
}

impl SpeechToText for SlowEngine {
    fn transcribe(&self, _: &Audio, language: Language) -> Result<Transcript, SttError> {
        Ok(Transcript::from_raw("finished", language))
    }

    fn transcribe_until(
        &self,
        audio: &Audio,
        choice: LanguageChoice,
        stop: &std::sync::atomic::AtomicBool,
    ) -> Result<Transcript, SttError> {
        for _ in 0..1000 {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                *self.stopped.lock().unwrap() = Some(std::time::Instant::now());
                return Err(SttError::Stopped);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.transcribe(audio, choice.fallback())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_transcription_stops_when_its_client_goes() {
    let engine = Arc::new(SlowEngine {
        stopped: std::sync::Mutex::new(None),
    });
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop_server, stopped_server) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(service_kit::serve(
        listener,
        openai_compatible_router(engine.clone()),
        async {
            let _ = stopped_server.await;
        },
    ));
    let wav = write_wav_16bit(&fixture("en-05.wav"));
    let form = reqwest::multipart::Form::new().part(
        "file",
        reqwest::multipart::Part::bytes(wav).file_name("a.wav"),
    );
    // The client gives up after 300 ms, closing its connection.
    let sent = reqwest::Client::new()
        .post(format!("http://{addr}{TRANSCRIPTIONS_PATH}"))
        .multipart(form)
        .timeout(Duration::from_millis(300))
        .send()
        .await;
    assert!(sent.is_err_and(|e| e.is_timeout()), "the engine answered");
    let gone = std::time::Instant::now();
    let deadline = gone + Duration::from_secs(5);
    let stopped = loop {
        if let Some(at) = *engine.stopped.lock().unwrap() {
            break at;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "still transcribing 5 s after the client went"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    let after = stopped.saturating_duration_since(gone);
    println!(
        "stopped {:.0} ms after the client went",
        after.as_secs_f64() * 1e3
    );
    assert!(
        after < Duration::from_secs(1),
        "stopped {after:?} after the client went"
    );
    let _ = stop_server.send(());
    server.await.unwrap().unwrap();
}

/// Over a real socket: a `file` over the 25 MB limit answered `400` although the route
/// documents `413`; float samples that are not numbers are the client's bad file, `400`.
#[tokio::test]
async fn router_names_an_oversized_upload_and_non_finite_samples() {
    let (addr, server) = serve_pocketsphinx_router().await;
    let url = format!("http://{addr}{TRANSCRIPTIONS_PATH}");
    let http = reqwest::Client::new();
    let upload = |bytes: Vec<u8>| {
        let form = reqwest::multipart::Form::new().part(
            "file",
            reqwest::multipart::Part::bytes(bytes).file_name("a.wav"),
        );
        http.post(&url).multipart(form).send()
    };
    let response = upload(vec![0u8; 26 << 20]).await.unwrap();
    assert_eq!(response.status().as_u16(), 413);
    let body = response.text().await.unwrap();
    assert!(error_message(&body).contains("too large"), "{body}");

    let nan = test_support::signal::float_wav(&[f32::NAN; 4000], 16_000);
    let response = upload(nan).await.unwrap();
    assert_eq!(response.status().as_u16(), 400);
    let body = response.text().await.unwrap();
    assert!(
        error_message(&body).contains("not a finite number"),
        "{body}"
    );
    server.abort();
}
