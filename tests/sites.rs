//! Sites and tokens (issue 11, points 1, 4 and 5), against the real services on loopback
//! ports with real SQLite files and session logs: a token sees and changes only its own
//! site's profiles, sessions and logs; identification compares only against its site's
//! voices; a session's log is written only by the client that opened it; caps on sessions
//! and log bytes; retention; the audit log; a data subject's export and erasure.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use serde_json::{Value, json};
use service_kit::auth::{Auth, hash_token};

const GENERIC: &str = "00000000-0000-0000-0000-000000000000";

/// Two sites' tokens, as `cair auth token` would make them.
struct Tokens {
    a_robot: String,
    a_enrol: String,
    a_admin: String,
    b_robot: String,
    b_staff: String,
}

fn tokens() -> Tokens {
    let t = service_kit::auth::new_token;
    Tokens {
        a_robot: t(),
        a_enrol: t(),
        a_admin: t(),
        b_robot: t(),
        b_staff: t(),
    }
}

fn auth_file(t: &Tokens, extra_b: &str) -> String {
    let token = |name: &str, token: &str, scopes: &str| {
        format!(
            "[[site.token]]\nname = \"{name}\"\nsha256 = \"{}\"\nscopes = {scopes}\n",
            hash_token(token)
        )
    };
    format!(
        "[[site]]\nname = \"school-a\"\n{}{}{}\n[[site]]\nname = \"school-b\"\n{extra_b}\n{}{}",
        token("pepper", &t.a_robot, "[\"robot\"]"),
        token("enrolment-desk", &t.a_enrol, "[\"enrol\"]"),
        token("office", &t.a_admin, "[\"admin\"]"),
        token("nao", &t.b_robot, "[\"robot\"]"),
        token("office", &t.b_staff, "[\"admin\", \"enrol\"]"),
    )
}

/// The system with the two sites of [`auth_file`], default caps, no retention.
async fn start_with_sites(data_dir: &Path, t: &Tokens) -> cair::system::System {
    start(
        data_dir,
        &auth_file(t, ""),
        hub::session_log::SiteLimits::default(),
        None,
    )
    .await
}

async fn start(
    data_dir: &Path,
    auth: &str,
    limits: hub::session_log::SiteLimits,
    retention: Option<Duration>,
) -> cair::system::System {
    cair::system::start(cair::system::SystemConfig {
        session_logs: true,
        auth: Some(Arc::new(Auth::parse(auth, "test").unwrap())),
        site_limits: limits,
        retention,
        ..cair::system::SystemConfig::on_free_ports(data_dir)
    })
    .await
    .expect("the system starts")
}

fn http() -> reqwest::Client {
    reqwest::Client::builder()
        .no_proxy()
        .pool_max_idle_per_host(0)
        .build()
        .unwrap()
}

/// Status and JSON body of `request` to `url`.
async fn answer(url: &str, request: reqwest::RequestBuilder) -> (u16, Value) {
    let response = request.send().await.unwrap();
    let status = response.status().as_u16();
    let text = response.text().await.unwrap();
    let value = serde_json::from_str(&text)
        .unwrap_or_else(|_| panic!("{url}: not JSON ({status}): {text}"));
    (status, value)
}

/// Status and JSON body of a request with an optional bearer token.
async fn call(
    method: reqwest::Method,
    url: &str,
    token: Option<&str>,
    body: Option<Value>,
) -> (u16, Value) {
    let mut request = http().request(method, url);
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    if let Some(body) = body {
        request = request.json(&body);
    }
    answer(url, request).await
}

/// Status and JSON body of `POST url` with a WAV body and an optional bearer token.
async fn post_wav(url: &str, token: Option<&str>, wav: Vec<u8>) -> (u16, Value) {
    let mut request = http()
        .post(url)
        .header("content-type", "audio/wav")
        .body(wav);
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    answer(url, request).await
}

async fn get(url: &str, token: Option<&str>) -> (u16, Value) {
    call(reqwest::Method::GET, url, token, None).await
}

fn turn_xml(pieces: &[(&str, &str)]) -> String {
    dialogue_state::Turn {
        pieces: pieces
            .iter()
            .map(|(id, text)| dialogue_state::Piece::new(*id, *text, "1.5"))
            .collect(),
    }
    .to_xml()
}

