//! The 2024 public client (`CAIRclient_multiparty`, NAOqi 2.5) against the real services:
//! its first state, its two-request turn with `openai = True`, Italian as shipped, one
//! count and one log line per turn, "stop talking" and "ripeti", the optional LLM backend
//! on a loopback chat-completions server, and language detection.

mod common;

use std::path::Path;
use std::time::Duration;

use axum::Json;
use axum::routing::post;
use cair::system::{System, SystemConfig};
use dialogue_state::{GENERIC_SPEAKER, Language, detect_language};
use pepper_client::{ClientConfig, Gender, PepperClient, Protocol, Speaker};
use policies::PolicyKind;
use serde_json::{Value, json};

use common::{put_hub, turn};

async fn start(policy: PolicyKind, language: Option<Language>, data_dir: &Path) -> System {
    cair::system::start(SystemConfig {
        session_logs: true,
        policy,
        language,
        // The 2024 client's `openai` port (5005 in a deployment).
        hub_extra_ports: vec![0],
        ..SystemConfig::on_free_ports(data_dir)
    })
    .await
    .expect("the system starts")
}

/// The 2024 client as shipped: with `openai` it calls the Hub's `openai` port (5005 in a
/// deployment, an extra port here), without it the main one (5000).
fn client_2024(system: &System, openai: bool) -> ClientConfig {
    let hub_url = if openai {
        system.hub_extra_urls()[0].clone()
    } else {
        system.hub_url()
    };
    ClientConfig {
        protocol: Protocol::Client2024 { openai },
        language: "it".into(),
        ..ClientConfig::new(&hub_url)
    }
}

/// Four people registered as the 2024 client's registration leaves them (name, gender, age).
fn register_four(client: &mut PepperClient) -> Vec<String> {
    [
        ("Giulia", Gender::Female, "12"),
        ("Marco", Gender::Male, "11"),
        ("Sara", Gender::Female, "13"),
        ("Luca", Gender::Male, "12"),
    ]
    .iter()
    .map(|(name, gender, age)| {
        let id = uuid::Uuid::new_v4().to_string();
        client
            .register_with_age(
                Speaker {
                    profile_id: id.clone(),
                    name: (*name).into(),
                    gender: *gender,
                },
                age,
            )
            .unwrap();
        id
    })
    .collect()
}

const ITALIAN_LINES: [&str; 10] = [
    "a me piace molto giocare a calcio con i miei amici",
    "io preferisco disegnare e dipingere nel pomeriggio",
    "sì mi piace tanto la musica e suono la chitarra",
    "no non mi piace andare a scuola il lunedì mattina",
    "ho un cane che si chiama rex ed è molto simpatico",
    "la mia materia preferita è la matematica perché è facile",
    "d'estate andiamo al mare con la mia famiglia",
    "mi piacciono i videogiochi soprattutto quelli di avventura",
    "non lo so forse il basket è più divertente del calcio",
    "mangio sempre la pizza il sabato sera con i miei genitori",
];

fn turn_records(dir: &Path) -> Vec<Value> {
    let mut records = Vec::new();
    for entry in std::fs::read_dir(dir.join("sessions")).expect("a sessions folder") {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "jsonl") {
            continue; // the Hub's session key
        }
        let text = std::fs::read_to_string(path).unwrap();
        for line in text.lines() {
            let value: Value = serde_json::from_str(line).expect("a JSON line");
            if value["kind"] == "turn" {
                records.push(value);
            }
        }
    }
    records
}

