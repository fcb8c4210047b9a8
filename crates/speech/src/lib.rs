//! Audio loading, resampling, the RMS segmenter and offline speaker identification (GE2E encoder).
//! No HTTP, no async: the Audio Recorder and Registration services call it from their handlers.
//!
//! - [`audio`]: [`audio::Audio`] (mono f32), [`audio::load_wav`], [`audio::resample`],
//!   [`audio::write_wav_16bit`].

pub mod audio;
pub mod encoder;
pub mod identify;
pub mod segmenter;
