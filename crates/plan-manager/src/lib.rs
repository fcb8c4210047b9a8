//! The Plan Manager: recognises, in what the participants say, requests for the actions
//! the robot client can run, and answers them as the client's `plan` and
//! `plan_sentence` (see `shared/protocol.md`). English and Italian.
//!
//! It owns the action vocabulary and its parameters; it does not own the conversation
//! (the Dialogue Manager) nor the robot's side of running an action (the client).
//!
//! # Layout
//! - [`intent`]: pure recognition, `recognize(text, language) -> Option<PlanRequest>`.
//!   **Architecture Invariant:** no I/O and no HTTP types in it.
//! - [`plan`]: `POST /plan`, the Hub's call. [`error`]: its refusals.
//! - [`app`] / [`run`]: the router (with `GET /health`) and serving a bound listener.
//!
//! # API (internal, called by the Hub)
//! `POST /plan` `{"language": "en-US", "utterances": [{"profile_id": "...", "text": "..."}]}`
//! → `{"plan": "#action=volume level=louder", "plan_sentence": "Sure, I'm turning the volume
//! up.", "action": "volume", "parameters": {"level": "louder"}, "profile_id": "..."}`; nothing
//! requested → `{"plan": "", "plan_sentence": "", "action": null, "parameters": {},
//! "profile_id": null}`. Refusals (4xx) are `{"error", "detail"}`: bad JSON (400), wrong
//! or missing fields (422), not JSON (415), body over [`MAX_BODY_BYTES`] (413), unknown
//! language, empty `utterances` or an empty `profile_id` (422).
//!
//! # Actions and parameters
//! Plan items are `#action=NAME key=value ...`, with the keys and values the 2024 client
//! (`CAIRclient_SoftBank_actions.perform_action`) and the robot's behaviours read: it reads
//! each key with `key=(\w+)` or `key=(.*)` and raises when one is missing, so every key it
//! reads is there, the free-text one (marked *text*) is last and the others are single words
//! from the lists the behaviours accept. Free text keeps the words as said (lower case).
//!
//! | action | parameters | e.g. (en / it) |
//! |---|---|---|
//! | `volume` | `level=louder\|quieter\|high\|normal\|low` (a number of percent as the nearest setting: high 100, normal 60, low 45) | "turn the volume up", "set the volume to 50" / "alza il volume" |
//! | `voicespeed` | `level=faster\|slower\|high\|normal\|low` (percent of normal: over 100 high, 100 normal, under low) | "speak faster" / "parla più lentamente" |
//! | `hello` | — | "say hello to everyone", "wave" / "saluta tutti" |
//! | `namaste` | — | "say namaste" / "saluta all'indiana" |
//! | `konnichiwa` | — | "greet us in japanese" / "fai konnichiwa" |
//! | `time` | — | "what time is it" / "che ore sono" |
//! | `date` | — | "what day is it today" / "che giorno è oggi" |
//! | `weather` | `city=` *text* (no city named, no plan: the behaviour has no default) | "what's the weather in genoa" / "che tempo fa a genova" |
//! | `playsong` | `title=` *text* | "play let it be" / "metti la canzone let it be" |
//! | `playkaraoke` | `title=` *text* | "let's sing let it be" / "facciamo il karaoke di volare" |
//! | `wikisearch` | `what=` *text* | "search leonardo da vinci on wikipedia" / "cerca su wikipedia dante" |
//! | `translate` | `language=` English name in lower case (`french`; the translator capitalises it into NAOqi's name), `what=` *text* | "how do you say thank you in french" / "traduci buongiorno in inglese" |
//! | `dictionary` | `what=` *text* | "what does serendipity mean" / "cosa significa effimero" |
//! | `move` | `where=forward\|back\|left\|right` (a step) | "move to the left" / "spostati a destra" |
//! | `go` | `where=forward\|back\|left\|right` (walk; the behaviour cannot turn round) | "go forward", "turn left" / "vai dritto", "gira a destra" |
//! | `learnplace` | `where=` *text* | "remember this place as the kitchen" / "memorizza questo posto come cucina" |
//! | `setposition` | `where=` *text* | "set your position to the kitchen" / "imposta la tua posizione in cucina" |
//! | `goto` | `where=` *text* | "go to the kitchen" / "vai in cucina" |
//! | `rest` | — | "go to sleep" / "riposati" |
//! | `wakeup` | — | "wake up" / "svegliati" |
//! | `forgetmap` | — | "forget the map" / "cancella la mappa" |
//! | `hug` | — | "give me a hug" / "abbracciami" |
//! | `handshake` | — | "shake my hand" / "stringiamoci la mano" |
//! | `privacy` | — (the robot explains how it handles personal data) | "tell me about your privacy policy" / "parlami della privacy" |
//! | `followme` | — | "follow me" / "seguimi" |
//! | `playmovie` | `title=` *text* | "play the movie the lion king" / "metti il film la vita è bella" |
//! | `showinstructions` | `what=`, empty (the behaviour asks which) | "show me the instructions" / "mostrami le istruzioni" |
//! | `showexercise` | `what=` *text* | "show me an exercise for the arms" / "mostrami l'esercizio per le gambe" |
//! | `registration` | — | "i want to register", "can you register me" / "registrami", "voglio registrarmi" |
//!
//! An utterance is read by the session language's rules, else by the other language's (a
//! group may mix Italian and English); the robot's sentence is in the session's language.
//!
//! Decisions on what is *not* a request:
//! - a request must be the whole utterance, around polite and addressing words
//!   ("pepper can you … please"); requests inside longer sentences are not taken;
//! - first-person wishes are not robot requests, except to register, to hear a song or
//!   to watch a film: "i'd like to go to the sea" is no `goto` (it says where the speaker
//!   would like to be, it does not send the robot there), "go to the kitchen" is;
//! - "play" followed by a game, sport or instrument is no song ("play football"); a song
//!   or movie request without a title ("play some music") gives no plan, because the
//!   client needs `title=`; likewise a named exercise for `showexercise`;
//! - numbers are read in digits (what speech-to-text writes); out-of-range levels give no
//!   plan.