/// 40 turns under `policy` with the shipped settings: every turn is two requests, counted
/// once and logged once, and the robot speaks Italian.
async fn forty_turns(policy: PolicyKind) {
    let dir = tempfile::tempdir().unwrap();
    let system = start(policy, Some(Language::It), dir.path()).await;
    let (mut client, first) = PepperClient::connect(client_2024(&system, true))
        .await
        .expect("the 2024 client starts");
    assert_eq!(detect_language(&first), Some(Language::It), "{first}");
    let ids = register_four(&mut client);
    let mut pieces_sent = 0;
    let mut addressed_turns = 0;
    for i in 0..40 {
        // Mostly the first two speak, so the policies have someone to bring in.
        let who = [0, 1, 0, 2, 1, 0, 1, 3, 0, 1][i % 10];
        let mut pieces = vec![(ids[who].as_str(), ITALIAN_LINES[i % 10], 3.5)];
        if i % 3 == 0 {
            pieces.push((
                ids[(who + 1) % 4].as_str(),
                ITALIAN_LINES[(i + 3) % 10],
                2.0,
            ));
        }
        pieces_sent += pieces.len();
        let answer = client.say(&turn(&pieces)).await.expect("the hub answers");
        assert_eq!(answer.requests, 2, "turn {i}: two requests");
        assert!(!answer.ended);
        let addressed = &answer.addressed_speaker;
        if !addressed.is_empty() {
            addressed_turns += 1;
            // The question to the addressed person comes in the second part, once.
            let questions: Vec<_> = answer
                .pieces
                .iter()
                .filter(|p| p.sentence_type() == "q" && p.profile_id() == addressed)
                .collect();
            assert_eq!(questions.len(), 1, "turn {i}: {:?}", answer.pieces);
            assert!(ids.contains(addressed), "turn {i}: addressed {addressed}");
        }
        assert!(!answer.dialogue_text.is_empty(), "turn {i}: silent robot");
        assert_ne!(
            detect_language(&answer.dialogue_text),
            Some(Language::En),
            "turn {i}: English answer {:?}",
            answer.dialogue_text
        );
        let state = serde_json::to_value(client.dialogue_state()).unwrap();
        let history = state["conversation_history"].as_array().unwrap();
        assert!(history.len() <= pepper_client::MAX_HISTORY_TURNS);
        assert_eq!(history.last().unwrap()["role"], "assistant");
        assert!(state["prev_dialogue_sentence"].is_array());
        assert!(state["dialogue_nuances"].is_object());
        assert!(state["sentence_type"].is_string());
        // The second request decided nothing: the question it gave is the one the first
        // answer's state kept for it.
        assert_eq!(
            state["continuation"],
            json!([]),
            "turn {i}: continuation not consumed"
        );
    }
    // One count per turn: every piece sent is in the statistics exactly once.
    let counted: u64 = client.statistics().speakers_turns.iter().sum();
    assert_eq!(counted as usize, pieces_sent);
    // One log line per turn, in order.
    let records = turn_records(dir.path());
    assert_eq!(records.len(), 40, "one turn record per turn");
    for (i, record) in records.iter().enumerate() {
        assert_eq!(record["turn"], json!(i + 1), "{record}");
    }
    assert!(
        addressed_turns >= 20,
        "{addressed_turns} addressed turns of 40"
    );
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn forty_italian_turns_under_balancing_soft() {
    forty_turns(PolicyKind::BalancingSoft).await;
}

#[tokio::test]
async fn forty_italian_turns_under_community_hard() {
    forty_turns(PolicyKind::CommunityHard).await;
}

#[tokio::test]
async fn the_first_state_has_every_field_the_client_touches() {
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::Neutral, None, dir.path()).await;
    let first: Value = reqwest::get(format!("{}/CAIR_hub", system.hub_url()))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let state = &first["dialogue_state"];
    assert_eq!(state["conversation_history"], json!([]));
    assert_eq!(state["prev_dialogue_sentence"], json!([]));
    assert!(state["dialogue_nuances"].is_object());
    assert!(state["sentence_type"].is_string());
    assert!(state["topic"].is_string());
    assert!(state["prev_topic"].is_string());
    assert_eq!(state["language"], "it");
    assert_eq!(state["language_source"], "default");
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn stop_talking_and_repeat_are_the_clients_own() {
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::Neutral, None, dir.path()).await;
    let (mut client, _) = PepperClient::connect(client_2024(&system, true))
        .await
        .unwrap();
    let ids = register_four(&mut client);
    let said = client
        .say(&turn(&[(&ids[0], ITALIAN_LINES[0], 3.0)]))
        .await
        .unwrap();
    let again = client
        .say(&turn(&[(&ids[1], "ripeti", 0.8)]))
        .await
        .unwrap();
    assert_eq!(again.requests, 0);
    assert!(again.dialogue_text.ends_with(&said.dialogue_text));
    let bye = client
        .say(&turn(&[(&ids[1], "ok stop talking", 1.0)]))
        .await
        .unwrap();
    assert!(bye.ended && bye.requests == 0);
    assert_eq!(turn_records(dir.path()).len(), 1);
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn without_openai_one_request_a_turn() {
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::BalancingHard, Some(Language::It), dir.path()).await;
    let (mut client, _) = PepperClient::connect(client_2024(&system, false))
        .await
        .unwrap();
    let ids = register_four(&mut client);
    for line in &ITALIAN_LINES[..5] {
        let answer = client.say(&turn(&[(&ids[0], line, 3.0)])).await.unwrap();
        assert_eq!(answer.requests, 1);
        // The one answer holds the whole turn: Balancing asks someone a question every turn
        // (the reply alone would leave the robot never asking), in at least two pieces (the
        // client's "ripeti" reads piece 1).
        assert!(
            answer.pieces.iter().any(|p| p.sentence_type() == "q"),
            "{:?}",
            answer.pieces
        );
        assert!(answer.pieces.len() >= 2, "{:?}", answer.pieces);
        assert_eq!(answer.pieces[1].sentence_type(), "q", "{:?}", answer.pieces);
    }
    assert_eq!(turn_records(dir.path()).len(), 5);
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_server_without_a_language_follows_the_groups_words() {
    let english = "i really like playing football with my friends after school";
    // Unset: Italian until an English group's words say otherwise.
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::Neutral, None, dir.path()).await;
    let (mut client, first) = PepperClient::connect(client_2024(&system, true))
        .await
        .unwrap();
    assert_eq!(detect_language(&first), Some(Language::It), "{first}");
    let ids = register_four(&mut client);
    let answer = client.say(&turn(&[(&ids[0], english, 3.0)])).await.unwrap();
    let state = serde_json::to_value(client.dialogue_state()).unwrap();
    assert_eq!(state["language"], "en");
    assert_eq!(state["language_source"], "detected");
    assert_ne!(detect_language(&answer.dialogue_text), Some(Language::It));
    system.shutdown().await.unwrap();
    // Set by the operator: the session keeps it whatever the words.
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::Neutral, Some(Language::It), dir.path()).await;
    let (mut client, _) = PepperClient::connect(client_2024(&system, true))
        .await
        .unwrap();
    let ids = register_four(&mut client);
    let answer = client.say(&turn(&[(&ids[0], english, 3.0)])).await.unwrap();
    let state = serde_json::to_value(client.dialogue_state()).unwrap();
    assert_eq!(state["language"], "it");
    assert_eq!(state["language_source"], "server");
    assert_ne!(detect_language(&answer.dialogue_text), Some(Language::En));
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_bad_req_type_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::Neutral, None, dir.path()).await;
    let first: Value = reqwest::get(format!("{}/CAIR_hub", system.hub_url()))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let body = json!({
        "req_type": 7,
        "client_sentence": turn(&[(GENERIC_SPEAKER, "ciao", 1.0)]).to_xml(),
        "dialogue_state": first["dialogue_state"],
    });
    let response = reqwest::Client::new()
        .put(format!("{}/CAIR_hub", system.hub_url()))
        .body(pepper_client::compress(&serde_json::to_vec(&body).unwrap()))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 422);
    let error: Value = response.json().await.unwrap();
    assert!(
        error["detail"].as_str().unwrap().contains("req_type"),
        "{error}"
    );
    system.shutdown().await.unwrap();
}

