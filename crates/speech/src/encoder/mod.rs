//! The GE2E speaker encoder of resemblyzer 0.1.4, run by our own code: weights read from its
//! `pretrained.pt` (PyTorch legacy format, [`checkpoint`]), librosa-compatible mel features
//! ([`mel`]), the LSTM (`model`) and resemblyzer's partial-utterance averaging.
//!
//! The weights are not in the repository: `scripts/setup/voice-encoder.sh` installs them to
//! `models/voice-encoder/pretrained.pt`. [`VoiceEncoder::load`] takes an explicit path, else the
//! `CAIR_VOICE_ENCODER` environment variable, else that default under the repository.

pub mod checkpoint;
mod gemm;
pub mod mel;
mod model;
pub mod preprocess;

use std::ops::Range;
use std::path::{Path, PathBuf};

pub use checkpoint::CheckpointError;
pub use mel::{HOP, Mel, N_MELS, SAMPLE_RATE};
pub use model::EMBEDDING;
pub use preprocess::preprocess_wav;

/// Environment variable naming the checkpoint file.
pub const MODEL_ENV: &str = "CAIR_VOICE_ENCODER";
/// Frames in one partial utterance (1.6 s), as resemblyzer trained it.
pub const PARTIAL_FRAMES: usize = 160;

/// Why the encoder could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum EncoderError {
    /// The checkpoint file does not exist.
    #[error(
        "voice encoder weights not found at {0}: run scripts/setup/voice-encoder.sh (or set CAIR_VOICE_ENCODER)"
    )]
    ModelMissing(PathBuf),
    /// The file exists but cannot be read.
    #[error("cannot read voice encoder weights {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a valid resemblyzer checkpoint.
    #[error("invalid voice encoder checkpoint: {0}")]
    Checkpoint(#[from] CheckpointError),
}

/// Where the weights are looked for when no path is given: `$CAIR_VOICE_ENCODER`, else
/// `<repository>/models/voice-encoder/pretrained.pt`.
pub fn default_model_path() -> PathBuf {
    match std::env::var_os(MODEL_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/voice-encoder/pretrained.pt"),
    }
}

/// How an utterance is cut into partials (resemblyzer's `embed_utterance` arguments).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartialConfig {
    /// Partials per second of audio; 1.3 gives resemblyzer's ~50 % overlap. Must satisfy
    /// `1 <= round(SAMPLE_RATE / rate / HOP) <= frames`.
    pub rate: f64,
    /// Fraction of the last partial that must be real audio for it to be kept (0 < x <= 1).
    pub min_coverage: f64,
    /// Frames per partial (160 = 1.6 s, the training length).
    pub frames: usize,
}

impl Default for PartialConfig {
    /// resemblyzer's defaults: rate 1.3, min_coverage 0.75, 160 frames.
    fn default() -> Self {
        Self {
            rate: 1.3,
            min_coverage: 0.75,
            frames: PARTIAL_FRAMES,
        }
    }
}

/// resemblyzer's `compute_partial_slices`: mel-frame ranges of the partials of an utterance of
/// `n_samples` 16 kHz samples. Always at least one range; ranges may reach past the audio (the
/// waveform is then zero-padded). The waveform range of a mel range `r` is `r * HOP`.
pub fn compute_partial_slices(n_samples: usize, config: &PartialConfig) -> Vec<Range<usize>> {
    let frames = config.frames.max(1);
    let n_frames = (n_samples + 1).div_ceil(HOP);
    // numpy rounds half to even; rates giving an exact .5 step are not used in practice.
    let step = ((f64::from(SAMPLE_RATE) / config.rate) / HOP as f64).round_ties_even();
    let step = if step.is_finite() {
        (step as usize).clamp(1, frames)
    } else {
        frames
    };
    let steps = (n_frames + step + 1).saturating_sub(frames).max(1);
    let mut slices: Vec<Range<usize>> = (0..steps).step_by(step).map(|i| i..i + frames).collect();
    if slices.len() > 1 {
        let last = &slices[slices.len() - 1];
        let coverage =
            (n_samples as f64 - (last.start * HOP) as f64) / ((last.end - last.start) * HOP) as f64;
        if coverage < config.min_coverage {
            slices.pop();
        }
    }
    slices
}

/// An utterance's embedding with its parts.
#[derive(Debug, Clone, PartialEq)]
pub struct UtteranceEmbedding {
    /// L2-normalised mean of the partial embeddings.
    pub embedding: Vec<f32>,
    /// One L2-normalised embedding per partial.
    pub partials: Vec<Vec<f32>>,
    /// Mel-frame range of each partial.
    pub slices: Vec<Range<usize>>,
}

/// Which kernels the encoder runs. Both give the same embeddings bit for bit (one summation order,
/// see the crate docs); `Portable` exists so that tests can prove it on any machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernels {
    /// The fastest this CPU supports (AVX2+FMA+F16C on x86-64 when present).
    #[default]
    Detected,
    /// Plain Rust, as on a CPU without those features.
    Portable,
}

/// The loaded encoder. Immutable after loading, so one instance can be shared between threads.
pub struct VoiceEncoder {
    network: model::Network,
    mel: Mel,
}

impl VoiceEncoder {
    /// Loads the weights from `path`, or from [`default_model_path`] when `None`.
    pub fn load(path: Option<&Path>) -> Result<Self, EncoderError> {
        let path = path.map_or_else(default_model_path, Path::to_path_buf);
        if !path.is_file() {
            return Err(EncoderError::ModelMissing(path));
        }
        let bytes = std::fs::read(&path).map_err(|source| EncoderError::Io {
            path: path.clone(),
            source,
        })?;
        Self::from_bytes(&bytes)
    }

