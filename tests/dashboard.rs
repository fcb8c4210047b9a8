//! The dashboard in a real browser: Debian's headless Chromium, driven over WebDriver
//! (chromedriver, fantoccini), watches a 40-turn session run by our replica client; after
//! each turn the numbers the page shows must equal the Hub's within 1 s.
//! Needs `chromium` and `chromium-driver` (scripts/setup/dashboard.sh installs them).

mod common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cair::system::SystemConfig;
use fantoccini::{Client, ClientBuilder};
use pepper_client::{ClientConfig, PepperClient};
use policies::PolicyKind;
use serde_json::{Value, json};

use common::turn;

const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
const CHROMIUM: &str = "/usr/bin/chromium";

struct Driver(Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

async fn browser(profile: &std::path::Path) -> (Driver, Client) {
    assert!(
        std::path::Path::new(CHROMEDRIVER).exists() && std::path::Path::new(CHROMIUM).exists(),
        "{CHROMEDRIVER} and {CHROMIUM} are needed: run scripts/setup.sh (apt chromium chromium-driver)"
    );
    let port = free_port();
    let driver = Driver(
        Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts"),
    );
    let mut capabilities = serde_json::Map::new();
    capabilities.insert(
        "goog:chromeOptions".into(),
        json!({
            "binary": CHROMIUM,
            "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                     "--no-first-run", "--disable-background-networking",
                     "--disable-component-update", "--disable-sync",
                     "--window-size=1280,900",
                     format!("--user-data-dir={}", profile.display())]
        }),
    );
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match ClientBuilder::rustls()
            .expect("the TLS roots load")
            .capabilities(capabilities.clone())
            .connect(&format!("http://127.0.0.1:{port}"))
            .await
        {
            Ok(client) => return (driver, client),
            Err(error) if Instant::now() < deadline => {
                let _ = error;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            Err(error) => panic!("cannot reach chromedriver: {error}"),
        }
    }
}

/// What the page shows of each participant: id, speaking time, addressed, community.
/// The whole system on free loopback ports with session logs on, and its data directory.
async fn start_logging() -> (cair::system::System, tempfile::TempDir) {
    start_with(PolicyKind::Neutral).await
}

async fn start_with(policy: PolicyKind) -> (cair::system::System, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let system = cair::system::start(SystemConfig {
        session_logs: true,
        policy,
        ..SystemConfig::on_free_ports(dir.path())
    })
    .await
    .unwrap();
    (system, dir)
}

/// A profile made through the Registration service; its id.
async fn create_profile(registration: std::net::SocketAddr, profile: Value) -> String {
    let created: Value = reqwest::Client::new()
        .post(format!("http://{registration}/profiles"))
        .json(&profile)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    created["profile_id"]
        .as_str()
        .expect("a profile id")
        .to_owned()
}

/// The id of the session a client is in.
fn session_id(client: &PepperClient) -> String {
    client.dialogue_state().extra["session"]["id"]
        .as_str()
        .expect("the Hub names the session")
        .to_owned()
}

/// Chromium showing the session's page (in English), with its profile directory.
async fn show_session(hub: &str, session_id: &str) -> (tempfile::TempDir, Driver, Client) {
    let profile = tempfile::tempdir().unwrap();
    let (driver, client) = browser(profile.path()).await;
    client
        .goto(&format!("{hub}/dashboard?session={session_id}&lang=en"))
        .await
        .unwrap();
    (profile, driver, client)
}

async fn shown(client: &Client) -> Vec<(String, String, String, String)> {
    let value = client
        .execute(
            "return [...document.querySelectorAll('tr.participant')].map(r => \
             [r.dataset.profileId, r.dataset.speakingTime, r.dataset.addressed, r.dataset.community]);",
            vec![],
        )
        .await
        .unwrap();
    serde_json::from_value(value).unwrap_or_default()
}

