//! The attacks of issue 11, tried as an outsider would, on loopback only, against the real
//! services (`cair::system`, and each service's own `run`): each is refused or bounded.
//! Times and CPU figures are printed (`cargo test -p cair --test security -- --nocapture`);
//! the assertions use generous bounds so a loaded machine does not make them flaky.
//!
//! Sites and tokens (no access across sites), session-log ownership and caps, retention,
//! the audit log and INFO logs without personal data: `tests/sites.rs`.

use std::io::Write as _;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

const GENERIC: &str = "00000000-0000-0000-0000-000000000000";

/// The whole system on free loopback ports, with its data directory (removed when dropped).
async fn start_system() -> (cair::system::System, tempfile::TempDir) {
    start_system_with(false).await
}

/// The same with session logs on.
async fn start_logging() -> (cair::system::System, tempfile::TempDir) {
    start_system_with(true).await
}

async fn start_system_with(session_logs: bool) -> (cair::system::System, tempfile::TempDir) {
    let data = tempfile::tempdir().unwrap();
    let system = cair::system::start(cair::system::SystemConfig {
        session_logs,
        ..cair::system::SystemConfig::on_free_ports(data.path())
    })
    .await
    .expect("the system starts");
    (system, data)
}

/// One client per test thread: building one loads the TLS roots (some 100 ms), which
/// would otherwise be timed with the request. No pooling, so no connection outlives the
/// test's runtime.
fn http() -> reqwest::Client {
    thread_local! {
        static CLIENT: reqwest::Client = reqwest::Client::builder()
            .no_proxy()
            .pool_max_idle_per_host(0)
            .build()
            .unwrap();
    }
    CLIENT.with(Clone::clone)
}

/// The answer's status and JSON body, asserting the body is an error with a request id.
async fn json_error(response: reqwest::Response) -> (u16, Value) {
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_owned();
    let text = response.text().await.unwrap();
    let body: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("status {status}: body is not JSON ({e}): {text:?}"));
    assert!(
        content_type.starts_with("application/json"),
        "{content_type}"
    );
    assert!(body["error"].is_string(), "{body}");
    assert!(body["detail"].is_string(), "{body}");
    assert!(body["request_id"].is_string(), "{body}");
    (status, body)
}

