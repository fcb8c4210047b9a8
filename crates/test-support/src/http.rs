//! Requests whose answers are JSON, returned as `(status, body)`; a body that is not JSON fails
//! the test with the URL, status and text.

use serde_json::Value;

async fn answer(url: &str, response: reqwest::Response) -> (u16, Value) {
    let status = response.status().as_u16();
    let text = response
        .text()
        .await
        .unwrap_or_else(|e| panic!("{url}: {e}"));
    let value = serde_json::from_str(&text)
        .unwrap_or_else(|_| panic!("{url}: not JSON ({status}): {text}"));
    (status, value)
}

/// `GET url`.
pub async fn get(http: &reqwest::Client, url: &str) -> (u16, Value) {
    let response = http
        .get(url)
        .send()
        .await
        .unwrap_or_else(|e| panic!("GET {url}: {e}"));
    answer(url, response).await
}

/// `POST url` with a JSON body.
pub async fn post_json(http: &reqwest::Client, url: &str, body: Value) -> (u16, Value) {
    let response = http
        .post(url)
        .json(&body)
        .send()
        .await
        .unwrap_or_else(|e| panic!("POST {url}: {e}"));
    answer(url, response).await
}

/// `POST url` with a WAV file (`content-type: audio/wav`).
pub async fn post_wav(http: &reqwest::Client, url: &str, wav: Vec<u8>) -> (u16, Value) {
    let response = http
        .post(url)
        .header("content-type", "audio/wav")
        .body(wav)
        .send()
        .await
        .unwrap_or_else(|e| panic!("POST {url}: {e}"));
    answer(url, response).await
}
