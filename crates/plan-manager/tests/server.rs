//! The real server on a loopback port, called over HTTP like the Hub calls it.

use plan_manager::{AppState, run};
use serde_json::json;
use service_api::plan::PlanResponse as PlanAnswer;
use tokio::net::TcpListener;
use tokio::sync::oneshot;

type Server = tokio::task::JoinHandle<std::io::Result<()>>;

/// The service on a free loopback port, and what stops it.
async fn start() -> (std::net::SocketAddr, oneshot::Sender<()>, Server) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = oneshot::channel::<()>();
    let server = tokio::spawn(run(listener, AppState::new(), async {
        let _ = stopped.await;
    }));
    (addr, stop, server)
}

#[tokio::test]
async fn serves_plans_over_http_and_shuts_down() {
    let (addr, stop, server) = start().await;

    let client = reqwest::Client::new();
    let health = client
        .get(format!("http://{addr}/health"))
        .send()
        .await
        .unwrap();
    assert!(health.status().is_success());

    let response = client
        .post(format!("http://{addr}/plan"))
        .json(&json!({
            "language": "en-US",
            "utterances": [
                {"profile_id": "00000000-0000-0000-0000-000000000000", "text": "nice to meet you"},
                {"profile_id": "52e6b438-f2a7-4269-8651-0c5ca6a3a450", "text": "please play let it be"},
            ],
        }))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), reqwest::StatusCode::OK);
    let answer: PlanAnswer = response.json().await.unwrap();
    assert_eq!(answer.plan, "#action=playsong title=let it be");
    assert_eq!(answer.plan_sentence, "Sure, I'm playing let it be.");
    assert_eq!(answer.action.as_deref(), Some("playsong"));
    assert_eq!(
        answer.profile_id.as_deref(),
        Some("52e6b438-f2a7-4269-8651-0c5ca6a3a450")
    );

    let refused = client
        .post(format!("http://{addr}/plan"))
        .json(&json!({"language": "xx", "utterances": []}))
        .send()
        .await
        .unwrap();
    assert_eq!(refused.status(), reqwest::StatusCode::UNPROCESSABLE_ENTITY);
    let body: service_kit::ErrorBody = refused.json().await.unwrap();
    assert_eq!(body.error, "unknown_language");

    stop.send(()).unwrap();
    server.await.unwrap().unwrap();
}

/// Every spelling of a language the rest of the system accepts gets the same plan as its
/// two-letter code; an unknown language is a 4xx JSON error naming it.
#[tokio::test]
async fn every_spelling_of_a_language_gets_the_same_plan() {
    let (addr, stop, server) = start().await;
    let client = reqwest::Client::new();
    let post = |language: &str, text: &str| {
        client.post(format!("http://{addr}/plan")).json(&json!({
            "language": language,
            "utterances": [{"profile_id": "00000000-0000-0000-0000-000000000000", "text": text}],
        }))
    };

    for (code, text, spellings) in [
        (
            "en",
            "turn the volume up",
            &["en_US.UTF-8", "en-US", "EN"][..],
        ),
        (
            "it",
            "alza il volume",
            &["it_IT.UTF-8", "it-IT", "italiano"][..],
        ),
    ] {
        let expected: PlanAnswer = post(code, text).send().await.unwrap().json().await.unwrap();
        assert!(expected.plan.starts_with("#action=volume"), "{expected:?}");
        for spelling in spellings {
            let response = post(spelling, text).send().await.unwrap();
            assert_eq!(response.status(), reqwest::StatusCode::OK, "{spelling}");
            let answer: PlanAnswer = response.json().await.unwrap();
            assert_eq!(answer, expected, "{spelling}");
        }
    }

    let refused = post("fr-FR", "monte le son").send().await.unwrap();
    assert!(refused.status().is_client_error(), "{}", refused.status());
    let content_type = refused.headers()[reqwest::header::CONTENT_TYPE].clone();
    assert!(
        content_type
            .to_str()
            .unwrap()
            .starts_with("application/json")
    );
    let body: service_kit::ErrorBody = refused.json().await.unwrap();
    assert_eq!(body.error, "unknown_language");
    assert!(body.detail.contains("fr-FR"), "{}", body.detail);

    stop.send(()).unwrap();
    server.await.unwrap().unwrap();
}