/// `GET /CAIR_hub`: a new session's dialogue state.
async fn start_session(hub: &str) -> Value {
    let answer: Value = http()
        .get(format!("{hub}/CAIR_hub"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    answer["dialogue_state"].clone()
}

fn turn_xml(pieces: &[(String, &str)]) -> String {
    dialogue_state::Turn {
        pieces: pieces
            .iter()
            .map(|(id, text)| dialogue_state::Piece::new(id.as_str(), *text, "1.0"))
            .collect(),
    }
    .to_xml()
}

/// One zlib `PUT /CAIR_hub`, as the robot sends it (no content type).
async fn put_turn(hub: &str, request: &Value) -> reqwest::Response {
    let body = pepper_client::compress(&serde_json::to_vec(request).unwrap());
    http()
        .put(format!("{hub}/CAIR_hub"))
        .body(body)
        .send()
        .await
        .unwrap()
}

/// A fresh client's whole first turn; its time.
async fn fresh_turn(hub: &str) -> Duration {
    let started = Instant::now();
    let state = start_session(hub).await;
    let request = json!({
        "client_sentence": turn_xml(&[("a1".into(), "ciao a tutti come state")]),
        "dialogue_state": state,
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    let response = put_turn(hub, &request).await;
    assert_eq!(response.status(), 200, "{:?}", response.text().await);
    started.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_turn_naming_five_thousand_speakers_is_refused_fast() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    let state = start_session(&hub).await;
    let ids: Vec<String> = (0..5000).map(|i| format!("s{i}")).collect();

    // A thin client's turn (the Hub counts): 5,000 pieces, each a new speaker.
    let pieces: Vec<(String, &str)> = ids.iter().map(|id| (id.clone(), "ciao")).collect();
    let request = json!({
        "client_sentence": turn_xml(&pieces),
        "dialogue_state": state,
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    let body = pepper_client::compress(&serde_json::to_vec(&request).unwrap());
    let parse_started = Instant::now();
    let _ = dialogue_state::ClientSentence::parse(request["client_sentence"].as_str().unwrap());
    println!(
        "(parsing its XML alone: {:.1} ms)",
        parse_started.elapsed().as_secs_f64() * 1e3
    );
    let started = Instant::now();
    let (status, error) = json_error(put_turn(&hub, &request).await).await;
    let elapsed = started.elapsed();
    println!(
        "5,000-speaker turn ({} bytes compressed): {status} {} in {:.1} ms",
        body.len(),
        error["error"],
        elapsed.as_secs_f64() * 1e3
    );
    assert!((400..500).contains(&status), "{error}");
    assert!(
        error["detail"].as_str().unwrap().contains("max_"),
        "{error}"
    );
    assert!(elapsed < Duration::from_secs(2), "{elapsed:?}");

    // The 2023 client's form: statistics with a 5,000-speaker mapping, a 3-piece turn.
    let mut stats = serde_json::to_value(dialogue_state::DialogueStatistics::default()).unwrap();
    stats["mapping_index_speaker"]
        .as_array_mut()
        .unwrap()
        .extend(ids.iter().map(|id| Value::from(id.as_str())));
    assert_eq!(stats["mapping_index_speaker"][0], GENERIC);
    let request = json!({
        "client_sentence": turn_xml(&[(ids[0].clone(), "ciao"), (ids[1].clone(), "ciao")]),
        "dialogue_state": start_session(&hub).await,
        "dialogue_statistics": stats,
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    let started = Instant::now();
    let (status, error) = json_error(put_turn(&hub, &request).await).await;
    let elapsed = started.elapsed();
    println!(
        "5,000-speaker statistics: {status} {} in {:.1} ms",
        error["error"],
        elapsed.as_secs_f64() * 1e3
    );
    assert!((400..500).contains(&status), "{error}");
    assert_eq!(error["error"], "turn_too_large", "{error}");

    // Three at once, and an honest client beside them.
    let attacks: Vec<_> = (0..3)
        .map(|_| {
            let (hub, request) = (hub.clone(), request.clone());
            tokio::spawn(async move { put_turn(&hub, &request).await.status().as_u16() })
        })
        .collect();
    let honest = fresh_turn(&hub).await;
    for attack in attacks {
        assert!((400..500).contains(&attack.await.unwrap()));
    }
    println!(
        "an honest first turn beside three such attacks: {:.1} ms",
        honest.as_secs_f64() * 1e3
    );
    assert!(honest < Duration::from_secs(5));
    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_thousand_idle_connections_leave_a_fresh_turn_answered() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    let mut idle = Vec::new();
    let mut refused = 0;
    for _ in 0..2000 {
        match TcpStream::connect(system.hub).await {
            Ok(stream) => idle.push(stream),
            Err(_) => refused += 1,
        }
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let elapsed = fresh_turn(&hub).await;
    println!(
        "{} idle connections open ({refused} refused at connect): a fresh turn in {:.1} ms",
        idle.len(),
        elapsed.as_secs_f64() * 1e3
    );
    assert!(elapsed < Duration::from_secs(1), "{elapsed:?}");
    drop(idle);
    system.shutdown().await.unwrap();
}

/// A Hub on its own, with a cap of 100 connections and a 1 s header timeout: 400 idle
/// connections (more than the cap, as under a low open-file limit) do not lock a fresh
/// client out, and an idle connection is closed after the timeout.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_the_connection_cap_the_longest_idle_goes_first() {
    let (system, _data) = start_system().await;
    let state = hub::AppState::new(hub::HubConfig {
        dialogue_manager_url: format!("http://{}", system.dialogue_manager),
        plan_manager_url: format!("http://{}", system.plan_manager),
        ..hub::HubConfig::default()
    })
    .unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address = listener.local_addr().unwrap();
    let protection = service_kit::protect::Protection {
        max_connections: 100,
        header_read_timeout: Duration::from_secs(1),
        ..Default::default()
    };
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(service_kit::protect::serve_protected(
        listener,
        hub::app(state),
        protection,
        async {
            let _ = stopped.await;
        },
    ));
    let hub = format!("http://{address}");
    let mut idle = Vec::new();
    for _ in 0..400 {
        idle.push(TcpStream::connect(address).await.unwrap());
    }
    let elapsed = fresh_turn(&hub).await;
    println!(
        "400 idle connections against a cap of 100: a fresh turn in {:.1} ms",
        elapsed.as_secs_f64() * 1e3
    );
    assert!(elapsed < Duration::from_secs(1), "{elapsed:?}");

    let mut slow = TcpStream::connect(address).await.unwrap();
    let started = Instant::now();
    let mut buf = [0u8; 16];
    let read = tokio::time::timeout(Duration::from_secs(5), slow.read(&mut buf)).await;
    println!(
        "a connection that sends nothing is closed after {:.2} s",
        started.elapsed().as_secs_f64()
    );
    assert!(matches!(read, Ok(Ok(0)) | Ok(Err(_))), "{read:?}");
    let _ = stop.send(());
    server.await.unwrap().unwrap();
    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn browsers_are_kept_out() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    let client = http();

    // DNS rebinding: the name is the attacker's, the address ours.
    let response = client
        .get(format!("{hub}/CAIR_hub"))
        .header("host", format!("rebind.evil.example:{}", system.hub.port()))
        .send()
        .await
        .unwrap();
    let (status, error) = json_error(response).await;
    println!("foreign Host: {status} {}", error["error"]);
    assert_eq!(status, 421);
    // `localhost` and IP literals are fine.
    let response = client
        .get(format!("{hub}/health"))
        .header("host", format!("localhost:{}", system.hub.port()))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);

    // A cross-site form POST: refused by its Origin, and by its content type.
    let form = client
        .post(format!("{hub}/api/v1/sessions"))
        .header("origin", "http://evil.example")
        .header("content-type", "application/x-www-form-urlencoded")
        .body("language=en")
        .send()
        .await
        .unwrap();
    let (status, error) = json_error(form).await;
    println!("cross-site form POST: {status} {}", error["error"]);
    assert_eq!(status, 403);
    assert!(form_has_no_cors(&client, &hub).await);
    let no_origin_form = client
        .post(format!("{hub}/api/v1/sessions"))
        .header("content-type", "text/plain")
        .body("{}")
        .send()
        .await
        .unwrap();
    let (status, _) = json_error(no_origin_form).await;
    assert_eq!(status, 415);

    // The robots' compat API is unchanged: GET starts a session, PUT takes zlib.
    let elapsed = fresh_turn(&hub).await;
    println!(
        "robot compat turn still works: {:.1} ms",
        elapsed.as_secs_f64() * 1e3
    );
    system.shutdown().await.unwrap();
}

/// No CORS header is given to a foreign origin, even on a GET.
async fn form_has_no_cors(client: &reqwest::Client, hub: &str) -> bool {
    let response = client
        .get(format!("{hub}/openapi.json"))
        .header("origin", "http://evil.example")
        .send()
        .await
        .unwrap();
    !response
        .headers()
        .contains_key("access-control-allow-origin")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_error_is_json_with_a_request_id() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    let client = http();
    let cases: Vec<(&str, reqwest::RequestBuilder, u16)> = vec![
        ("unknown route", client.get(format!("{hub}/nope")), 404),
        (
            "wrong method",
            client.delete(format!("{hub}/CAIR_hub")),
            405,
        ),
        (
            "bad query",
            client.get(format!("{hub}/CAIR_hub?seed=abc")),
            400,
        ),
        (
            "body over the limit",
            client
                .put(format!("{hub}/CAIR_hub"))
                .body(vec![b'x'; 2 << 20]),
            413,
        ),
        (
            "not zlib",
            client.put(format!("{hub}/CAIR_hub")).body("hello"),
            400,
        ),
        (
            "bad JSON",
            client
                .post(format!("{hub}/api/v1/turns"))
                .header("content-type", "application/json")
                .body("{"),
            400,
        ),
        (
            "dialogue manager bad body",
            client
                .post(format!("http://{}/turn", system.dialogue_manager))
                .header("content-type", "application/json")
                .body("[]"),
            422,
        ),
        (
            "plan manager unknown route",
            client.get(format!("http://{}/x", system.plan_manager)),
            404,
        ),
    ];
    for (what, request, expected) in cases {
        let response = request.send().await.unwrap();
        let id_header = response
            .headers()
            .get("x-request-id")
            .map(|v| v.to_str().unwrap().to_owned());
        let (status, body) = json_error(response).await;
        println!("{what}: {status} {}", body["error"]);
        assert_eq!(status, expected, "{what}: {body}");
        assert_eq!(id_header.as_deref(), body["request_id"].as_str());
    }

    // A 5xx names its problem but no internal detail (here: the Dialogue Manager's address).
    let state = hub::AppState::new(hub::HubConfig {
        dialogue_manager_url: "http://127.0.0.1:9".into(),
        plan_manager_url: "http://127.0.0.1:9".into(),
        ..hub::HubConfig::default()
    })
    .unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(hub::run(listener, state, async {
        let _ = stopped.await;
    }));
    let response = client
        .get(format!("http://{address}/CAIR_hub"))
        .send()
        .await
        .unwrap();
    let (status, body) = json_error(response).await;
    println!("upstream down: {status} {body}");
    assert_eq!(status, 503);
    assert!(!body.to_string().contains("127.0.0.1"), "{body}");
    let _ = stop.send(());
    server.await.unwrap().unwrap();
    system.shutdown().await.unwrap();
}

/// No answer is kept by a cache: dialogue states, names and transcripts pass through them.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn answers_are_marked_for_no_cache() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    let mut urls = vec![
        format!("{hub}/CAIR_hub"),
        format!("{hub}/health"),
        format!("{hub}/nope"),
        format!("http://{}/health", system.dialogue_manager),
    ];
    if let Some(registration) = system.registration {
        urls.push(format!("http://{registration}/profiles"));
    }
    for url in urls {
        let response = http().get(&url).send().await.unwrap();
        let cache = response.headers().get("cache-control").cloned();
        println!("{url}: {} {cache:?}", response.status());
        assert_eq!(
            cache.as_ref().and_then(|v| v.to_str().ok()),
            Some("no-store"),
            "{url}"
        );
    }
    system.shutdown().await.unwrap();
}

/// An error that quotes what the client sent quotes a bounded part of it: a megabyte of
/// language went back whole, or (over the error rewriter's buffer) lost its error name.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_error_quoting_a_megabyte_quotes_a_bounded_part() {
    let (system, _data) = start_system().await;
    let hub = system.hub_url();
    for length in [3_000, 1_000_000] {
        let response = http()
            .get(format!("{hub}/CAIR_hub/start"))
            .json(&json!({"language": "x".repeat(length)}))
            .send()
            .await
            .unwrap();
        let (status, body) = json_error(response).await;
        let detail = body["detail"].as_str().unwrap();
        println!(
            "language of {length} characters: {status} {}, detail of {} characters",
            body["error"],
            detail.len()
        );
        assert_eq!(status, 400, "{body}");
        assert_eq!(body["error"], "unknown_language");
        assert!(detail.starts_with("unknown language \"xxx"), "{detail:.80}");
        assert!(detail.len() < 1_100, "detail of {} bytes", detail.len());
        assert!(detail.ends_with("characters in all)"), "{detail:.80}");
    }
    system.shutdown().await.unwrap();
}

/// Over the concurrent-request limit a service answers 503 with `Retry-After` at once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_the_request_limit_the_answer_is_503_with_retry_after() {
    let router = axum::Router::new().route(
        "/slow",
        axum::routing::get(|| async {
            tokio::time::sleep(Duration::from_millis(800)).await;
            "done"
        }),
    );
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address: SocketAddr = listener.local_addr().unwrap();
    let protection = service_kit::protect::Protection {
        max_concurrent_requests: 2,
        ..Default::default()
    };
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(service_kit::protect::serve_protected(
        listener,
        router,
        protection,
        async {
            let _ = stopped.await;
        },
    ));
    let url = format!("http://{address}/slow");
    let busy: Vec<_> = (0..2)
        .map(|_| {
            let url = url.clone();
            tokio::spawn(async move { http().get(url).send().await.unwrap().status().as_u16() })
        })
        .collect();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let started = Instant::now();
    let response = http().get(&url).send().await.unwrap();
    let elapsed = started.elapsed();
    let retry_after = response.headers().get("retry-after").cloned();
    let (status, body) = json_error(response).await;
    println!(
        "third request over a limit of 2: {status} {} in {:.1} ms",
        body["error"],
        elapsed.as_secs_f64() * 1e3
    );
    assert_eq!(status, 503);
    assert_eq!(retry_after.unwrap(), "1");
    for b in busy {
        assert_eq!(b.await.unwrap(), 200);
    }
    let _ = stop.send(());
    server.await.unwrap().unwrap();
}

/// CPU seconds this process has used (Linux `/proc/self/stat`, user + system).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .unwrap()
        .1
        .split_whitespace()
        .collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / 100.0
}

/// A voiced-like signal (150 Hz harmonics, syllable-rate loudness) broken by pauses, so
/// the recorder cuts it into many speech segments.
fn long_wav(seconds: usize, rate: u32) -> Vec<u8> {
    let n = seconds * rate as usize;
    let mut samples = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / f64::from(rate);
        let in_pause = t % 3.0 > 2.2;
        let syllable = 0.5 + 0.5 * (2.0 * std::f64::consts::PI * 4.0 * t).sin();
        let voice: f64 = (1..8)
            .map(|h| (2.0 * std::f64::consts::PI * 150.0 * h as f64 * t).sin() / h as f64)
            .sum();
        let x = if in_pause {
            0.0
        } else {
            0.25 * syllable * voice
        };
        samples.push(x as f32);
    }
    speech::audio::write_wav_16bit(&speech::audio::Audio::new(samples, rate))
}

async fn start_recorder() -> Option<(
    SocketAddr,
    tokio::sync::oneshot::Sender<()>,
    tokio::task::JoinHandle<std::io::Result<()>>,
)> {
    let engine = match speech_to_text::build_engine(&speech_to_text::SttConfig::default()) {
        Ok(engine) => engine,
        Err(error) => {
            println!("SKIPPED: no speech-to-text engine ({error})");
            return None;
        }
    };
    let state = audio_recorder::AppState::new(
        audio_recorder::RecorderConfig {
            // No Registration service: every segment gets the generic speaker at once.
            registration_url: "http://127.0.0.1:9".into(),
            ..audio_recorder::RecorderConfig::default()
        },
        std::sync::Arc::from(engine),
    )
    .unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let address = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(audio_recorder::run(listener, state, async {
        let _ = stopped.await;
    }));
    Some((address, stop, server))
}

fn wav_request(wav: &[u8]) -> Vec<u8> {
    let mut request = Vec::new();
    write!(
        request,
        "POST /turn HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: audio/wav\r\nContent-Length: {}\r\n\r\n",
        wav.len()
    )
    .unwrap();
    request.extend_from_slice(wav);
    request
}

/// The 599 s WAV of the issue is over the turn's audio limit: refused before any work.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_599_second_wav_is_refused_at_once() {
    let Some((address, stop, server)) = start_recorder().await else {
        return;
    };
    let wav = long_wav(599, 11_025);
    let (cpu_before, started) = (cpu_seconds(), Instant::now());
    let response = http()
        .post(format!("http://{address}/turn"))
        .header("content-type", "audio/wav")
        .body(wav)
        .send()
        .await
        .unwrap();
    let (status, body) = json_error(response).await;
    println!(
        "599 s WAV: {status} {} in {:.1} ms, {:.2} CPU s",
        body["error"],
        started.elapsed().as_secs_f64() * 1e3,
        cpu_seconds() - cpu_before
    );
    assert_eq!(body["error"], "audio_too_long");
    assert!((400..500).contains(&status));
    let _ = stop.send(());
    server.await.unwrap().unwrap();
}