pub mod error;
pub mod intent;
pub mod plan;

use std::future::Future;
use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;

pub use error::PlanError;
pub use intent::{Action, Language, PlanRequest, Recognizer, RulesError, recognize};

/// The largest `POST /plan` body accepted: a turn is a few pieces of at most 512
/// characters each, so 64 KiB is generous and bounds what one request can cost.
pub const MAX_BODY_BYTES: usize = 64 * 1024;

/// The service's state.
#[derive(Clone)]
pub struct AppState {
    /// The compiled rules, built once at start-up and shared by every request.
    pub recognizer: Arc<Recognizer>,
}

impl AppState {
    pub fn new() -> Self {
        Self {
            recognizer: Arc::new(Recognizer::new()),
        }
    }
}

impl Default for AppState {
    fn default() -> Self {
        Self::new()
    }
}

/// The service's routes: `POST /plan`, `GET /health`.
pub fn app(state: AppState) -> Router {
    let routes = service_kit::openapi::router()
        .merge(plan::router())
        .merge(service_kit::health_router("plan-manager"))
        // Everything it needs is loaded before it serves: ready once it answers.
        .merge(service_kit::ready::ready_router("plan-manager", Vec::new()));
    service_kit::openapi::serve_document(
        routes,
        "CAIR-rs Plan Manager",
        "Turns requests for actions in a turn's utterances (\"dance\", \"register me\") into the robot's plans.",
    )
    .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
    .with_state(state)
}

/// Serves the Plan Manager on an already-bound listener until `shutdown` resolves.
pub async fn run(
    listener: impl Into<service_kit::Listener>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    service_kit::serve(listener, app(state), shutdown).await
}
