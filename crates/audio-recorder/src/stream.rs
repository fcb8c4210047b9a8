//! `GET /stream`: the turn-by-turn form for a live microphone, over a WebSocket.
//!
//! Query: `rate` (required, 4000-192000 Hz) and the parameters of `POST /turn`.
//! Client to server: binary frames of 16-bit little-endian mono PCM, any length (an odd trailing
//! byte is kept for the next frame); a text frame `{"event": "end"}` ends the stream: the open
//! segment is closed and the last turn answered. Closing the socket instead stops the work
//! still running (nothing can be sent after a close).
//!
//! Server to client, JSON text frames:
//! - `{"event": "speech started", "at": s}` when a loud chunk opens a segment;
//! - `{"event": "user finished talking", "silence_start": s, "at": s}` as soon as the segmenter
//!   sees the turn-ending silence (`silence_start` is where that silence began, `at` when it was
//!   complete, seconds from the first sample): the robot can fill the wait for the answer;
//! - `{"event": "turn", "turn_end_s": s, ...TurnAnswer}` once every segment of the turn is
//!   transcribed and identified (segments are processed as soon as they close, not at turn end);
//! - `{"event": "error", "error": name, "detail": text}` when a turn could not be processed;
//! - `{"event": "end"}` after the last turn, then the server closes.
//!
//! Turns are answered in order; the stream continues with the next turn after each.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use axum::extract::rejection::QueryRejection;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use service_kit::ServiceError;
use speech::audio::{MAX_SAMPLE_RATE, MIN_SAMPLE_RATE};
use speech::segmenter::{Event, Segmenter};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use crate::http::query_error;
use crate::turn::{SegmentResult, TurnParams, TurnSettings, assemble, process_segment};
use crate::{AppState, RecorderError};
use service_kit::ErrorBody;
use service_kit::auth::{Caller, Principal, Refusals};
use service_kit::openapi::{OpenApiRouter, routes};

/// Largest accepted WebSocket message (1 MiB: about 12 s of 44.1 kHz PCM).
pub const MAX_FRAME_BYTES: usize = 1 << 20;

/// The route.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(stream))
}

/// A live microphone's turns over a WebSocket: binary frames of 16-bit little-endian mono
/// PCM in, JSON events and turns out (see the module docs). Scope `robot`.
#[utoipa::path(get, path = "/stream", tag = "turns", params(TurnParams),
    responses(
        (status = 101, description = "Switching to the WebSocket: events `speech started`, `user finished talking`, `turn` (a TurnAnswer), `error`, `end`"),
        (status = 422, description = "`invalid_parameter`: `rate` missing or out of range, another parameter wrong, or not a WebSocket upgrade", body = ErrorBody),
        Refusals))]