/// A long WAV within the limit whose client goes away: the work stops.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_abandoned_long_wav_stops_costing_cpu() {
    let Some((address, stop, server)) = start_recorder().await else {
        return;
    };
    let wav = long_wav(115, 16_000);
    let request = wav_request(&wav);
    let cpu_at_send = cpu_seconds();
    let mut stream = TcpStream::connect(address).await.unwrap();
    stream.write_all(&request).await.unwrap();
    // Let it work a while, then go away.
    tokio::time::sleep(Duration::from_secs(4)).await;
    println!(
        "115 s WAV: CPU while the client waited 4 s: {:.2} s",
        cpu_seconds() - cpu_at_send
    );
    let (cpu_at_close, closed) = (cpu_seconds(), Instant::now());
    drop(stream);
    // Sampled every 100 ms until 1.5 s pass with under 0.02 CPU s in each sample: the last busy
    // sample says when the work stopped. Without the fix every one of the turn's ~40 segments is
    // transcribed (tens of CPU seconds); with it a segment in speech-to-text stops at its next
    // step (Whisper: before encoding, detecting or decoding a window).
    let step = Duration::from_millis(100);
    let (mut last, mut last_busy, mut quiet_since) = (cpu_at_close, Duration::ZERO, Instant::now());
    while quiet_since.elapsed() < Duration::from_millis(1500) {
        tokio::time::sleep(step).await;
        let now = cpu_seconds();
        if now - last >= 0.02 {
            last_busy = closed.elapsed();
            quiet_since = Instant::now();
        }
        last = now;
        assert!(
            closed.elapsed() < Duration::from_secs(45),
            "still busy 45 s after the client went"
        );
    }
    println!(
        "115 s WAV abandoned: last busy {:.2} s after the client went, {:.2} CPU s in all",
        last_busy.as_secs_f64(),
        cpu_seconds() - cpu_at_close
    );
    // A bound far above the target (1 s) and far below the whole turn's work.
    assert!(
        last_busy < Duration::from_secs(10),
        "busy for {last_busy:?} after the client went"
    );
    let _ = stop.send(());
    server.await.unwrap().unwrap();
}

