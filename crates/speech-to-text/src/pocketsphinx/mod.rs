//! The offline engine: CMU pocketsphinx 0.8+5prealpha (Debian's package) through [`ffi`].
//!
//! Debian ships only a US English model. Italian is served only when the configuration names an
//! Italian model ([`PocketsphinxConfig::it_hmm`] and friends); otherwise a request for Italian
//! fails with [`SttError::ModelMissing`] rather than falling back to English, because the English
//! model turns Italian speech into unrelated English words that the dialogue manager would then
//! take for what the person said.

mod ffi;

use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex, MutexGuard};

use speech::audio::Audio;

use crate::{Language, PocketsphinxConfig, SpeechToText, SttError, Transcript, audio};

const ENGINE: &str = "pocketsphinx";

/// The paths of one language's model.
#[derive(Debug, Clone)]
struct Model {
    hmm: PathBuf,
    lm: PathBuf,
    dict: PathBuf,
}

impl Model {
    fn check(&self) -> Result<(), SttError> {
        let need = |p: &Path, dir: bool| {
            let ok = if dir { p.is_dir() } else { p.is_file() };
            if ok {
                Ok(())
            } else {
                Err(SttError::ModelFile {
                    path: p.display().to_string(),
                    reason: format!(
                        "no such {} (install it with scripts/setup/speech-to-text.sh)",
                        if dir { "directory" } else { "file" }
                    ),
                })
            }
        };
        need(&self.hmm, true)?;
        need(&self.hmm.join("mdef"), false)?;
        need(&self.lm, false)?;
        need(&self.dict, false)
    }

    fn options(&self) -> Vec<(&'static str, String)> {
        vec![
            ("-hmm", self.hmm.display().to_string()),
            ("-lm", self.lm.display().to_string()),
            ("-dict", self.dict.display().to_string()),
            ("-samprate", audio::ENGINE_RATE.to_string()),
            // pocketsphinx logs every setting to stderr; the service has its own logging.
            ("-logfn", "/dev/null".into()),
        ]
    }
}

/// Up to `max` decoders for one language, created on demand and reused: a decoder takes about a
/// second to load and is not thread-safe, so each transcription borrows one.
struct Pool {
    model: Model,
    max: usize,
    state: Mutex<PoolState>,
    returned: Condvar,
}

struct PoolState {
    idle: Vec<ffi::Decoder>,
    total: usize,
}

impl Pool {
    fn new(model: Model, max: usize) -> Result<Self, SttError> {
        model.check()?;
        // One decoder now, so a bad model fails at start-up rather than on the first turn.
        let first = Self::load(&model)?;
        Ok(Self {
            model,
            max: max.max(1),
            state: Mutex::new(PoolState {
                idle: vec![first],
                total: 1,
            }),
            returned: Condvar::new(),
        })
    }

    fn load(model: &Model) -> Result<ffi::Decoder, SttError> {
        let options = model.options();
        let pairs: Vec<(&str, &str)> = options.iter().map(|(k, v)| (*k, v.as_str())).collect();
        ffi::Decoder::new(&pairs).map_err(|reason| SttError::Engine {
            engine: ENGINE,
            reason: format!("{reason} (model {})", model.hmm.display()),
        })
    }

    fn lock(&self) -> MutexGuard<'_, PoolState> {
        // The state is a list and a count, consistent at every unlock: a panic elsewhere cannot
        // leave it half-updated, so a poisoned lock is safe to reuse.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn decode(&self, pcm: &[i16]) -> Result<String, SttError> {
        let mut decoder = self.acquire()?;
        let result = decoder.decode(pcm);
        self.lock().idle.push(decoder);
        self.returned.notify_one();
        result.map_err(|reason| SttError::Engine {
            engine: ENGINE,
            reason,
        })
    }

    fn acquire(&self) -> Result<ffi::Decoder, SttError> {
        let mut state = self.lock();
        loop {
            if let Some(d) = state.idle.pop() {
                return Ok(d);
            }
            if state.total < self.max {
                state.total += 1;
                drop(state);
                return Self::load(&self.model).inspect_err(|_| self.lock().total -= 1);
            }
            state = self.returned.wait(state).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// Offline speech-to-text with pocketsphinx.
pub struct PocketsphinxEngine {
    english: Pool,
    italian: Option<Pool>,
}

impl PocketsphinxEngine {
    /// Loads the English model (and the Italian one when configured); fails with
    /// [`SttError::ModelFile`] when a file is missing, [`SttError::Config`] when only some Italian
    /// paths are given.
    pub fn new(config: &PocketsphinxConfig) -> Result<Self, SttError> {
        let english = Pool::new(
            Model {
                hmm: config.en_hmm.clone(),
                lm: config.en_lm.clone(),
                dict: config.en_dict.clone(),
            },
            config.max_decoders,
        )?;
        let italian = match (&config.it_hmm, &config.it_lm, &config.it_dict) {
            (Some(hmm), Some(lm), Some(dict)) => Some(Pool::new(
                Model {
                    hmm: hmm.clone(),
                    lm: lm.clone(),
                    dict: dict.clone(),
                },
                config.max_decoders,
            )?),
            (None, None, None) => None,
            _ => {
                return Err(SttError::Config(
                    "an Italian pocketsphinx model needs all of it_hmm, it_lm and it_dict".into(),
                ));
            }
        };
        Ok(Self { english, italian })
    }

    fn pool(&self, language: Language) -> Result<&Pool, SttError> {
        match language {
            Language::En => Ok(&self.english),
            Language::It => self.italian.as_ref().ok_or_else(|| SttError::ModelMissing {
                engine: ENGINE,
                language,
                hint: "Debian ships no Italian pocketsphinx model; set --stt-pocketsphinx-it-hmm, \
                       --stt-pocketsphinx-it-lm and --stt-pocketsphinx-it-dict to one, or use \
                       the http engine"
                    .into(),
            }),
        }
    }
}

impl SpeechToText for PocketsphinxEngine {
    fn transcribe(&self, audio: &Audio, language: Language) -> Result<Transcript, SttError> {
        let pool = self.pool(language)?;
        let pcm = audio::to_pcm16(audio)?;
        let raw = pool.decode(&pcm)?;
        Ok(Transcript::from_raw(&raw, language))
    }

    fn languages(&self) -> Vec<Language> {
        let mut languages = vec![Language::En];
        if self.italian.is_some() {
            languages.push(Language::It);
        }
        languages
    }

    fn name(&self) -> &'static str {
        ENGINE
    }
}
