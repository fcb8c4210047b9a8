//! `POST /turn`: a whole turn as one WAV.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{Query, State};
use service_kit::auth::{Caller, Refusals};
use service_kit::openapi::{Binary, OpenApiRouter, routes};
use service_kit::{ErrorBody, Json};
use speech::audio::{AudioError, load_wav};
use speech::segmenter::{Segmenter, segments};
use tokio::sync::Semaphore;

use speech_to_text::StopOnDrop;

use crate::turn::{TurnAnswer, TurnParams, assemble, process_segment};
use crate::{AppState, RecorderError};

/// The route.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(turn))
}

/// Maps a query rejection to the shared error shape.
pub fn query_error(r: &QueryRejection) -> RecorderError {
    RecorderError::InvalidParameter(r.body_text())
}

/// A whole turn as one WAV: segmented, each segment transcribed and its speaker identified
/// (in parallel), merged into the turn XML the robot sends the Hub. Scope `robot`.
#[utoipa::path(post, path = "/turn", tag = "turns", params(TurnParams),
    request_body(content = inline(Binary), content_type = "audio/wav", description = "The turn's audio (PCM or float WAV, any rate, mono or stereo)"),
    responses(
        (status = 200, description = "The turn XML, its pieces and segments", body = TurnAnswer),
        (status = 413, description = "`body_too_large`", body = ErrorBody),
        (status = 422, description = "`invalid_parameter`, `not_wav` and the other WAV errors (`too_long`, ...), `language_unavailable`", body = ErrorBody),
        (status = 499, description = "`client_gone`: the client closed the connection (logged only)", body = ErrorBody),
        (status = 502, description = "`speech_to_text_failed`", body = ErrorBody),
        Refusals))]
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
    let abandoned = StopOnDrop::default();
    let flag = abandoned.flag();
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
            let (state, slots, abandoned) = (state.clone(), slots.clone(), abandoned.flag());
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