/// A retried turn (the same request twice, as a client does after a timeout) is logged once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_retried_turn_is_logged_once() {
    let (system, data_dir) = start_logging().await;
    let hub = system.hub_url();
    let request = json!({
        "client_sentence": turn_xml(&[("a1".into(), "ciao a tutti come state")]),
        "dialogue_state": start_session(&hub).await,
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    for _ in 0..3 {
        assert_eq!(put_turn(&hub, &request).await.status(), 200);
    }
    let dir = data_dir.path().join("sessions");
    let mut turns = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "jsonl") {
            continue; // the Hub's session key
        }
        let text = std::fs::read_to_string(path).unwrap();
        turns += text
            .lines()
            .filter(|l| l.contains("\"turn\"") && !l.contains("session_start"))
            .count();
    }
    println!("one turn sent three times: {turns} turn record(s) logged");
    assert_eq!(turns, 1);
    system.shutdown().await.unwrap();
}

/// The statistics a careless or hostile robot could send, to the real system (session logs on,
/// so the logged window totals are computed too): counts at `u64::MAX`, means near `f64::MAX`,
/// a new voice at the speaker limit. Each is a 4xx naming the field or the limit, or a normal
/// answer; never a dropped connection (a panic in the handler), wrapped counts, or statistics
/// holding `null` that the robot could not send back.
mod hostile_statistics {
    use super::*;