#[tokio::test]
async fn a_live_session_shows_the_hubs_numbers_in_chromium() {
    let (system, _dir) = start_with(PolicyKind::CommunitySoft).await;
    let hub = system.hub_url();
    let mut session = common::Session::start(&hub, "CS", 3).await;
    // A fifth participant registered with the Registration service: the page names them and
    // says they are not voice-enrolled yet.
    let registration = system
        .registration
        .expect("the voice services run (scripts/setup.sh)");
    let elena = create_profile(
        registration,
        json!({"name": "Elena", "gender": "f", "age": 12}),
    )
    .await;
    session
        .client
        .register(pepper_client::Speaker {
            profile_id: elena.clone(),
            name: "Elena".into(),
            gender: pepper_client::Gender::Female,
        })
        .unwrap();
    let ids = session.ids.clone();
    // The first turn opens the session's log; the page then follows it live.
    session.say(&[(&ids[0], "i love football", 2.0)]).await;
    let session_id = session_id(&session.client);

    let (_profile, _driver, client) = show_session(&hub, &session_id).await;
    // Live once the page's event stream is open (the badge shows).
    let opened = Instant::now();
    loop {
        let live = client
            .execute(
                "return !document.getElementById('live-badge').hidden;",
                vec![],
            )
            .await
            .unwrap();
        if live == json!(true) {
            break;
        }
        assert!(
            opened.elapsed() < Duration::from_secs(10),
            "the page never went live"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let lines = [
        "i like playing football with my friends",
        "me too and i like basketball",
        "i have a dog and two cats",
        "my favourite subject is maths",
        "yes",
        "no i prefer music",
    ];
    let mut slowest = Duration::ZERO;
    for i in 1..40 {
        let who = [0, 1, 0, 1, 2, 0, 3][i % 7];
        let mut pieces = vec![(
            ids[who].as_str(),
            lines[i % lines.len()],
            1.5 + (i % 4) as f64,
        )];
        if i % 5 == 0 {
            pieces.push((ids[(who + 1) % 4].as_str(), "me too", 1.0));
        }
        let answer = session.say(&pieces).await;
        let said = Instant::now();
        let expected: Vec<(String, String, String)> = session
            .client
            .statistics()
            .window_totals()
            .into_iter()
            .map(|w| {
                (
                    w.profile_id.clone(),
                    format!("{:.1}", w.speaking_time),
                    (w.profile_id == answer.addressed_speaker).to_string(),
                )
            })
            .collect();
        loop {
            let page: Vec<(String, String, String)> = shown(&client)
                .await
                .into_iter()
                .map(|(id, time, addressed, _)| (id, time, addressed))
                .collect();
            if page == expected {
                break;
            }
            assert!(
                said.elapsed() < Duration::from_secs(1),
                "turn {}: after 1 s the page shows {page:?}, the Hub {expected:?}",
                i + 1
            );
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
        slowest = slowest.max(said.elapsed());
    }
    println!("dashboard: slowest update after a turn {slowest:?}");
    let nodes = client
        .execute(
            "return document.querySelectorAll('#graph circle.node').length;",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(nodes, json!(5), "one graph node per participant");
    let elena_row = client
        .execute(
            &format!(
                "const r = document.querySelector('tr.participant[data-profile-id=\"{elena}\"]'); \
                 return [r.cells[0].textContent, r.dataset.enrolled];"
            ),
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(elena_row, json!(["Elena", "false"]));
    let communities: Vec<(String, String, String, String)> = shown(&client).await;
    assert!(communities.iter().all(|(_, _, _, c)| !c.is_empty()));
    let turns = client
        .execute(
            "return document.getElementById('turn-count').textContent;",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(turns, json!("40"));
    // Replay: the slider back to turn 1 shows turn 1's numbers.
    client
        .execute(
            "const s = document.getElementById('slider'); s.value = 1; \
             s.dispatchEvent(new Event('input')); return true;",
            vec![],
        )
        .await
        .unwrap();
    let first = shown(&client).await;
    let first_total: f64 = first
        .iter()
        .map(|(_, t, _, _)| t.parse::<f64>().unwrap())
        .sum();
    assert!((first_total - 2.0).abs() < 0.05, "{first:?}");

    let png = client.screenshot().await.unwrap();
    assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
    let shot = std::env::temp_dir().join("cair-dashboard.png");
    std::fs::write(&shot, &png).unwrap();
    println!(
        "dashboard: screenshot {} ({} bytes)",
        shot.display(),
        png.len()
    );

    // The page stays small: HTML, script and style together.
    let mut bytes = 0;
    for asset in ["/dashboard", "/dashboard/app.js", "/dashboard/style.css"] {
        bytes += reqwest::get(format!("{hub}{asset}"))
            .await
            .unwrap()
            .bytes()
            .await
            .unwrap()
            .len();
    }
    println!("dashboard: page weight {bytes} bytes");
    assert!(bytes < 200 * 1024, "{bytes} bytes");
    client.close().await.unwrap();
    system.shutdown().await.unwrap();
}

/// A session of one turn ("hello there", by Anna) through the simulated 2023 client.
async fn session_of_one_turn(hub: &str) -> PepperClient {
    let (mut client, _) = PepperClient::connect(ClientConfig::new(hub)).await.unwrap();
    let id = client
        .register_new("Anna", pepper_client::Gender::Female)
        .unwrap();
    client
        .say(&turn(&[(&id, "hello there", 1.0)]))
        .await
        .unwrap();
    client
}

#[tokio::test]
async fn the_session_list_and_bad_ids() {
    let (system, _dir) = start_logging().await;
    let hub = system.hub_url();
    let _client = session_of_one_turn(&hub).await;
    let list: Value = reqwest::get(format!("{hub}/dashboard/api/sessions"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list.as_array().unwrap().len(), 1);
    assert_eq!(list[0]["turns"], 1);
    for bad in ["..%2Fetc%2Fpasswd", "a%20b", "nonexistent-session"] {
        let response = reqwest::get(format!("{hub}/dashboard/api/sessions/{bad}"))
            .await
            .unwrap();
        assert!(response.status().is_client_error(), "{bad}");
        let body: Value = response.json().await.unwrap();
        assert!(body["error"].is_string(), "{bad}: {body}");
    }
    system.shutdown().await.unwrap();
}

/// The page may load only its own files and may not be framed; its address (which may hold
/// the admin token) goes nowhere as a `Referer`; the data (names, transcripts, logs) is
/// kept by no cache; a log too large for the page is refused, not read into memory.
#[tokio::test]
async fn the_page_is_locked_down_and_its_data_is_never_cached() {
    let (system, dir) = start_logging().await;
    let hub = system.hub_url();
    let client = session_of_one_turn(&hub).await;
    let session_id = session_id(&client);
    for asset in ["/dashboard", "/dashboard/app.js", "/dashboard/style.css"] {
        let response = reqwest::get(format!("{hub}{asset}")).await.unwrap();
        assert_eq!(response.status(), 200, "{asset}");
        let headers = response.headers();
        let csp = headers
            .get("content-security-policy")
            .and_then(|v| v.to_str().ok())
            .unwrap_or_else(|| panic!("{asset}: no Content-Security-Policy"));
        assert!(
            csp.contains("default-src 'self'") && csp.contains("frame-ancestors 'none'"),
            "{asset}: {csp}"
        );
        assert_eq!(headers["x-content-type-options"], "nosniff", "{asset}");
        assert_eq!(headers["x-frame-options"], "DENY", "{asset}");
        assert_eq!(headers["referrer-policy"], "no-referrer", "{asset}");
    }
    for data in [
        "/dashboard/api/sessions".to_owned(),
        format!("/dashboard/api/sessions/{session_id}"),
        format!("/dashboard/api/sessions/{session_id}/log"),
    ] {
        let response = reqwest::get(format!("{hub}{data}")).await.unwrap();
        assert_eq!(response.status(), 200, "{data}");
        let cache = response.headers()["cache-control"].to_str().unwrap();
        assert!(cache.contains("no-store"), "{data}: {cache}");
        assert_eq!(response.headers()["x-content-type-options"], "nosniff");
    }
    // A sparse log past the page's 32 MiB: refused, as the page's own read of it is.
    let big = "big-session";
    std::fs::File::create(dir.path().join("sessions").join(format!("{big}.jsonl")))
        .unwrap()
        .set_len(33 << 20)
        .unwrap();
    for url in [
        format!("{hub}/dashboard/api/sessions/{big}"),
        format!("{hub}/dashboard/api/sessions/{big}/log"),
    ] {
        let response = reqwest::get(&url).await.unwrap();
        assert_eq!(response.status(), 422, "{url}");
        let body: Value = response.json().await.unwrap();
        assert!(
            body["detail"].as_str().unwrap().contains("bytes"),
            "{url}: {body}"
        );
    }
    system.shutdown().await.unwrap();
}

/// A name from the Registration service is shown as text, and markup in the robot's
/// speakers' names (not logged, so not shown) and in transcripts runs nowhere.
#[tokio::test]
async fn markup_in_names_and_transcripts_is_shown_as_text_in_chromium() {
    let (system, _dir) = start_logging().await;
    let hub = system.hub_url();
    let registration = system
        .registration
        .expect("the voice services run (scripts/setup.sh)");
    let hostile = "<img src=x onerror=\"window.__xss=1\">";
    let registered = create_profile(registration, json!({"name": hostile, "gender": "f"})).await;
    let mut session = common::Session::start(&hub, "BS", 1).await;
    session
        .client
        .register(pepper_client::Speaker {
            profile_id: registered.clone(),
            name: hostile.into(),
            gender: pepper_client::Gender::Female,
        })
        .unwrap();
    let robot_named = session
        .client
        .register_new(
            "<svg onload=\"window.__xss=2\">",
            pepper_client::Gender::Male,
        )
        .unwrap();
    session
        .say(&[
            (
                &registered,
                "<script>window.__xss=3</script> i love football",
                2.0,
            ),
            (
                &robot_named,
                "me too <b onmouseover=\"window.__xss=4\">",
                1.0,
            ),
        ])
        .await;
    let session_id = session_id(&session.client);

    let (_profile, _driver, client) = show_session(&hub, &session_id).await;
    let started = Instant::now();
    let names = loop {
        let names = client
            .execute(
                "return [...document.querySelectorAll('tr.participant')].map(r => r.cells[0].textContent);",
                vec![],
            )
            .await
            .unwrap();
        if names.as_array().is_some_and(|n| n.len() >= 2) {
            break names;
        }
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "no rows: {names}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let names: Vec<String> = serde_json::from_value(names).unwrap();
    assert!(names.iter().any(|n| n == hostile), "{names:?}");
    let injected = client
        .execute(
            "return [typeof window.__xss, document.querySelectorAll('main img, main script, main b, #participants svg').length];",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(injected, json!(["undefined", 0]));
    client
        .goto(&format!("{hub}/dashboard?lang=en"))
        .await
        .unwrap();
    let listed = client
        .execute(
            "return [typeof window.__xss, document.querySelectorAll('main img, main script').length];",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(listed, json!(["undefined", 0]));
    client.close().await.unwrap();
    system.shutdown().await.unwrap();
}