/// A loopback server speaking the chat-completions wire format. It answers with the last
/// user message it was fed, so the test sees what the Dialogue Manager sent; `delay`
/// makes it slower than the Dialogue Manager's timeout; `fail` answers 500.
async fn chat_server(delay: Duration, fail: bool) -> (String, tokio::task::JoinHandle<()>) {
    let app = axum::Router::new().route(
        "/v1/chat/completions",
        post(move |Json(body): Json<Value>| async move {
            tokio::time::sleep(delay).await;
            if fail {
                return Err(axum::http::StatusCode::INTERNAL_SERVER_ERROR);
            }
            let messages = body["messages"].as_array().cloned().unwrap_or_default();
            let last_user = messages
                .iter()
                .rev()
                .find(|m| m["role"] == "user")
                .and_then(|m| m["content"].as_str())
                .unwrap_or("")
                .to_owned();
            let asks = messages
                .last()
                .and_then(|m| m["content"].as_str())
                .is_some_and(|c| c.contains("ask one person"));
            let content = if asks {
                "LLM: cosa ne pensi?".to_owned()
            } else {
                format!("LLM ha sentito: {last_user}")
            };
            Ok(Json(json!({
                "id": "x", "object": "chat.completion", "model": body["model"],
                "choices": [{"index": 0, "finish_reason": "stop",
                             "message": {"role": "assistant", "content": content}}]
            })))
        }),
    );
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    let task = tokio::spawn(async move {
        axum::serve(listener, app).await.unwrap();
    });
    (url, task)
}

async fn start_with_llm(url: String, timeout: Duration, dir: &Path) -> System {
    cair::system::start(SystemConfig {
        session_logs: false,
        policy: PolicyKind::BalancingSoft,
        llm: Some(dialogue_manager::LlmConfig {
            url,
            model: "test-model".into(),
            api_key: None,
            timeout,
        }),
        hub_extra_ports: vec![0],
        ..SystemConfig::on_free_ports(dir)
    })
    .await
    .unwrap()
}

