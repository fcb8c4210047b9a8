//! Audio loading, resampling, the Audio Recorder's RMS segmenter and offline speaker identification
//! (the GE2E voice encoder of resemblyzer 0.1.4, run by our own code). A pure library: no HTTP, no
//! async, no logging; the Audio Recorder and Registration services call it from their handlers
//! (wrap the CPU-heavy calls in `spawn_blocking`).
//!
//! # Layout
//!
//! - [`audio`]: [`audio::Audio`] (mono `f32` on -1..1 plus its rate), [`audio::load_wav`] (8/16/24/32-bit
//!   integer and 32-bit float WAV, channels averaged, typed [`audio::AudioError`]s for everything
//!   malformed), [`audio::resample`] (Kaiser-windowed sinc), [`audio::write_wav_16bit`].
//! - [`segmenter`]: [`segmenter::Segmenter`], an incremental state machine fed with samples in any
//!   pieces (`push`, then `finish`), emitting [`segmenter::Event`]s: `SpeechStarted`, `Segment` (with
//!   start/end times and samples) and `TurnEnded`. [`segmenter::SegmenterConfig::default`] is the
//!   original recorder's timing with an adaptive noise-floor threshold;
//!   [`segmenter::SegmenterConfig::original`] is the fixed threshold of 40.
//! - [`encoder`]: [`encoder::VoiceEncoder`] (weights from `models/voice-encoder/pretrained.pt`, put
//!   there by `scripts/setup/voice-encoder.sh`, or `$CAIR_VOICE_ENCODER`, or an explicit path),
//!   [`encoder::preprocess_wav`], embeddings of utterances, partials and mel segments. Matches
//!   resemblyzer to a cosine of 1.000000 on its own reference outputs.
//! - [`perturb`]: seeded gain, white/pink/babble noise at a given SNR and synthetic room reverberation,
//!   for calibrating and evaluating identification on audio the clean recordings never show.
//! - [`identify`]: [`identify::SpeakerIdentifier`] (enrollment, open-set identification) and
//!   [`identify::SpeakerProfile`] (plain data with `to_bytes`/`from_bytes` for SQLite).
//!
//! # Using it from the services
//!
//! Audio Recorder (one segmenter per stream, fed with whatever the microphone delivers):
//!
//! ```no_run
//! use speech::segmenter::{Event, Segmenter, SegmenterConfig};
//! let mut seg = Segmenter::new(SegmenterConfig::default(), 44_100);
//! # let microphone_block: Vec<f32> = Vec::new();
//! for event in seg.push(&microphone_block) {
//!     match event {
//!         Event::SpeechStarted { .. } => { /* the user started talking */ }
//!         Event::Segment(s) => { /* send s.samples (44.1 kHz) to speech-to-text and identification */ }
//!         Event::TurnEnded { .. } => { /* send the turn's XML */ }
//!     }
//! }
//! ```
//!
//! Registration (profiles live in the database as bytes; enrollment can be continued later):
//!
//! ```no_run
//! use speech::audio::load_wav;
//! use speech::encoder::VoiceEncoder;
//! use speech::identify::{IdentifierConfig, SpeakerIdentifier, SpeakerProfile};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let (wav_bytes, stored_bytes, segment_bytes) = (Vec::<u8>::new(), Vec::<u8>::new(), Vec::<u8>::new());
//! let id = SpeakerIdentifier::new(VoiceEncoder::load(None)?, IdentifierConfig::default());
//! let mut profile = SpeakerProfile::default(); // or SpeakerProfile::from_bytes(&stored_bytes)?
//! let status = id.enroll(&mut profile, &load_wav(&wav_bytes)?);
//! println!("{:.1} s of speech enrolled, enough: {}", status.speech_seconds, status.enough);
//! let stored = profile.to_bytes();
//!
//! let profiles = vec![("alice".to_string(), SpeakerProfile::from_bytes(&stored)?)];
//! let result = id.identify(&load_wav(&segment_bytes)?, profiles.iter().map(|(k, p)| (k.clone(), p)));
//! match result.speaker {
//!     Some(who) => println!("{who} ({:.2})", result.ranking[0].score),
//!     None => println!("unknown speaker: use the generic id"),
//! }
//! # Ok(()) }
//! ```
//!
//! Scores are cosine similarities (0..1 in practice). `result.speaker` is `None` below the
//! calibrated threshold ([`identify::IdentifierConfig::DEFAULT_THRESHOLD`] for segments of ~1 s and
//! more, [`identify::IdentifierConfig::DEFAULT_SHORT_THRESHOLD`] for shorter clips); the protocol's
//! "confidence above 0.3" rule of the retired cloud service maps to this decision.
//!
//! # Invariants
//!
//! Every external input (WAV bytes, checkpoint file, profile bytes) is validated with a typed error;
//! nothing here panics on bad input. Embeddings are the same bits on every CPU: the encoder's
//! products have one summation order with fused multiply-add, whichever kernel runs (see
//! `encoder::gemm`, the only `unsafe`: calls into run-time-detected AVX2/FMA/F16C kernels).

pub mod audio;
pub mod encoder;
pub mod identify;
pub mod perturb;
pub mod segmenter;
