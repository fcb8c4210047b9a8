//! The real server on a loopback port, called over HTTP like the Hub calls it.

use plan_manager::plan::PlanAnswer;
use plan_manager::{AppState, run};
use serde_json::json;
use tokio::net::TcpListener;
use tokio::sync::oneshot;

#[tokio::test]
async fn serves_plans_over_http_and_shuts_down() {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = oneshot::channel::<()>();
    let server = tokio::spawn(run(listener, AppState::new(), async {
        let _ = stopped.await;
    }));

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
