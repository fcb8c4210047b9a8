//! Engine choice and settings: one serde + clap struct that services flatten into their own.

use std::fmt;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Where Debian's `pocketsphinx-en-us` package puts the US English model.
pub const DEBIAN_EN_US_MODEL: &str = "/usr/share/pocketsphinx/model/en-us";

/// Which engine transcribes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// Offline multilingual Whisper base through CTranslate2 (feature `whisper`, the default
    /// when compiled in).
    #[cfg_attr(feature = "whisper", default)]
    Whisper,
    /// Offline CMU pocketsphinx with Debian's US English model (feature `pocketsphinx`): the
    /// small English fallback, and the default without the `whisper` feature.
    #[cfg_attr(not(feature = "whisper"), default)]
    Pocketsphinx,
    /// A server implementing OpenAI's `POST /v1/audio/transcriptions`.
    Http,
}

impl EngineKind {
    /// The name used in configuration and messages.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Whisper => "whisper",
            EngineKind::Pocketsphinx => "pocketsphinx",
            EngineKind::Http => "http",
        }
    }
}

/// Speech-to-text configuration. Every field has a default, so `SttConfig::default()` (or no
/// flags at all) gives the offline Whisper engine (Italian and English), pocketsphinx when built
/// without the `whisper` feature.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default)]
pub struct SttConfig {
    /// Which speech-to-text engine transcribes the segments.
    #[arg(long = "stt-engine", env = "CAIR_STT_ENGINE", value_enum, default_value_t = EngineKind::default())]
    pub engine: EngineKind,
    /// Settings of the offline Whisper engine.
    #[cfg(feature = "whisper")]
    #[command(flatten)]
    pub whisper: crate::WhisperConfig,
    /// Settings of the offline pocketsphinx engine.
    #[command(flatten)]
    pub pocketsphinx: PocketsphinxConfig,
    /// Settings of the OpenAI-compatible HTTP engine.
    #[command(flatten)]
    pub http: HttpConfig,
}

/// Model files of pocketsphinx. English defaults to Debian's `pocketsphinx-en-us`; Debian has no
/// Italian model, so Italian works only when all three Italian paths are given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default)]
// Each flag's default is `Default`'s value: one place for both.
pub struct PocketsphinxConfig {
    /// Directory of the English acoustic model (pocketsphinx `-hmm`).
    #[arg(
        long = "stt-pocketsphinx-en-hmm",
        env = "CAIR_STT_POCKETSPHINX_EN_HMM",
        default_value_os_t = PocketsphinxConfig::default().en_hmm
    )]
    pub en_hmm: PathBuf,
    /// English language model (pocketsphinx `-lm`, ARPA or binary).
    #[arg(
        long = "stt-pocketsphinx-en-lm",
        env = "CAIR_STT_POCKETSPHINX_EN_LM",
        default_value_os_t = PocketsphinxConfig::default().en_lm
    )]
    pub en_lm: PathBuf,
    /// English pronunciation dictionary (pocketsphinx `-dict`).
    #[arg(
        long = "stt-pocketsphinx-en-dict",
        env = "CAIR_STT_POCKETSPHINX_EN_DICT",
        default_value_os_t = PocketsphinxConfig::default().en_dict
    )]
    pub en_dict: PathBuf,
    /// Directory of an Italian acoustic model; with `it_lm` and `it_dict` enables Italian.
    #[arg(long = "stt-pocketsphinx-it-hmm", env = "CAIR_STT_POCKETSPHINX_IT_HMM")]
    pub it_hmm: Option<PathBuf>,
    /// Italian language model.
    #[arg(long = "stt-pocketsphinx-it-lm", env = "CAIR_STT_POCKETSPHINX_IT_LM")]
    pub it_lm: Option<PathBuf>,
    /// Italian pronunciation dictionary.
    #[arg(
        long = "stt-pocketsphinx-it-dict",
        env = "CAIR_STT_POCKETSPHINX_IT_DICT"
    )]
    pub it_dict: Option<PathBuf>,
    /// Most decoders per language, i.e. segments transcribed in parallel (each holds its own
    /// copy of the model state, tens of MB).
    #[arg(
        long = "stt-pocketsphinx-decoders",
        env = "CAIR_STT_POCKETSPHINX_DECODERS",
        default_value_t = PocketsphinxConfig::default().max_decoders
    )]
    pub max_decoders: usize,
}