    const A: &str = "52e6b438-f2a7-4269-8651-0c5ca6a3a450";
    const B: &str = "128b2f33-d23f-4892-8181-95315d9dc9f8";

    /// Statistics of the generic speaker and `others`, all zero.
    fn statistics_of(others: &[String]) -> Value {
        let n = others.len() + 1;
        let mut ids = vec![GENERIC.to_owned()];
        ids.extend(others.iter().cloned());
        json!({
            "mapping_index_speaker": ids,
            "same_turn": vec![vec![0; n]; n],
            "successive_turn": vec![vec![0; n]; n],
            "average_topic_distance": vec![vec![0.0; n]; n],
            "speakers_turns": vec![0; n],
            "a_priori_prob": vec![0.0; n],
            "moving_window": [],
            "latest_turns": [],
        })
    }

    fn statistics() -> Value {
        statistics_of(&[A.to_owned(), B.to_owned()])
    }

    /// A 2023-client turn after B spoke on School: A then B talk about football. With
    /// `hub_counts`, the state says the Hub counts the session's turns.
    async fn body(hub: &str, statistics: Value, hub_counts: bool) -> Value {
        let mut state = start_session(hub).await;
        if hub_counts {
            state["statistics_owner"] = json!("hub");
        }
        json!({
            "client_sentence": turn_xml(&[(A.into(), "i love football"), (B.into(), "me too")]),
            "dialogue_state": state,
            "dialogue_statistics": statistics,
            "prev_speaker_info": {"id": B, "topic": "School"},
        })
    }

