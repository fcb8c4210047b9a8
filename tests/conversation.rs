//! Four-speaker sessions through the real services on loopback ports: the answer's shape,
//! whom each policy addresses, hard/soft behaviour, no repeated sentence, topic switches,
//! plans, the degraded answer without a Plan Manager, and bad input.

mod common;

use std::collections::HashSet;

use common::{Session, put_hub, start_system, turn};
use dialogue_state::GENERIC_SPEAKER;
use pepper_client::{ClientConfig, Gender, PepperClient};

/// What each of the four speakers says, round-robin with uneven lengths, so a dominant
/// speaker emerges unless the policy balances.
const LINES: [&str; 8] = [
    "i love football and i play every saturday with my team in the park near the school",
    "yes",
    "i like drawing and painting with my friends",
    "no not really",
    "my favourite subject is science because of the experiments in the laboratory",
    "i have a dog",
    "i went to the sea with my family during the summer holidays",
    "maybe",
];

#[tokio::test]
async fn every_answer_has_the_client_shape_and_no_sentence_repeats() {
    let system = start_system().await;
    for policy in ["N", "BH", "BS", "CH", "CS"] {
        let mut session = Session::start(&system.hub_url(), policy, 11).await;
        let mut said = HashSet::new();
        for t in 0..24 {
            let speaker = session.ids[(t * 3 + t / 4) % 4].clone();
            let answer = session
                .say(&[(&speaker, LINES[t % LINES.len()], 2.0 + (t % 5) as f64)])
                .await;
            assert!(!answer.pieces.is_empty(), "{policy}: empty answer");
            for piece in &answer.pieces {
                assert!(
                    ["s", "q"].contains(&piece.sentence_type()),
                    "{policy}: type {:?}",
                    piece.sentence_type()
                );
                assert!(
                    piece.profile_id() == GENERIC_SPEAKER
                        || session.ids.contains(&piece.profile_id().to_owned()),
                    "{policy}: unknown profile id {}",
                    piece.profile_id()
                );
                assert!(
                    !answer.dialogue_text.contains('$'),
                    "{policy}: unreplaced name in {:?}",
                    answer.dialogue_text
                );
                // The pending question may be repeated on purpose; anything else is said once.
                if piece.sentence_type() == "s" {
                    assert!(
                        said.insert(piece.text().to_owned()),
                        "{policy}: repeated {:?}",
                        piece.text()
                    );
                }
            }
        }
    }
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn balancing_addresses_the_least_active_speaker() {
    let system = start_system().await;
    for policy in ["BH", "BS"] {
        let mut session = Session::start(&system.hub_url(), policy, 5).await;
        let dominant = session.ids[0].clone();
        let mut addressed: Option<String> = None;
        for t in 0..16 {
            // The addressed person answers (so every turn is a fresh choice), briefly; the
            // dominant speaker talks at length every other turn.
            let mut pieces: Vec<(String, &str, f64)> = Vec::new();
            if t % 2 == 0 || addressed.is_none() {
                pieces.push((dominant.clone(), LINES[0], 9.0));
            }
            if let Some(who) = &addressed {
                pieces.push((who.clone(), LINES[1 + (t % 3) * 2], 1.0 + t as f64 / 10.0));
            }
            let refs: Vec<(&str, &str, f64)> = pieces
                .iter()
                .map(|(a, b, c)| (a.as_str(), *b, *c))
                .collect();
            let answer = session.say(&refs).await;
            let now = answer.addressed_speaker.clone();
            assert!(session.ids.contains(&now), "{policy}: addressed {now:?}");
            // argmin D computed here, independently of the policies crate.
            let d = common::dominance(session.client.statistics(), 0.5, 0.5);
            let min = d.iter().map(|(_, v)| *v).fold(f64::INFINITY, f64::min);
            let ties: Vec<&String> = d
                .iter()
                .filter(|(_, v)| (v - min).abs() < 1e-9)
                .map(|(id, _)| id)
                .collect();
            assert!(
                ties.contains(&&now),
                "{policy} turn {t}: addressed {now}, argmin {ties:?} of {d:?}"
            );
            assert_ne!(now, dominant, "{policy}: addressed the dominant speaker");
            addressed = Some(now);
        }
    }
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn community_addresses_someone_outside_the_last_speakers_community() {
    let system = start_system().await;
    for policy in ["CH", "CS"] {
        let mut session = Session::start(&system.hub_url(), policy, 9).await;
        // Two pairs of friends: whoever speaks, their friend follows.
        let friend = |i: usize| [1, 0, 3, 2][i];
        let mut first = 0;
        let mut checked = 0;
        for t in 0..20 {
            let (a, b) = (
                session.ids[first].clone(),
                session.ids[friend(first)].clone(),
            );
            let answer = session
                .say(&[(&a, LINES[t % 8], 3.0), (&b, LINES[(t + 3) % 8], 2.0)])
                .await;
            let addressed = answer.addressed_speaker.clone();
            let index = session.ids.iter().position(|id| *id == addressed);
            assert!(index.is_some(), "{policy}: addressed {addressed:?}");
            let stats = session.client.statistics();
            let communities =
                policies::speaker_communities(stats, &policies::CommunityGraph::default(), 1.0, 0)
                    .unwrap();
            if communities.len() > 1 {
                let of_last = communities.iter().find(|c| c.contains(&b)).unwrap();
                assert!(
                    !of_last.contains(&addressed),
                    "{policy} turn {t}: addressed {addressed} in the last speaker's community {of_last:?}"
                );
                let community = &session.client.dialogue_state().addressed_community;
                assert!(
                    community.as_array().is_some_and(|c| c
                        .iter()
                        .any(|id| id == &serde_json::Value::from(addressed.as_str()))),
                    "{policy}: addressed_community {community} lacks {addressed}"
                );
                checked += 1;
            }
            // The addressed person answers next, and their friend follows.
            first = index.unwrap();
        }
        assert!(
            checked >= 10,
            "{policy}: the friends' pairs were seen as communities only {checked} times"
        );
    }
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn hard_repeats_the_question_and_soft_replies_first() {
    let system = start_system().await;
    for policy in ["BH", "BS"] {
        let mut session = Session::start(&system.hub_url(), policy, 3).await;
        let answer = session
            .say(&[(&session.ids[0].clone(), LINES[0], 6.0)])
            .await;
        let intended = answer.addressed_speaker.clone();
        let question = answer.pieces.last().unwrap().text().to_owned();
        let wrong = session
            .ids
            .iter()
            .find(|id| **id != intended && **id != session.ids[0])
            .unwrap()
            .clone();
        let answer = session
            .say(&[(&wrong, "i love football and pizza", 3.0)])
            .await;
        assert_eq!(
            answer.addressed_speaker, intended,
            "{policy}: the question goes back to the intended person"
        );
        // The same question again, said as a repeat.
        let (_, asked) = question.split_once(", ").unwrap();
        assert_eq!(
            answer.pieces.last().unwrap().text(),
            format!("${intended}, I was asking you: {asked}"),
            "{policy}: the same question again"
        );
        let replied = answer.pieces.iter().any(|p| p.sentence_type() == "s");
        if policy == "BH" {
            assert!(
                !replied,
                "BH ignores the wrong person's answer: {:?}",
                answer.pieces
            );
            assert_eq!(answer.pieces.len(), 1);
        } else {
            assert!(
                replied,
                "BS replies to the wrong person first: {:?}",
                answer.pieces
            );
        }
        // Now the intended person answers: the robot accepts and moves on.
        let answer = session.say(&[(&intended, "yes i do", 2.0)]).await;
        assert_ne!(
            answer.pieces.last().unwrap().text(),
            question,
            "{policy}: moved on"
        );
    }
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_keyword_switches_the_topic_and_neutral_answers_whoever_spoke() {
    let system = start_system().await;
    let mut session = Session::start(&system.hub_url(), "N", 1).await;
    let speaker = session.ids[2].clone();
    let answer = session
        .say(&[(&speaker, "i really love playing basketball", 3.0)])
        .await;
    assert_eq!(answer.topic, "Basketball", "{:?}", answer.pieces);
    assert!(
        answer.pieces.iter().all(|p| p.profile_id() == speaker),
        "neutral answers whoever spoke: {:?}",
        answer.pieces
    );
    assert_eq!(answer.addressed_speaker, "");
    let answer = session
        .say(&[(
            &speaker,
            "i also like cooking pasta with my grandmother",
            3.0,
        )])
        .await;
    assert_ne!(answer.topic, "Basketball");
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn plans_come_with_their_parameters() {
    let system = start_system().await;
    let mut session = Session::start(&system.hub_url(), "N", 2).await;
    let id = session.ids[0].clone();
    let answer = session.say(&[(&id, "turn the volume up", 1.0)]).await;
    assert_eq!(answer.plan.len(), 1, "{answer:?}");
    assert_eq!(answer.plan[0].action, "volume");
    assert_eq!(
        answer.plan[0].parameter("level", false).as_deref(),
        Some("louder")
    );
    assert!(!answer.plan_sentence.is_empty());
    let answer = session
        .say(&[(&id, "what is the weather like in genoa", 1.0)])
        .await;
    assert_eq!(answer.plan[0].action, "weather");
    assert_eq!(
        answer.plan[0]
            .parameter("city", true)
            .as_deref()
            .map(str::to_lowercase)
            .as_deref(),
        Some("genoa")
    );
    let answer = session.say(&[(&id, "i want to register", 1.0)]).await;
    assert_eq!(answer.plan[0].action, "registration");
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn without_a_plan_manager_the_dialogue_still_answers() {
    let split = common::start_split(false).await;
    let mut session = Session::start(&split.hub_url, "BS", 4).await;
    let id = session.ids[0].clone();
    let answer = session
        .say(&[(&id, "turn the volume up please", 1.0)])
        .await;
    assert!(answer.plan.is_empty());
    assert!(!answer.pieces.is_empty());
    split.stop().await;
}

#[tokio::test]
async fn without_a_dialogue_manager_the_client_gets_a_503() {
    let mut split = common::start_split(true).await;
    let mut session = Session::start(&split.hub_url, "N", 4).await;
    split.stop_dialogue_manager().await;
    let id = session.ids[0].clone();
    let error = session
        .client
        .say(&turn(&[(&id, "hello", 1.0)]))
        .await
        .unwrap_err();
    match error {
        pepper_client::ClientError::Status { status, body } => {
            assert_eq!(status, 503);
            let body: serde_json::Value = serde_json::from_str(&body).unwrap();
            assert_eq!(body["error"], "dialogue_manager_unavailable");
        }
        other => panic!("expected a 503, got {other}"),
    }
    split.stop().await;
}

#[tokio::test]
async fn single_user_clients_get_one_string() {
    let system = start_system().await;
    let http = reqwest::Client::new();
    let start: serde_json::Value = http
        .get(format!("{}/CAIR_hub", system.hub_url()))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(
        start["first_sentence"]
            .as_str()
            .is_some_and(|s| !s.is_empty())
    );
    let body = serde_json::json!({"client_sentence": "i like pizza", "dialogue_state": start["dialogue_state"]});
    let answer = put_hub(&system.hub_url(), &body).await;
    let sentence = answer["dialogue_sentence"].as_str().expect("one string");
    assert!(!sentence.is_empty());
    assert_eq!(answer["plan"], "");
    // In Italian: such a client knows no genders and says what it gets, so no `ə` reaches it
    // (both forms instead), and it has no registration, so it is promised none.
    let mut state = answer["dialogue_state"].clone();
    let mut heard = Vec::new();
    for text in [
        "voglio registrarmi",
        "mi piace la matematica",
        "sì",
        "sono stato in gita",
        "sì molto",
        "mi piace mangiare i dolci",
        "no",
        "mi piace viaggiare",
        "sì",
        "sono stato al mare",
    ] {
        let body = serde_json::json!({"client_sentence": text, "dialogue_state": state});
        let answer = put_hub(&system.hub_url(), &body).await;
        if text == "voglio registrarmi" {
            assert_eq!(answer["plan"], "", "{answer}");
            assert_eq!(answer["plan_sentence"], "", "{answer}");
        }
        heard.push(answer["dialogue_sentence"].as_str().unwrap().to_owned());
        state = answer["dialogue_state"].clone();
    }
    eprintln!("single-user client heard: {heard:?}");
    assert!(heard.iter().all(|s| !s.contains('ə')), "{heard:?}");
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn bad_input_gets_a_named_4xx_and_the_hub_stays_up() {
    let system = start_system().await;
    let url = format!("{}/CAIR_hub", system.hub_url());
    let http = reqwest::Client::new();
    let session = Session::start(&system.hub_url(), "BS", 8).await;
    let good_state = serde_json::to_value(session.client.dialogue_state()).unwrap();
    let stats = serde_json::to_value(session.client.statistics()).unwrap();
    let xml = turn(&[(&session.ids[0], "hello there", 1.0)]).to_xml();
    let zipped = |v: serde_json::Value| pepper_client::compress(&serde_json::to_vec(&v).unwrap());

    let mut wrong_size = stats.clone();
    wrong_size["same_turn"].as_array_mut().unwrap().pop();
    let stranger = turn(&[("11111111-2222-3333-4444-555555555555", "hello", 1.0)]).to_xml();
    let cases: Vec<(&str, Vec<u8>, u16, &str)> = vec![
        (
            "not zlib",
            b"{\"client_sentence\": 1}".to_vec(),
            400,
            "not_zlib",
        ),
        (
            "not json",
            pepper_client::compress(b"hello"),
            400,
            "bad_json",
        ),
        (
            "missing fields",
            zipped(serde_json::json!({"dialogue_state": good_state})),
            422,
            "invalid_request",
        ),
        (
            "unknown speaker",
            zipped(
                serde_json::json!({"client_sentence": stranger, "dialogue_state": good_state, "dialogue_statistics": stats}),
            ),
            422,
            "unknown_speaker",
        ),
        (
            "matrices of the wrong size",
            zipped(
                serde_json::json!({"client_sentence": xml, "dialogue_state": good_state, "dialogue_statistics": wrong_size}),
            ),
            422,
            "size_mismatch",
        ),
        (
            "bad xml",
            zipped(
                serde_json::json!({"client_sentence": "<response><profile_id>", "dialogue_state": good_state, "dialogue_statistics": stats}),
            ),
            422,
            "bad_turn_xml",
        ),
        ("over the size limit", vec![0u8; 2 << 20], 413, ""),
    ];
    for (what, body, status, error) in cases {
        let response = http.put(&url).body(body).send().await.unwrap();
        assert_eq!(response.status().as_u16(), status, "{what}");
        let body: serde_json::Value = response.json().await.unwrap_or_default();
        if !error.is_empty() {
            assert_eq!(body["error"], error, "{what}: {body}");
            assert!(
                body["detail"].as_str().is_some_and(|d| !d.is_empty()),
                "{what}: {body}"
            );
        }
    }
    // An unknown policy at the start of a session.
    let response = http
        .get(format!("{}/CAIR_hub/start", system.hub_url()))
        .body(r#"{"language": "en-US", "policy": "XYZ"}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 400);
    let body: serde_json::Value = response.json().await.unwrap();
    assert_eq!(body["error"], "unknown_policy");
    // Still up.
    let health = http
        .get(format!("{}/health", system.hub_url()))
        .send()
        .await
        .unwrap();
    assert_eq!(health.status(), 200);
    system.shutdown().await.unwrap();
}

#[tokio::test]
async fn cair_serve_answers_the_2023_client() {
    let serve = common::CairServe::spawn("CS");
    let config = ClientConfig {
        policy: None,
        ..ClientConfig::new(serve.hub_url())
    };
    let (mut client, first) = PepperClient::connect(config)
        .await
        .expect("cair serve answers");
    assert!(!first.is_empty());
    let ids: Vec<String> = ["Anna", "Bruno", "Carla", "Dario"]
        .iter()
        .zip([Gender::Female, Gender::Male, Gender::Female, Gender::Male])
        .map(|(name, gender)| client.register_new(name, gender).unwrap())
        .collect();
    for t in 0..6 {
        let answer = client
            .say(&turn(&[(&ids[t % 4], LINES[t], 2.5)]))
            .await
            .unwrap();
        assert!(!answer.dialogue_text.is_empty());
        assert_eq!(client.dialogue_state().extra["policy"], "CS");
    }
}

#[tokio::test]
async fn a_session_chooses_its_policy_parameters_at_the_start_and_its_log_keeps_them() {
    let data_dir = tempfile::tempdir().unwrap();
    // The server's own parameters: the deployment preset (3 asks).
    let system = cair::system::start(cair::system::SystemConfig {
        session_logs: true,
        policy_config: policies::PolicyConfig::deployment(),
        ..cair::system::SystemConfig::on_free_ports(data_dir.path())
    })
    .await
    .expect("the system starts");
    let hub = system.hub_url();

    // One session names the paper's preset with two fields over it, another names nothing.
    let mut chosen = Session::start_with(ClientConfig {
        policy: Some("BH".into()),
        seed: Some(4),
        preset: Some("paper".into()),
        policy_params: Some(serde_json::json!({"max_asks": 5, "gamma_time": 0.8})),
        ..ClientConfig::new(hub.clone())
    })
    .await;
    let mut plain = Session::start(&hub, "BH", 4).await;
    for session in [&mut chosen, &mut plain] {
        let speaker = session.ids[0].clone();
        session.say(&[(&speaker, LINES[0], 4.0)]).await;
    }
    let params = |s: &Session| s.client.dialogue_state().extra["policy_params"].clone();
    let (p, q) = (params(&chosen), params(&plain));
    assert_eq!(p["max_asks"], 5);
    assert_eq!(p["gamma_time"], 0.8);
    assert_eq!(
        p["gamma_words"], 0.5,
        "the preset's value where none is given"
    );
    assert!(p["silence_repeats"].is_null(), "the paper's rule: {p}");
    assert_eq!(q["max_asks"], 3, "the server's preset: {q}");
    assert_eq!(q["silence_repeats"], 1);

    // The log's session_start holds each session's own parameters.
    for (session, expected) in [(&chosen, &p), (&plain, &q)] {
        let id = session.client.dialogue_state().extra["session"]["id"]
            .as_str()
            .unwrap()
            .to_owned();
        let text =
            std::fs::read_to_string(data_dir.path().join("sessions").join(format!("{id}.jsonl")))
                .unwrap();
        let start: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        assert_eq!(start["kind"], "session_start");
        assert_eq!(&start["policy_params"], expected);
    }

    // The 2024 client's first request names a preset in the query string.
    let http = reqwest::Client::new();
    let (status, answer) =
        test_support::http::get(&http, &format!("{hub}/CAIR_hub?preset=paper")).await;
    assert_eq!(status, 200, "{answer}");
    assert!(answer["dialogue_state"]["policy_params"]["max_asks"].is_null());

    // Wrong parameters: a 422 naming what is wrong, and the Hub stays up.
    for (body, names) in [
        (r#"{"language": "en-US", "preset": "fast"}"#, "preset"),
        (
            r#"{"language": "en-US", "policy_params": {"max_asks": 0}}"#,
            "max_asks",
        ),
        (
            r#"{"language": "en-US", "policy_params": {"gama_time": 1}}"#,
            "gama_time",
        ),
        (
            r#"{"language": "en-US", "policy_params": [1, 2]}"#,
            "JSON object",
        ),
    ] {
        let response = http
            .get(format!("{hub}/CAIR_hub/start"))
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), 422, "{body}");
        let error: serde_json::Value = response.json().await.unwrap();
        assert_eq!(error["error"], "invalid_policy_params", "{body}: {error}");
        assert!(
            error["detail"].as_str().unwrap().contains(names),
            "{body}: {error}"
        );
    }
    // Fields are an object of the body; a query-string value is refused the same way.
    let response = http
        .get(format!("{hub}/CAIR_hub?policy_params=max_asks"))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 422);
    let error: serde_json::Value = response.json().await.unwrap();
    assert_eq!(error["error"], "invalid_policy_params", "{error}");
    let health = http.get(format!("{hub}/health")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    system.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ready_names_the_service_that_is_down() {
    use test_support::http::get;
    let mut split = common::start_split(true).await;
    let client = reqwest::Client::new();
    let ready = format!("{}/ready", split.hub_url);
    let (status, body) = get(&client, &ready).await;
    assert_eq!(status, 200, "{body}");
    assert_eq!(body["checks"]["dialogue_manager"], "ok", "{body}");
    assert_eq!(body["checks"]["plan_manager"], "ok", "{body}");

    split.stop_dialogue_manager().await;
    // A check's outcome is reused for a moment (a flood of `/ready` costs one check a second).
    tokio::time::sleep(service_kit::ready::CHECK_REUSE).await;
    let (status, body) = get(&client, &ready).await;
    assert_eq!(status, 503, "{body}");
    assert_eq!(body["error"], "not_ready", "{body}");
    assert_eq!(body["checks"]["dialogue_manager"], "failing", "{body}");
    assert_eq!(body["checks"]["plan_manager"], "ok", "{body}");
    assert!(body["request_id"].is_string(), "{body}");
    // Liveness does not depend on the services behind.
    let (status, _) = get(&client, &format!("{}/health", split.hub_url)).await;
    assert_eq!(status, 200);

    // Without the Plan Manager turns go on (no plans): reported, still ready.
    let split = common::start_split(false).await;
    let (status, body) = get(&client, &format!("{}/ready", split.hub_url)).await;
    assert_eq!(status, 200, "{body}");
    assert_eq!(body["checks"]["plan_manager"], "failing", "{body}");
    assert_eq!(body["checks"]["dialogue_manager"], "ok", "{body}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_service_of_cair_serve_is_ready() {
    use test_support::http::get;
    let system = common::start_system().await;
    let client = reqwest::Client::new();
    let mut addresses = vec![
        ("hub", system.hub),
        ("dialogue-manager", system.dialogue_manager),
        ("plan-manager", system.plan_manager),
    ];
    addresses.extend(system.registration.map(|a| ("registration", a)));
    addresses.extend(system.audio_recorder.map(|a| ("audio-recorder", a)));
    assert_eq!(addresses.len(), 5, "the voice services run");
    for (service, address) in addresses {
        let (status, body) = get(&client, &format!("http://{address}/ready")).await;
        assert_eq!(
            (status, body["service"].as_str()),
            (200, Some(service)),
            "{body}"
        );
        if service == "registration" {
            assert_eq!(body["checks"]["database"], "ok", "{body}");
        }
    }
    system.shutdown().await.unwrap();
}
