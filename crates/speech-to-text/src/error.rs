//! The one error type of every engine.

use crate::Language;

/// Why a transcription (or building an engine) failed.
#[derive(Debug, thiserror::Error)]
pub enum SttError {
    /// A language code that is neither English nor Italian.
    #[error("unsupported language code {0:?} (expected en-US or it-IT)")]
    UnsupportedLanguage(String),
    /// The engine has no model for the requested language (e.g. Debian ships no Italian
    /// pocketsphinx model).
    #[error("the {engine} engine has no model for {}: {hint}", language.bcp47())]
    ModelMissing {
        /// Engine name as in [`crate::EngineKind`].
        engine: &'static str,
        /// The language asked for.
        language: Language,
        /// What to install or configure.
        hint: String,
    },
    /// A model file or directory named by the configuration does not exist or cannot be read.
    #[error("model file {path} is unusable: {reason}")]
    ModelFile {
        /// The file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The audio cannot be transcribed as given (empty, zero rate, non-finite samples, too long).
    #[error("invalid audio: {0}")]
    InvalidAudio(String),
    /// A WAV upload could not be decoded.
    #[error("invalid WAV: {0}")]
    Wav(#[from] speech::audio::AudioError),
    /// The configuration is inconsistent (bad URL, engine not compiled in, ...).
    #[error("invalid speech-to-text configuration: {0}")]
    Config(String),
    /// The offline engine itself failed.
    #[error("{engine} failed: {reason}")]
    Engine {
        /// Engine name.
        engine: &'static str,
        /// What failed.
        reason: String,
    },
    /// The HTTP engine could not connect to its server.
    #[error("speech-to-text server {url} is unreachable: {reason}")]
    Unreachable {
        /// The endpoint.
        url: String,
        /// The connection error.
        reason: String,
    },
    /// The HTTP engine's request ran past its configured timeout.
    #[error("speech-to-text server {url} did not answer within {seconds} s")]
    Timeout {
        /// The endpoint.
        url: String,
        /// The configured timeout.
        seconds: f64,
    },
    /// The server answered with a non-2xx status.
    #[error("speech-to-text server answered HTTP {status}: {body}")]
    Status {
        /// The HTTP status code.
        status: u16,
        /// The start of the answer's body, to tell why.
        body: String,
    },
    /// The server answered 2xx, but not with `{"text": "..."}`.
    #[error("speech-to-text server sent a malformed answer: {0}")]
    BadResponse(String),
    /// The caller gave the transcription up ([`crate::SpeechToText::transcribe_until`]).
    #[error("the transcription was stopped: its result is no longer wanted")]
    Stopped,
}