    /// Status and JSON body; a dropped connection fails the test.
    async fn put(hub: &str, body: &Value) -> (u16, Value) {
        let response = put_turn(hub, body).await;
        let status = response.status().as_u16();
        (status, response.json().await.unwrap())
    }

    fn assert_refused(status: u16, answer: &Value, field: &str) {
        assert_eq!(status, 422, "{answer}");
        assert_eq!(answer["error"], "invalid_dialogue", "{answer}");
        let detail = answer["detail"].as_str().unwrap();
        assert!(detail.contains(field), "{detail}");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn counts_at_u64_max_are_refused_naming_the_field() {
        let (system, _data) = start_logging().await;
        let hub = system.hub_url();
        // The Hub counts this session's turns: the A → B transition cannot be counted.
        let mut stats = statistics();
        stats["same_turn"][1][2] = json!(u64::MAX);
        let (status, answer) = put(&hub, &body(&hub, stats, true).await).await;
        assert_refused(status, &answer, "same_turn[1][2]");

        let mut stats = statistics();
        stats["speakers_turns"][1] = json!(u64::MAX);
        let (status, answer) = put(&hub, &body(&hub, stats, true).await).await;
        assert_refused(status, &answer, "speakers_turns[1]");

        // The client counts: its counts are only read, and the turn is answered and logged.
        let mut stats = statistics();
        stats["speakers_turns"] = json!([0, u64::MAX, u64::MAX]);
        stats["successive_turn"][2][1] = json!(1);
        let entry = json!({"profile_id": A, "speaking_time": 1, "number_of_words": u64::MAX});
        stats["moving_window"] = json!([entry, entry]);
        let (status, answer) = put(&hub, &body(&hub, stats, false).await).await;
        assert_eq!(status, 200, "{answer}");
        system.shutdown().await.unwrap();
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_topic_distance_mean_that_overflows_is_refused_not_sent_as_null() {
        let (system, _data) = start_logging().await;
        let hub = system.hub_url();
        let mut stats = statistics();
        for row in 0..3 {
            for col in 0..3 {
                stats["average_topic_distance"][row][col] = json!(1.7e308);
                stats["successive_turn"][row][col] = json!(5);
            }
        }
        let (status, answer) = put(&hub, &body(&hub, stats, false).await).await;
        assert_refused(status, &answer, "average_topic_distance[2][1]");

        // A representable mean is averaged in (School to the turn's topic, whatever the
        // ontology's distance), and every number goes back as a number.
        let mut stats = statistics();
        stats["successive_turn"][2][1] = json!(2);
        stats["average_topic_distance"][2][1] = json!(1.0);
        let (status, answer) = put(&hub, &body(&hub, stats, false).await).await;
        assert_eq!(status, 200, "{answer}");
        let cells = &answer["dialogue_statistics"]["average_topic_distance"];
        for row in cells.as_array().unwrap() {
            for cell in row.as_array().unwrap() {
                assert!(cell.as_f64().is_some_and(f64::is_finite), "{cells}");
            }
        }
        system.shutdown().await.unwrap();
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_new_voice_at_the_speaker_limit_is_refused_before_the_session_breaks() {
        let (system, _data) = start_logging().await;
        let hub = system.hub_url();
        let max = hub::limits::TurnLimits::default().max_speakers;
        let voices = |n: usize| (1..n).map(|i| format!("speaker-{i}")).collect::<Vec<_>>();
        let mut state = start_session(&hub).await;
        state["statistics_owner"] = json!("hub");
        let spoken_by = |statistics: Value, state: Value, speaker: &str| {
            json!({
                "client_sentence": turn_xml(&[(speaker.into(), "hello there")]),
                "dialogue_state": state,
                "dialogue_statistics": statistics,
            })
        };

        // At the limit, a new voice would give statistics the next turn is refused for.
        let full = spoken_by(statistics_of(&voices(max)), state.clone(), "a-new-voice");
        let (status, answer) = put(&hub, &full).await;
        assert_eq!(status, 413, "{answer}");
        assert_eq!(answer["error"], "turn_too_large", "{answer}");
        assert!(
            answer["detail"].as_str().unwrap().contains("max_speakers"),
            "{answer}"
        );

        // One under it, the new voice joins; the answer's statistics are at the limit and the
        // session goes on with a known voice.
        let one_under = spoken_by(statistics_of(&voices(max - 1)), state, "a-new-voice");
        let (status, answer) = put(&hub, &one_under).await;
        assert_eq!(status, 200, "{answer}");
        let speakers = &answer["dialogue_statistics"]["mapping_index_speaker"];
        assert_eq!(speakers.as_array().unwrap().len(), max, "{speakers}");
        let next = spoken_by(
            answer["dialogue_statistics"].clone(),
            answer["dialogue_state"].clone(),
            "speaker-1",
        );
        let (status, answer) = put(&hub, &next).await;
        assert_eq!(status, 200, "{answer}");
        system.shutdown().await.unwrap();
    }
}