#[tokio::test]
async fn the_llm_phrases_reply_and_question_fed_the_history() {
    let dir = tempfile::tempdir().unwrap();
    let (url, server) = chat_server(Duration::ZERO, false).await;
    let system = start_with_llm(url, Duration::from_secs(5), dir.path()).await;
    let (mut client, _) = PepperClient::connect(client_2024(&system, true))
        .await
        .unwrap();
    let ids = register_four(&mut client);
    let mut llm_replies = 0;
    for i in 0..6 {
        let answer = client
            .say(&turn(&[(&ids[i % 2], ITALIAN_LINES[i], 3.0)]))
            .await
            .unwrap();
        assert_eq!(answer.requests, 2);
        if answer.dialogue_text.contains("LLM ha sentito: ") {
            llm_replies += 1;
            // The reply was fed the user's words from conversation_history.
            assert!(
                answer.dialogue_text.contains(ITALIAN_LINES[i]),
                "{}",
                answer.dialogue_text
            );
        }
        if !answer.addressed_speaker.is_empty() {
            let question = answer
                .pieces
                .iter()
                .find(|p| p.sentence_type() == "q")
                .expect("a question");
            assert_eq!(
                question.text(),
                format!("${}, LLM: cosa ne pensi?", answer.addressed_speaker)
            );
        }
    }
    assert!(llm_replies >= 3, "{llm_replies} replies from the LLM");
    system.shutdown().await.unwrap();
    server.abort();
}

#[tokio::test]
async fn a_slow_or_failing_llm_falls_back_to_the_ontology() {
    for (delay, fail) in [(Duration::from_secs(6), false), (Duration::ZERO, true)] {
        let dir = tempfile::tempdir().unwrap();
        let (url, server) = chat_server(delay, fail).await;
        let system = start_with_llm(url, Duration::from_millis(300), dir.path()).await;
        let (mut client, _) = PepperClient::connect(client_2024(&system, true))
            .await
            .unwrap();
        let ids = register_four(&mut client);
        let started = std::time::Instant::now();
        let answer = client
            .say(&turn(&[(&ids[0], ITALIAN_LINES[0], 3.0)]))
            .await
            .unwrap();
        assert!(
            !answer.dialogue_text.contains("LLM"),
            "{}",
            answer.dialogue_text
        );
        assert!(!answer.dialogue_text.is_empty());
        // Two requests, each waiting at most the timeout (plus slack for a loaded machine).
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{:?}",
            started.elapsed()
        );
        system.shutdown().await.unwrap();
        server.abort();
    }
}

#[tokio::test]
async fn the_second_request_decides_counts_and_logs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let system = start(PolicyKind::BalancingHard, Some(Language::It), dir.path()).await;
    let hub = system.hub_extra_urls()[0].clone();
    let first: Value = reqwest::get(format!("{hub}/CAIR_hub"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let ids: Vec<String> = (0..4).map(|_| uuid::Uuid::new_v4().to_string()).collect();
    let mut statistics = dialogue_state::DialogueStatistics::new(&ids).unwrap();
    let spoken = turn(&[(&ids[0], ITALIAN_LINES[0], 4.0)]);
    statistics
        .update(&spoken, None, &dialogue_state::StatisticsConfig::default())
        .unwrap();
    let speakers_info: serde_json::Map<String, Value> = ids
        .iter()
        .map(|id| (id.clone(), json!({"gender": "f", "age": "12"})))
        .collect();
    let mut body = json!({
        "req_type": 1,
        "client_sentence": spoken.to_xml(),
        "dialogue_state": first["dialogue_state"],
        "dialogue_statistics": statistics,
        "speakers_info": speakers_info,
        "prev_speaker_info": {"id": "", "topic": ""},
        "dense_cap_result": ["a person sitting at a table"],
    });
    let one = put_hub(&hub, &body).await;
    assert!(
        one["dialogue_state"]["continuation"]
            .as_array()
            .unwrap()
            .len()
            == 1
    );
    body["req_type"] = json!(2);
    body["dialogue_state"] = one["dialogue_state"].clone();
    let two = put_hub(&hub, &body).await;
    let three = put_hub(&hub, &body).await; // a retried second request
    for answer in [&two, &three] {
        let state = &answer["dialogue_state"];
        for key in [
            "moderation",
            "said",
            "addressed_speaker",
            "topic",
            "session",
        ] {
            assert_eq!(state[key], one["dialogue_state"][key], "{key}");
        }
        assert_eq!(answer["dialogue_statistics"], body["dialogue_statistics"]);
        let pieces = answer["dialogue_sentence"].as_array().unwrap();
        // Piece 0 is the reply again (the client skips it), then the kept question.
        assert_eq!(pieces[0][1], one["dialogue_sentence"][0][1]);
        assert_eq!(
            pieces[1..],
            one["dialogue_state"]["continuation"].as_array().unwrap()[..]
        );
        assert!(!pieces[1][1].as_str().unwrap().contains('ə'), "{pieces:?}");
    }
    assert_eq!(
        turn_records(dir.path()).len(),
        1,
        "one log line for the turn"
    );
    system.shutdown().await.unwrap();
}
