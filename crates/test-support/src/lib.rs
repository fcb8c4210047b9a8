//! What the workspace's tests and benchmarks share: the fixtures they read and the harness that
//! runs the real services. A dev-dependency only; nothing here is part of a service.
//!
//! - [`espeak`]: synthetic Italian and English sentences with their transcripts.
//! - [`fsdd`]: recordings of the Free Spoken Digit Dataset (a subset in `fixtures/fsdd`, or the
//!   whole set from `CAIR_FSDD_DIR`), decoded and resampled.
//! - [`reference`](mod@reference): results of established implementations in `fixtures/reference`.
//! - [`service`]: a service's `run(listener, state, shutdown)` on a free loopback port, stopped on
//!   request; free ports; waiting until a service answers `/health`.
//! - [`http`]: JSON and WAV requests answered with `(status, JSON)`.
//! - [`openapi`]: a running service's `/openapi.json` checked against its routes.
//! - [`signal`]: deterministic background noise; float WAVs holding anything.
//! - `voice` (feature `voice`): the Registration and Audio Recorder services with the real models,
//!   and enrolment of an FSDD speaker.
//!
//! Every helper panics with the path or URL at fault: a test that cannot read its fixture fails.

pub mod espeak;
pub mod fsdd;
pub mod http;
pub mod openapi;
pub mod reference;
pub mod service;
pub mod signal;
#[cfg(feature = "voice")]
pub mod voice;

use std::path::PathBuf;

/// The folder of this crate's fixtures (found at compile time, so tests run from any directory).
fn fixtures() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures"))
}