/// One zlib `PUT /CAIR_hub` at `base` (which may carry the `/site/TOKEN` prefix).
async fn put_turn(base: &str, token: Option<&str>, state: &Value, text: &str) -> (u16, Value) {
    let request = json!({
        "client_sentence": turn_xml(&[("a1", text)]),
        "dialogue_state": state,
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    let body = pepper_client::compress(&serde_json::to_vec(&request).unwrap());
    let mut put = http().put(format!("{base}/CAIR_hub")).body(body);
    if let Some(token) = token {
        put = put.bearer_auth(token);
    }
    answer(base, put).await
}

fn logs(dir: &Path) -> Vec<PathBuf> {
    hub::session_log::log_files(dir).unwrap_or_default()
}

/// `cair ARGS --data-dir DATA`: its exit code, stdout and stderr.
fn cair_on(data: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(args)
        .arg("--data-dir")
        .arg(data)
        .output()
        .unwrap();
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn wav(speaker: &str, indices: std::ops::Range<usize>) -> Vec<u8> {
    test_support::voice::wav(
        &test_support::fsdd::digits(speaker, indices, 16_000),
        16_000,
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_token_sees_and_changes_only_its_own_site() {
    let data = tempfile::tempdir().unwrap();
    let t = tokens();
    let system = start_with_sites(data.path(), &t).await;
    let hub = system.hub_url();
    let reg = format!("http://{}", system.registration.expect("registration runs"));

    // No token, an unknown one, a token without the scope: 401, 401, 403, all JSON.
    let (status, body) = get(&format!("{hub}/CAIR_hub"), None).await;
    assert_eq!(
        (status, body["error"].as_str()),
        (401, Some("token_required"))
    );
    let (status, body) = get(
        &format!("{reg}/profiles"),
        Some("cair_0123456789abcdef0123"),
    )
    .await;
    assert_eq!((status, body["error"].as_str()), (401, Some("bad_token")));
    let (status, body) = get(&format!("{reg}/profiles"), Some(&t.a_robot)).await;
    assert_eq!(
        (status, body["error"].as_str()),
        (403, Some("scope_required"))
    );
    assert!(body["request_id"].is_string(), "{body}");
    let (status, _) = call(
        reqwest::Method::DELETE,
        &format!("{reg}/profiles"),
        Some(&t.a_enrol),
        None,
    )
    .await;
    assert_eq!(status, 403, "enrol may not delete everything");
    assert_eq!(get(&format!("{hub}/health"), None).await.0, 200);

    // Site A enrols Ada through the path form (as a client that knows only a base URL).
    let a_enrol_base = format!("{reg}/site/{}", t.a_enrol);
    let ada = test_support::voice::enroll(&http(), &a_enrol_base, "jackson").await;
    let (status, listed) = get(&format!("{reg}/profiles"), Some(&t.a_admin)).await;
    assert_eq!(status, 200);
    assert_eq!(listed["profiles"].as_array().unwrap().len(), 1);

    // Site B sees nothing of it and cannot change it.
    let b = Some(t.b_staff.as_str());
    let (_, listed) = get(&format!("{reg}/profiles"), b).await;
    assert!(
        listed["profiles"].as_array().unwrap().is_empty(),
        "{listed}"
    );
    assert_eq!(get(&format!("{reg}/profiles/{ada}"), b).await.0, 404);
    let (status, _) = call(
        reqwest::Method::PATCH,
        &format!("{reg}/profiles/{ada}"),
        b,
        Some(json!({"name": "Mallory"})),
    )
    .await;
    assert_eq!(status, 404);
    let (status, _) = post_wav(
        &format!("{reg}/profiles/{ada}/enrollment"),
        Some(&t.b_staff),
        wav("nicolas", 5..13),
    )
    .await;
    assert_eq!(status, 404, "enrolling into another site's profile");
    let (status, _) = call(
        reqwest::Method::DELETE,
        &format!("{reg}/profiles/{ada}"),
        b,
        None,
    )
    .await;
    assert_eq!(status, 404);
    let (_, wiped) = call(reqwest::Method::DELETE, &format!("{reg}/profiles"), b, None).await;
    assert_eq!(wiped["deleted"], 0);
    let (_, ada_now) = get(&format!("{reg}/profiles/{ada}"), Some(&t.a_enrol)).await;
    assert_eq!(
        ada_now["name"], "jackson",
        "A's profile unchanged: {ada_now}"
    );

    // Identification compares only against the caller's site's voices.
    let probe = wav("jackson", 0..4);
    let identify = format!("{reg}/identify");
    let (status, as_a) = post_wav(&identify, Some(&t.a_robot), probe.clone()).await;
    assert_eq!(status, 200, "{as_a}");
    assert_eq!(as_a["profile_id"], ada.as_str(), "{as_a}");
    let (status, as_b) = post_wav(&identify, Some(&t.b_robot), probe.clone()).await;
    assert_eq!(status, 200, "{as_b}");
    assert_eq!(as_b["profile_id"], GENERIC, "{as_b}");
    assert!(as_b["ranking"].as_array().unwrap().is_empty(), "{as_b}");

    // The same through the Audio Recorder, which passes the robot's token on.
    let recorder = system.audio_recorder.expect("the audio recorder runs");
    let turn_url = format!("http://{recorder}/turn");
    let ids = |answer: &Value| -> Vec<String> {
        answer["pieces"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|p| p["profile_id"].as_str().map(str::to_owned))
            .collect()
    };
    let (status, a_turn) = post_wav(&turn_url, Some(&t.a_robot), probe.clone()).await;
    assert_eq!(status, 200, "{a_turn}");
    let (status, b_turn) = post_wav(&turn_url, Some(&t.b_robot), probe.clone()).await;
    assert_eq!(status, 200, "{b_turn}");
    println!(
        "recorder, site A: {:?}; site B: {:?}",
        ids(&a_turn),
        ids(&b_turn)
    );
    assert!(ids(&a_turn).contains(&ada), "{a_turn}");
    assert!(!ids(&b_turn).contains(&ada), "{b_turn}");
    assert_eq!(post_wav(&turn_url, None, probe.clone()).await.0, 401);

    // Sessions: site A's robot, through the path prefix; its log is in A's folder.
    let a_base = format!("{hub}/site/{}", t.a_robot);
    let (status, start) = get(&format!("{a_base}/CAIR_hub"), None).await;
    assert_eq!(status, 200, "{start}");
    let state = start["dialogue_state"].clone();
    let (status, answer) = put_turn(&a_base, None, &state, "ciao a tutti come state").await;
    assert_eq!(status, 200, "{answer}");
    let a_dir = data.path().join("sessions").join("school-a");
    let a_logs = logs(&a_dir);
    assert_eq!(a_logs.len(), 1);
    let session_id = state["session"]["id"].as_str().unwrap().to_owned();
    let before = std::fs::read(&a_logs[0]).unwrap();

    // Site B's robot with A's state: refused, nothing written anywhere.
    let (status, refused) = put_turn(&hub, Some(&t.b_robot), &state, "scrivo nel tuo log").await;
    assert_eq!(
        (status, refused["error"].as_str()),
        (403, Some("session_not_yours"))
    );
    // A forged state (another id under A's seal) is refused too, even for A's token.
    let mut forged = answer["dialogue_state"].clone();
    forged["session"]["id"] = json!(uuid::Uuid::new_v4().to_string());
    let (status, _) = put_turn(&hub, Some(&t.a_robot), &forged, "un turno falso").await;
    assert_eq!(status, 403);
    assert_eq!(std::fs::read(&a_logs[0]).unwrap(), before);
    assert!(logs(&data.path().join("sessions").join("school-b")).is_empty());
    assert_eq!(logs(&a_dir).len(), 1);

    // The dashboard's data: A's admin sees the session, B's does not, A's robot may not look.
    let sessions_url = format!("{hub}/dashboard/api/sessions");
    let (_, a_sessions) = get(&sessions_url, Some(&t.a_admin)).await;
    assert_eq!(
        a_sessions[0]["session_id"],
        session_id.as_str(),
        "{a_sessions}"
    );
    let (_, b_sessions) = get(&sessions_url, Some(&t.b_staff)).await;
    assert_eq!(b_sessions, json!([]));
    assert_eq!(
        get(&format!("{sessions_url}/{session_id}"), Some(&t.b_staff))
            .await
            .0,
        404
    );
    assert_eq!(get(&sessions_url, Some(&t.a_robot)).await.0, 403);
    // The page itself is public; its data needs the token (the prefix form works).
    let page = http().get(format!("{hub}/dashboard")).send().await.unwrap();
    assert_eq!(page.status(), 200);
    let (status, shown) = get(
        &format!(
            "{hub}/site/{}/dashboard/api/sessions/{session_id}",
            t.a_admin
        ),
        None,
    )
    .await;
    assert_eq!(status, 200);
    assert_eq!(shown["profiles"][&ada]["name"], "jackson", "{shown}");

    // The audit log: who changed what, per site, with no values.
    let (status, audit) = get(&format!("{reg}/audit"), Some(&t.a_admin)).await;
    assert_eq!(status, 200);
    let entries = audit["audit"].as_array().unwrap();
    let actions: Vec<(&str, &str)> = entries
        .iter()
        .map(|e| (e["actor"].as_str().unwrap(), e["action"].as_str().unwrap()))
        .collect();
    println!("site A audit: {actions:?}");
    assert_eq!(actions[0], ("school-a/enrolment-desk", "create"));
    assert!(
        actions[1..]
            .iter()
            .all(|a| *a == ("school-a/enrolment-desk", "enrol"))
    );
    assert!(!audit.to_string().contains("jackson"), "{audit}");
    let (_, b_audit) = get(&format!("{reg}/audit"), Some(&t.b_staff)).await;
    let b_actions: Vec<&str> = b_audit["audit"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["action"].as_str().unwrap())
        .collect();
    assert_eq!(
        b_actions,
        ["delete_all"],
        "B's attempts left only its own empty wipe"
    );

    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn caps_on_sessions_and_log_bytes_per_site() {
    let data = tempfile::tempdir().unwrap();
    let t = tokens();
    // Site B has its own cap of 2 sessions; A the server's default of 3 sessions.
    let system = start(
        data.path(),
        &auth_file(&t, "max_sessions = 2"),
        hub::session_log::SiteLimits {
            max_sessions: 3,
            max_log_bytes: 1 << 30,
        },
        None,
    )
    .await;
    let hub = system.hub_url();
    let new_session = |token: String| {
        let hub = hub.clone();
        async move { get(&format!("{hub}/CAIR_hub"), Some(&token)).await }
    };
    for i in 0..2 {
        let (status, start) = new_session(t.b_robot.clone()).await;
        assert_eq!(status, 200, "{start}");
        let (status, _) = put_turn(&hub, Some(&t.b_robot), &start["dialogue_state"], "ciao").await;
        assert_eq!(status, 200, "session {i}");
    }
    let (status, refused) = new_session(t.b_robot.clone()).await;
    assert_eq!(
        (status, refused["error"].as_str()),
        (429, Some("site_quota_exceeded"))
    );
    assert!(
        refused["detail"].as_str().unwrap().contains('2'),
        "{refused}"
    );
    // Site A is not affected by B's cap.
    let (status, a_start) = new_session(t.a_robot.clone()).await;
    assert_eq!(status, 200);
    let (status, a_turn) = put_turn(
        &hub,
        Some(&t.a_robot),
        &a_start["dialogue_state"],
        "ciao a tutti",
    )
    .await;
    assert_eq!(status, 200);
    system.shutdown().await.unwrap();

    // Bytes: a cap just under what one turn writes stops the second turn, named.
    let a_dir = data.path().join("sessions").join("school-a");
    let used: u64 = logs(&a_dir)
        .iter()
        .map(|p| p.metadata().unwrap().len())
        .sum();
    let system = start(
        data.path(),
        &auth_file(&t, ""),
        hub::session_log::SiteLimits {
            max_sessions: 100,
            max_log_bytes: used,
        },
        None,
    )
    .await;
    let hub = system.hub_url();
    let (status, refused) = put_turn(
        &hub,
        Some(&t.a_robot),
        &a_turn["dialogue_state"],
        "e adesso",
    )
    .await;
    assert_eq!(status, 429, "{refused}");
    assert!(
        refused["detail"].as_str().unwrap().contains("bytes"),
        "{refused}"
    );
    // (A 429, not a 403: the session key survived the restart, so the seal still holds.)
    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_deletes_old_logs_and_keeps_recent_ones() {
    let data = tempfile::tempdir().unwrap();
    let t = tokens();
    let sessions = data.path().join("sessions");
    let a_dir = sessions.join("school-a");
    let client_logs = data.path().join("client-logs");
    std::fs::create_dir_all(&a_dir).unwrap();
    std::fs::create_dir_all(&client_logs).unwrap();
    let old = SystemTime::now() - Duration::from_secs(40 * 86_400);
    let write = |path: PathBuf, age: Option<SystemTime>| {
        std::fs::write(&path, "{}\n").unwrap();
        if let Some(at) = age {
            std::fs::File::options()
                .write(true)
                .open(&path)
                .unwrap()
                .set_modified(at)
                .unwrap();
        }
        path
    };
    let old_log = write(a_dir.join("old.jsonl"), Some(old));
    let old_local = write(sessions.join("old-local.jsonl"), Some(old));
    let old_client = write(client_logs.join("old.ndjson"), Some(old));
    let recent = write(a_dir.join("recent.jsonl"), None);
    let system = start(
        data.path(),
        &auth_file(&t, ""),
        hub::session_log::SiteLimits::default(),
        Some(Duration::from_secs(30 * 86_400)),
    )
    .await;
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while (old_log.exists() || old_client.exists()) && std::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(!old_log.exists() && !old_local.exists() && !old_client.exists());
    assert!(recent.exists());
    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_data_subject_is_exported_and_erased_with_the_cli() {
    let data = tempfile::tempdir().unwrap();
    let t = tokens();
    let system = start_with_sites(data.path(), &t).await;
    let hub = system.hub_url();
    let reg = format!("http://{}", system.registration.expect("registration runs"));
    let (status, created) = call(
        reqwest::Method::POST,
        &format!("{reg}/profiles"),
        Some(&t.a_enrol),
        Some(json!({"name": "Bianca", "gender": "f", "age": 9})),
    )
    .await;
    assert_eq!(status, 201);
    let bianca = created["profile_id"].as_str().unwrap().to_owned();
    let (_, other) = call(
        reqwest::Method::POST,
        &format!("{reg}/profiles"),
        Some(&t.a_enrol),
        Some(json!({"name": "Carlo", "gender": "m"})),
    )
    .await;
    let carlo = other["profile_id"].as_str().unwrap().to_owned();
    let (_, opened) = get(&format!("{hub}/CAIR_hub"), Some(&t.a_robot)).await;
    let request = json!({
        "client_sentence": turn_xml(&[(&bianca, "mi piace il calcio"), (&carlo, "anche a me")]),
        "dialogue_state": opened["dialogue_state"],
        "prev_speaker_info": {"id": "", "topic": ""},
    });
    let body = pepper_client::compress(&serde_json::to_vec(&request).unwrap());
    let response = http()
        .put(format!("{hub}/CAIR_hub"))
        .bearer_auth(&t.a_robot)
        .body(body)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    system.shutdown().await.unwrap();

    let cair = |args: &[&str]| {
        let (code, stdout, stderr) = cair_on(data.path(), args);
        assert_eq!(code, Some(0), "{args:?}: {stderr}");
        stdout
    };
    let export: Value = serde_json::from_str(&cair(&[
        "profiles",
        "export",
        "--site",
        "school-a",
        "--profile",
        &bianca,
    ]))
    .unwrap();
    assert_eq!(export["profiles"].as_array().unwrap().len(), 1);
    assert_eq!(export["profiles"][0]["name"], "Bianca");
    assert!(!export.to_string().contains("Carlo"));
    assert!(!export["session_records"].as_array().unwrap().is_empty());
    assert_eq!(export["audit"][0]["action"], "create");
    // Another site has nothing of hers.
    let b_export: Value =
        serde_json::from_str(&cair(&["profiles", "export", "--site", "school-b"])).unwrap();
    assert!(b_export["profiles"].as_array().unwrap().is_empty());

    let said = cair(&[
        "profiles",
        "delete",
        "--site",
        "school-a",
        "--profile",
        &bianca,
    ]);
    assert!(said.contains("erased 1 profile"), "{said}");
    let log_dir = data.path().join("sessions").join("school-a");
    for path in logs(&log_dir) {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(!text.contains(&bianca), "her id is gone from the logs");
        assert!(text.contains(&carlo), "the others stay");
        assert!(text.contains("erased-"));
    }
    let db = std::fs::read(data.path().join("registration.sqlite3")).unwrap();
    assert!(
        !db.windows(6).any(|w| w == b"Bianca"),
        "her name is erased from the file"
    );
    let export: Value =
        serde_json::from_str(&cair(&["profiles", "export", "--site", "school-a"])).unwrap();
    let names: Vec<&str> = export["profiles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["Carlo"]);
    // The deletion is in the audit log (read through the service, as the site's admin).
    let system = start_with_sites(data.path(), &t).await;
    let reg = format!("http://{}", system.registration.unwrap());
    let (_, audit) = get(
        &format!("{reg}/audit?profile_id={bianca}"),
        Some(&t.a_admin),
    )
    .await;
    let actions: Vec<(&str, &str)> = audit["audit"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["actor"].as_str().unwrap(), e["action"].as_str().unwrap()))
        .collect();
    assert_eq!(
        actions,
        [
            ("school-a/enrolment-desk", "create"),
            ("cli", "export"),
            ("cli", "delete")
        ]
    );
    system.shutdown().await.unwrap();
}

/// INFO logs hold no transcript and no speaker id: `cair serve` at `RUST_LOG=info`, a turn
/// and a refused turn naming a speaker, then its log is searched.
#[test]
fn info_logs_hold_no_words_and_no_speaker_ids() {
    let data = tempfile::tempdir().unwrap();
    let log_path = data.path().join("serve.log");
    let hub_port = test_support::service::free_port();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(["serve", "--hub-extra-ports", ""])
        .args(["--hub-port", &hub_port.to_string()])
        .args([
            "--dialogue-manager-port",
            &test_support::service::free_port().to_string(),
        ])
        .args([
            "--plan-manager-port",
            &test_support::service::free_port().to_string(),
        ])
        .args([
            "--registration-port",
            &test_support::service::free_port().to_string(),
        ])
        .args([
            "--audio-recorder-port",
            &test_support::service::free_port().to_string(),
        ])
        .arg("--data-dir")
        .arg(data.path())
        .env("RUST_LOG", "info")
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .unwrap();
    test_support::service::wait_for_port(hub_port, Duration::from_secs(60));
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let speaker = "7d3f0a52-1b2c-4d5e-8f90-a1b2c3d4e5f6";
    let words = "zanzibar quokka marmellata";
    runtime.block_on(async {
        let hub = format!("http://127.0.0.1:{hub_port}");
        let (_, start) = get(&format!("{hub}/CAIR_hub"), None).await;
        let state = &start["dialogue_state"];
        let request = json!({
            "client_sentence": turn_xml(&[(speaker, words)]),
            "dialogue_state": state,
            "prev_speaker_info": {"id": "", "topic": ""},
        });
        let send = |request: Value| {
            let hub = hub.clone();
            async move {
                let body = pepper_client::compress(&serde_json::to_vec(&request).unwrap());
                http().put(format!("{hub}/CAIR_hub")).body(body).send().await.unwrap().status()
            }
        };
        assert_eq!(send(request).await, 200);
        // A 2023 client's statistics that lack the speaker: refused, naming the speaker.
        let refused = json!({
            "client_sentence": turn_xml(&[(speaker, words)]),
            "dialogue_state": state,
            "dialogue_statistics": dialogue_state::DialogueStatistics::new(&["0b7e6f2a-0000-4000-8000-000000000001"]).unwrap(),
            "prev_speaker_info": {"id": "", "topic": ""},
        });
        let status = send(refused).await;
        assert!(status.is_client_error(), "{status}");
    });
    let _ = child.kill();
    let _ = child.wait();
    let log = std::fs::read_to_string(&log_path).unwrap();
    assert!(
        log.contains("request rejected"),
        "the refusal is logged: {log}"
    );
    assert!(
        log.contains("unknown_speaker"),
        "refused for the unknown speaker: {log}"
    );
    assert!(
        !log.contains("zanzibar") && !log.contains("quokka"),
        "{log}"
    );
    assert!(!log.contains(speaker), "{log}");
    // The session log, which is data, does hold the turn.
    let sessions = logs(&data.path().join("sessions"));
    let text = std::fs::read_to_string(&sessions[0]).unwrap();
    assert!(text.contains(speaker));
}

#[test]
fn serve_refuses_a_public_address_without_auth() {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(["serve", "--host", "0.0.0.0", "--no-session-logs"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--auth") && stderr.contains("--insecure"),
        "{stderr}"
    );
    // A bad auth file is named, with what is wrong.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sites.toml");
    std::fs::write(&file, "[[site]]\nname = \"School A\"\n").unwrap();
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(["serve", "--no-session-logs", "--auth"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("sites.toml") && stderr.contains("site name"),
        "{stderr}"
    );
    // `cair auth token` prints a token and lines the server accepts.
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_cair"))
        .args([
            "auth", "token", "--site", "school-a", "--name", "pepper", "--scope", "robot",
        ])
        .output()
        .unwrap();
    assert!(output.status.success());
    let token = String::from_utf8(output.stdout).unwrap().trim().to_owned();
    let lines = String::from_utf8(output.stderr).unwrap();
    let toml_part = &lines[lines.find("[[site]]\nname").unwrap()..];
    let auth = Auth::parse(toml_part, "printed").unwrap();
    assert_eq!(&*auth.authenticate(&token).unwrap().site, "school-a");
    assert!(!lines.contains(&token), "the file lines hold only the hash");
}

/// `cair profiles delete` with the wrong site or id erases nothing and says so (exit 1), rather
/// than "erased 0 profile(s)" as if a data subject's request had been answered.
#[test]
fn cli_deletion_with_a_wrong_site_or_id_erases_nothing_and_says_so() {
    use registration::store::{Gender, Store, Who};
    let data = tempfile::tempdir().unwrap();
    let store = Store::open_dir(data.path()).unwrap();
    let who = Who {
        site: "school-a",
        actor: "test",
    };
    let ada = store
        .create(who, "Ada", Gender::Female, None)
        .unwrap()
        .profile_id;
    let eve = store
        .create(who, "Eve", Gender::Female, None)
        .unwrap()
        .profile_id;
    drop(store);
    let a_dir = data.path().join("sessions").join("school-a");
    std::fs::create_dir_all(&a_dir).unwrap();
    let log = a_dir.join("s1.jsonl");
    let text = format!("{{\"kind\":\"turn\",\"pieces\":[{{\"profile_id\":\"{ada}\"}}]}}\n");
    std::fs::write(&log, &text).unwrap();
    let cair = |args: &[&str]| cair_on(data.path(), args);
    let (ada, eve) = (ada.to_string(), eve.to_string());
    let unknown = uuid::Uuid::new_v4().to_string();
    let refused: [(&[&str], &str); 5] = [
        // A mistyped site: nothing of it to erase.
        (
            &["profiles", "delete", "--site", "school-aa", "--all"],
            "school-aa has no profiles",
        ),
        // Site A's profile named with site B: B has no such profile.
        (
            &[
                "profiles",
                "delete",
                "--site",
                "school-b",
                "--profile",
                &ada,
            ],
            "none of its session logs names it",
        ),
        (
            &[
                "profiles",
                "delete",
                "--site",
                "school-a",
                "--profile",
                &unknown,
            ],
            &unknown,
        ),
        (
            &["profiles", "delete", "--site", "../school-a", "--all"],
            "not a site name",
        ),
        (
            &[
                "profiles",
                "delete",
                "--site",
                "school-a",
                "--profile",
                "../registration",
            ],
            "--profile",
        ),
    ];
    for (args, needle) in refused {
        let (code, stdout, stderr) = cair(args);
        assert_ne!(code, Some(0), "{args:?}: {stdout}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stdout.contains("erased"), "{args:?}: {stdout}");
    }
    let store = Store::open_dir(data.path()).unwrap();
    assert_eq!(store.list("school-a").unwrap().len(), 2, "nothing erased");
    assert_eq!(std::fs::read_to_string(&log).unwrap(), text);

    // A profile already deleted (through the API) whose id a log still holds: the CLI
    // finishes the job; once nothing is left, a second run says there is nothing.
    store.delete(who, ada.parse().unwrap()).unwrap();
    drop(store);
    let delete_ada = [
        "profiles",
        "delete",
        "--site",
        "school-a",
        "--profile",
        &ada,
    ];
    let (code, stdout, _) = cair(&delete_ada);
    assert_eq!(code, Some(0), "{stdout}");
    assert!(stdout.contains("1 session log(s)"), "{stdout}");
    assert!(!std::fs::read_to_string(&log).unwrap().contains(&ada));
    let (code, _, stderr) = cair(&delete_ada);
    assert_ne!(code, Some(0));
    assert!(stderr.contains("nothing erased"), "{stderr}");
    let (code, stdout, _) = cair(&["profiles", "delete", "--site", "school-a", "--all"]);
    assert_eq!(code, Some(0));
    assert!(stdout.contains("erased 1 profile"), "{stdout}");
    let store = Store::open_dir(data.path()).unwrap();
    assert!(store.list("school-a").unwrap().is_empty(), "{eve} erased");
}
