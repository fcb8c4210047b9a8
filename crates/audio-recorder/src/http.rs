//! `POST /turn`: a whole turn as one WAV.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use axum::Router;
use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use axum::routing::post;
use service_kit::Json;
use service_kit::auth::Caller;
use speech::audio::{AudioError, load_wav};
use speech::segmenter::{Segmenter, segments};
use tokio::sync::Semaphore;

use crate::turn::{TurnAnswer, TurnParams, assemble, process_segment};
use crate::{AppState, RecorderError};

/// The route.
pub fn router() -> Router<AppState> {
    Router::new().route("/turn", post(turn))
}

/// Maps a query rejection to the shared error shape.
pub fn query_error(r: &QueryRejection) -> RecorderError {
    RecorderError::InvalidParameter(r.body_text())
}

async fn turn(
    State(state): State<AppState>,
    Caller(caller): Caller,
    params: Result<Query<TurnParams>, QueryRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<TurnAnswer>, RecorderError> {
    let Query(params) = params.map_err(|r| query_error(&r))?;
    if params.rate.is_some() {
        return Err(RecorderError::InvalidParameter(
            "rate is a parameter of GET /stream; a WAV body carries its own rate".into(),
        ));
    }
    let settings = params.settings(state.config.default_language)?;
    let bytes = body.map_err(|r| RecorderError::Body {
        status: r.status(),
        detail: r.body_text(),
    })?;
    if bytes.is_empty() {
        return Err(AudioError::NotWav("the body is empty".into()).into());
    }
    // The work runs only while the client still waits: when it goes, axum drops this
    // future, `abandoned` is set, and the segmenter (checked every second of audio) and the
    // segments not yet started stop; one in speech-to-text stops at its engine's next step.
    let abandoned = AbandonedOnDrop::default();
    let flag = abandoned.0.clone();
    let max_seconds = state.config.max_audio_seconds;
    let (segs, rate) = tokio::task::spawn_blocking(move || {
        let audio = load_wav(&bytes)?;
        let seconds = audio.samples.len() as f64 / f64::from(audio.sample_rate.max(1));
        if seconds > max_seconds {
            return Err(AudioError::TooLong {
                seconds,
                max: max_seconds,
            }
            .into());
        }
        let mut segmenter = Segmenter::new(settings.segmenter, audio.sample_rate);
        let mut events = Vec::new();
        for second in audio.samples.chunks(audio.sample_rate.max(1) as usize) {
            if flag.load(Ordering::Relaxed) {
                return Err(RecorderError::ClientGone);
            }
            events.extend(segmenter.push(second));
        }
        events.extend(segmenter.finish());
        let segs: Vec<_> = segments(&events).into_iter().cloned().collect();
        Ok::<_, RecorderError>((segs, audio.sample_rate))
    })
    .await
    .map_err(|e| RecorderError::Task(e.to_string()))??;
    tracing::info!(segments = segs.len(), "turn segmented");
    let slots = Arc::new(Semaphore::new(
        std::thread::available_parallelism().map_or(2, |n| n.get()),
    ));
    let tasks: Vec<_> = segs
        .into_iter()
        .map(|seg| {
            let (state, slots, abandoned) = (state.clone(), slots.clone(), abandoned.0.clone());
            let caller = caller.clone();
            tokio::spawn(async move {
                let _slot = slots.acquire_owned().await;
                if abandoned.load(Ordering::Relaxed) {
                    return Err(RecorderError::ClientGone);
                }
                process_segment(&state, &caller, seg, rate, settings, abandoned).await
            })
        })
        .collect();
    let mut results = Vec::with_capacity(tasks.len());
    for t in tasks {
        results.push(t.await.map_err(|e| RecorderError::Task(e.to_string()))??);
    }
    Ok(Json(assemble(results)))
}

/// Set when the request's future is dropped (its client disconnected).
#[derive(Default)]
struct AbandonedOnDrop(Arc<AtomicBool>);

impl Drop for AbandonedOnDrop {
    fn drop(&mut self) {
        if !self.0.swap(true, Ordering::Relaxed) && std::thread::panicking() {
            return;
        }
        tracing::debug!("turn request ended; work not yet started is skipped");
    }
}