impl Default for PocketsphinxConfig {
    fn default() -> Self {
        let model = PathBuf::from(DEBIAN_EN_US_MODEL);
        Self {
            en_hmm: model.join("en-us"),
            en_lm: model.join("en-us.lm.bin"),
            en_dict: model.join("cmudict-en-us.dict"),
            it_hmm: None,
            it_lm: None,
            it_dict: None,
            max_decoders: 2,
        }
    }
}

/// The OpenAI-compatible HTTP engine.
#[derive(Clone, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default)]
// Each flag's default is `Default`'s value: one place for both.
pub struct HttpConfig {
    /// Base URL of the server's API, including `/v1` (the engine appends `/audio/transcriptions`),
    /// e.g. `https://api.openai.com/v1` or `http://127.0.0.1:9000/v1`.
    #[arg(
        long = "stt-http-url",
        env = "CAIR_STT_HTTP_URL",
        default_value_t = HttpConfig::default().base_url
    )]
    pub base_url: String,
    /// Model name sent in the `model` field (`whisper-1` for OpenAI).
    #[arg(
        long = "stt-http-model",
        env = "CAIR_STT_HTTP_MODEL",
        default_value_t = HttpConfig::default().model
    )]
    pub model: String,
    /// Bearer token; none is sent when unset. Read from the environment rather than a file, and
    /// never serialised.
    #[arg(
        long = "stt-http-api-key",
        env = "CAIR_STT_HTTP_API_KEY",
        hide_env_values = true
    )]
    #[serde(skip_serializing, default)]
    pub api_key: Option<String>,
    /// Seconds to wait for the whole request, connection included.
    #[arg(
        long = "stt-http-timeout-secs",
        env = "CAIR_STT_HTTP_TIMEOUT_SECS",
        default_value_t = HttpConfig::default().timeout_secs
    )]
    pub timeout_secs: f64,
}

impl Default for HttpConfig {
    fn default() -> Self {
        Self {
            base_url: "http://127.0.0.1:8000/v1".into(),
            model: "whisper-1".into(),
            api_key: None,
            timeout_secs: 30.0,
        }
    }
}

// Hand-written so that the API key never reaches a log line.
impl fmt::Debug for HttpConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("HttpConfig")
            .field("base_url", &self.base_url)
            .field("model", &self.model)
            .field("api_key", &self.api_key.as_ref().map(|_| "<redacted>"))
            .field("timeout_secs", &self.timeout_secs)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        stt: SttConfig,
    }

    #[test]
    fn clap_defaults_equal_default() {
        let cli = Cli::try_parse_from(["test"]).unwrap();
        // Environment variables would change the parse; none of ours is set in tests.
        assert_eq!(cli.stt, SttConfig::default());
    }

    #[test]
    fn flags_select_the_http_engine() {
        let cli = Cli::try_parse_from([
            "test",
            "--stt-engine",
            "http",
            "--stt-http-url",
            "http://127.0.0.1:9/v1",
            "--stt-http-timeout-secs",
            "2.5",
        ])
        .unwrap();
        assert_eq!(cli.stt.engine, EngineKind::Http);
        assert_eq!(cli.stt.http.base_url, "http://127.0.0.1:9/v1");
        assert_eq!(cli.stt.http.timeout_secs, 2.5);
        assert!(Cli::try_parse_from(["test", "--stt-engine", "cloud"]).is_err());
    }

    #[test]
    fn serde_fills_missing_fields_and_hides_the_key() {
        let cfg: SttConfig =
            serde_json::from_str(r#"{"engine": "http", "http": {"api_key": "sk-secret"}}"#)
                .unwrap();
        assert_eq!(cfg.engine, EngineKind::Http);
        assert_eq!(cfg.http.model, "whisper-1");
        assert_eq!(cfg.pocketsphinx, PocketsphinxConfig::default());
        let json = serde_json::to_string(&cfg).unwrap();
        assert!(!json.contains("sk-secret"), "{json}");
        assert!(!format!("{cfg:?}").contains("sk-secret"));
        assert!(serde_json::from_str::<SttConfig>(r#"{"engine": "cloud"}"#).is_err());
    }
}