    /// Builds the encoder from the bytes of a `pretrained.pt`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, EncoderError> {
        Self::from_bytes_with(bytes, Kernels::Detected)
    }

    /// [`VoiceEncoder::from_bytes`] with a choice of kernels.
    pub fn from_bytes_with(bytes: &[u8], kernels: Kernels) -> Result<Self, EncoderError> {
        let isa = match kernels {
            Kernels::Detected => gemm::Isa::detect(),
            Kernels::Portable => gemm::Isa::Portable,
        };
        let ck = checkpoint::Checkpoint::parse(bytes)?;
        let network = model::Network::from_checkpoint(&ck, isa)?;
        Ok(Self {
            network,
            mel: Mel::with_isa(isa),
        })
    }

    /// Power mel spectrogram of 16 kHz samples, `frames x N_MELS` row-major.
    pub fn mel_spectrogram(&self, wav: &[f32]) -> Vec<f32> {
        self.mel.spectrogram(wav)
    }

    /// Embeds equal-length mel segments (each `frames x N_MELS`, row-major) in one batch.
    ///
    /// # Panics
    /// When a segment's length is not `frames * N_MELS`.
    pub fn embed_mel_segments(&self, segments: &[&[f32]], frames: usize) -> Vec<Vec<f32>> {
        let batch = segments.len();
        // Interleave to [t][b][mel] for the batched LSTM.
        let mut input = vec![0f32; batch * frames * N_MELS];
        for (b, seg) in segments.iter().enumerate() {
            assert_eq!(
                seg.len(),
                frames * N_MELS,
                "mel segment of the wrong length"
            );
            for t in 0..frames {
                input[(t * batch + b) * N_MELS..(t * batch + b + 1) * N_MELS]
                    .copy_from_slice(&seg[t * N_MELS..(t + 1) * N_MELS]);
            }
        }
        self.network
            .embed_batch(&input, batch, frames)
            .chunks_exact(EMBEDDING)
            .map(<[f32]>::to_vec)
            .collect()
    }

    /// resemblyzer's `embed_utterance` with its default partials.
    pub fn embed_utterance(&self, wav: &[f32]) -> UtteranceEmbedding {
        self.embed_utterance_with(wav, &PartialConfig::default())
    }

    /// `embed_utterance` of a preprocessed 16 kHz waveform: mel of the (zero-padded) waveform, one
    /// embedding per partial, their normalised mean.
    pub fn embed_utterance_with(&self, wav: &[f32], config: &PartialConfig) -> UtteranceEmbedding {
        let slices = compute_partial_slices(wav.len(), config);
        let frames = config.frames.max(1);
        let needed = slices.last().map_or(0, |s| s.end * HOP);
        let mel = if needed >= wav.len() {
            let mut padded = wav.to_vec();
            padded.resize(needed, 0.0);
            self.mel.spectrogram(&padded)
        } else {
            self.mel.spectrogram(wav)
        };
        let segments: Vec<&[f32]> = slices
            .iter()
            .map(|s| &mel[s.start * N_MELS..s.end * N_MELS])
            .collect();
        let partials = self.embed_mel_segments(&segments, frames);
        let embedding = mean_embedding(&partials);
        UtteranceEmbedding {
            embedding,
            partials,
            slices,
        }
    }

    /// Embedding of a whole utterance as one sequence, without cutting or padding to partials: for
    /// clips shorter than a partial, where resemblyzer's zero padding drowns the speech.
    pub fn embed_whole(&self, wav: &[f32]) -> Vec<f32> {
        let mel = self.mel.spectrogram(wav);
        let frames = mel.len() / N_MELS;
        self.embed_mel_segments(&[&mel], frames)
            .pop()
            .unwrap_or_default()
    }
}

/// L2-normalised mean of unit vectors (zero vector for none).
pub fn mean_embedding(vectors: &[Vec<f32>]) -> Vec<f32> {
    let mut mean = vec![0f32; vectors.first().map_or(EMBEDDING, Vec::len)];
    for v in vectors {
        for (m, x) in mean.iter_mut().zip(v) {
            *m += x;
        }
    }
    model::normalise(&mut mean);
    mean
}

/// Cosine similarity (0 when either vector is zero).
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        dot / (na * nb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_slices_match_resemblyzer() {
        let c = PartialConfig::default();
        // The reference's first case: 36480 samples -> [0, 160) and [77, 237) frames.
        assert_eq!(compute_partial_slices(36_480, &c), vec![0..160, 77..237]);
        // Short clips get one padded partial.
        assert_eq!(compute_partial_slices(6_400, &c), vec![0..160]);
        assert_eq!(compute_partial_slices(0, &c), vec![0..160]);
        // 3 s: n_frames 301, steps 219 -> starts 0, 77, 154; the last covers (48000-24640)/25600.
        assert_eq!(
            compute_partial_slices(48_000, &c),
            vec![0..160, 77..237, 154..314]
        );
    }

    #[test]
    fn a_missing_model_names_the_setup_script() {
        let err = VoiceEncoder::load(Some(Path::new("/nonexistent/pretrained.pt")))
            .err()
            .map(|e| e.to_string());
        assert!(err.is_some_and(|e| e.contains("scripts/setup/voice-encoder.sh")));
    }
}