async fn stream(
    State(state): State<AppState>,
    Caller(caller): Caller,
    params: Result<Query<TurnParams>, QueryRejection>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, RecorderError> {
    let Query(params) = params.map_err(|r| query_error(&r))?;
    let rate = match params.rate {
        None => {
            return Err(RecorderError::InvalidParameter(
                "rate (the PCM sample rate in Hz) is required".into(),
            ));
        }
        Some(r) if !(MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&r) => {
            return Err(RecorderError::InvalidParameter(format!(
                "rate {r} Hz is outside {MIN_SAMPLE_RATE}..={MAX_SAMPLE_RATE}"
            )));
        }
        Some(r) => r,
    };
    let settings = params.settings(state.config.default_language)?;
    let ws = ws.map_err(|r| RecorderError::InvalidParameter(r.body_text()))?;
    Ok(ws
        .max_message_size(MAX_FRAME_BYTES)
        .on_upgrade(move |socket| session(socket, state, caller, settings, rate))
        .into_response())
}

type TurnTask = JoinHandle<()>;

struct Session {
    state: AppState,
    caller: Principal,
    settings: TurnSettings,
    rate: u32,
    out: mpsc::UnboundedSender<serde_json::Value>,
    /// Set once the client is gone: segments still being transcribed stop.
    client_gone: Arc<AtomicBool>,
    /// Segments of the turn in progress, being processed.
    current: Vec<JoinHandle<Result<SegmentResult, RecorderError>>>,
    /// The previous turn's task: each turn waits for it, so answers leave in order.
    previous: Option<TurnTask>,
}

impl Session {
    fn handle(&mut self, events: Vec<Event>) {
        for event in events {
            match event {
                Event::SpeechStarted { speech_start } => {
                    let _ = self
                        .out
                        .send(json!({"event": "speech started", "at": speech_start}));
                }
                Event::Segment(segment) => {
                    let (state, caller) = (self.state.clone(), self.caller.clone());
                    let (rate, settings) = (self.rate, self.settings);
                    let stop = self.client_gone.clone();
                    self.current.push(tokio::spawn(async move {
                        process_segment(&state, &caller, segment, rate, settings, stop).await
                    }));
                }
                Event::TurnEnded { silence_start, at } => {
                    let _ = self.out.send(json!({
                        "event": "user finished talking", "silence_start": silence_start, "at": at
                    }));
                    self.end_turn(at);
                }
            }
        }
    }

    fn end_turn(&mut self, at: f64) {
        let segments = std::mem::take(&mut self.current);
        let previous = self.previous.take();
        let out = self.out.clone();
        self.previous = Some(tokio::spawn(async move {
            if let Some(p) = previous {
                let _ = p.await;
            }
            let mut results = Vec::with_capacity(segments.len());
            for s in segments {
                match s
                    .await
                    .map_err(|e| RecorderError::Task(e.to_string()))
                    .and_then(|r| r)
                {
                    Ok(r) => results.push(r),
                    Err(e) => {
                        let _ = out.send(
                            json!({"event": "error", "error": e.name(), "detail": e.to_string()}),
                        );
                        return;
                    }
                }
            }
            let mut message = serde_json::to_value(assemble(results)).unwrap_or_else(|_| json!({}));
            if let Some(obj) = message.as_object_mut() {
                obj.insert("event".into(), json!("turn"));
                obj.insert("turn_end_s".into(), json!(at));
            }
            let _ = out.send(message);
        }));
    }
}

async fn session(
    socket: WebSocket,
    state: AppState,
    caller: Principal,
    settings: TurnSettings,
    rate: u32,
) {
    let (mut sink, mut source) = socket.split();
    let (out, mut rx) = mpsc::unbounded_channel::<serde_json::Value>();
    let client_gone = Arc::new(AtomicBool::new(false));
    let gone = client_gone.clone();
    let writer = tokio::spawn(async move {
        while let Some(v) = rx.recv().await {
            if sink
                .send(Message::Text(v.to_string().into()))
                .await
                .is_err()
            {
                gone.store(true, Ordering::Relaxed);
                return;
            }
        }
        let _ = sink.send(Message::Close(None)).await;
    });
    let mut segmenter = Segmenter::new(settings.segmenter, rate);
    let mut s = Session {
        state,
        caller,
        settings,
        rate,
        out: out.clone(),
        client_gone: client_gone.clone(),
        current: Vec::new(),
        previous: None,
    };
    let mut odd: Option<u8> = None;
    let mut samples: Vec<f32> = Vec::new();
    let mut pushed: usize = 0;
    while let Some(message) = source.next().await {
        match message {
            Ok(Message::Binary(bytes)) => {
                samples.clear();
                let mut data: &[u8] = &bytes;
                if let (Some(lo), Some(&hi)) = (odd, data.first()) {
                    samples.push(f32::from(i16::from_le_bytes([lo, hi])) / 32768.0);
                    data = &data[1..];
                    odd = None;
                }
                let pairs = data.chunks_exact(2);
                odd = pairs.remainder().first().copied().or(odd);
                samples
                    .extend(pairs.map(|p| f32::from(i16::from_le_bytes([p[0], p[1]])) / 32768.0));
                pushed += samples.len();
                let events = segmenter.push(&samples);
                s.handle(events);
            }
            Ok(Message::Text(text)) => {
                let end = serde_json::from_str::<serde_json::Value>(text.as_str())
                    .ok()
                    .is_some_and(|v| v.get("event").and_then(|e| e.as_str()) == Some("end"));
                if end {
                    break;
                }
                let _ = out.send(json!({
                    "event": "error", "error": "bad_message",
                    "detail": "text frames must be {\"event\": \"end\"}; audio goes in binary frames"
                }));
            }
            Ok(Message::Close(_)) | Err(_) => {
                // Closed or broken: nobody is left to read the answers, so work still running
                // is for nobody.
                client_gone.store(true, Ordering::Relaxed);
                break;
            }
            Ok(Message::Ping(_) | Message::Pong(_)) => {}
        }
    }
    let events = segmenter.finish();
    s.handle(events);
    if !s.current.is_empty() {
        // The stream ended inside a turn: what was said so far is the turn.
        let at = pushed as f64 / f64::from(rate);
        let _ = s
            .out
            .send(json!({"event": "user finished talking", "silence_start": at, "at": at}));
        s.end_turn(at);
    }
    if let Some(p) = s.previous.take() {
        let _ = p.await;
    }
    let _ = out.send(json!({"event": "end"}));
    drop(s);
    drop(out);
    let _ = writer.await;
}
