//! Open-set speaker identification on top of the GE2E encoder, for rooms.
//!
//! Enrollment accumulates speech into a [`SpeakerProfile`] (more audio can be added at any time);
//! the profile is plain data ([`SpeakerProfile::to_bytes`]) for the Registration service to keep in
//! SQLite. Identification embeds a segment, scores it against every candidate profile (cosine
//! similarity), ranks them, and answers "unknown" (the generic speaker) when the best score is below
//! the threshold for the segment's estimated SNR.
//!
//! **Level.** Preprocessing ([`crate::encoder::preprocess`]) finds speech relative to the
//! recording's own noise floor and brings it to -30 dBFS, so the microphone gain does not matter
//! (the encoder itself is level-sensitive: cosine 0.95 between one recording at -23 and -30 dBFS).
//!
//! **Enrollment** (multi-condition): the kept speech is cut into whole 2.5 s chunks, the length of
//! a typical query, each embedded as one sequence; the same is done for three copies of it with
//! white and pink noise at 15 dB and a reverberant room ([`ENROLLMENT_AUGMENTATIONS`]), so that a
//! profile also holds the voice as a noisy room delivers it. On the `speaker_id` benchmark with
//! enrollments drawn across FSDD's sessions (`SPEAKER_ID_ENROLL=mixed`), top-1 pooled over all
//! conditions went from 91.3 % (resemblyzer's 1.6 s partials) to 94.7 % (2.5 s chunks) and 95.6 %
//! (chunks and the noisy copies). Uploads
//! with less than 1 s of speech or an estimated SNR under 12 dB are refused
//! ([`SpeakerIdentifier::enroll_checked`]).
//!
//! **Open-set rule**: a quality measure function (QMF) threshold, i.e. score calibration that
//! depends on a measured quality of the trial (Mandasari, Saeidi, McLaren, van Leeuwen, "Quality
//! Measure Functions for Calibration of Speaker Recognition Systems in Various Duration
//! Conditions", IEEE TASLP 2013, used there with duration; SNR is the other common quality
//! measure). The threshold is piecewise linear in the segment's estimated SNR through anchors at
//! 10, 20 and 30 dB, each the equal-error threshold of speakers held out of the evaluation
//! (`benches/speaker_id.rs`, leave two speakers out, six rotations; the defaults are their mean).
//! Why not cohort score normalisation (T-norm / AS-norm): the only human voices here are the four
//! FSDD speakers, which any check also enrolls, so a shipped cohort would contain the targets; a
//! cohort of 80 espeak-ng voices was tried and barely moved the equal error rate (24.8 % to 22.0 %
//! pooled over conditions), and the other enrolled profiles are too few (one to three) for the
//! cohort statistics. Noise raises impostor scores more than this rule can follow: the benchmark's
//! false acceptance of unenrolled speakers stays far above 5 % under noise (see its tables).
//!
//! **Short clips** (a single word, ~0.4 s): resemblyzer zero-pads such a clip to 1.6 s, which
//! drowns it; it is embedded as it is and compared with the profile's mean of 0.5 s windows, and
//! judged by `short_threshold`.
//!
//! Segments of 1 to 3.2 s are embedded whole (one LSTM pass, no padding); longer ones in
//! non-overlapping 2.5 s partials.

use crate::audio::Audio;
use crate::encoder::preprocess::{
    MAX_REPORTED_SNR_DB, PreprocessReport, TARGET_DBFS, normalize_volume, preprocess_wav_report,
};
use crate::encoder::{
    EMBEDDING, HOP, N_MELS, PartialConfig, SAMPLE_RATE, VoiceEncoder, cosine, mean_embedding,
    preprocess_wav,
};
use crate::perturb::{NoiseKind, Perturbation};

/// The copies of the enrollment speech that multi-condition enrollment also embeds: white and pink
/// noise at 15 dB SNR, and a reverberant room (RT60 0.4 s) with pink noise at 25 dB.
pub const ENROLLMENT_AUGMENTATIONS: [Perturbation; 3] = [
    Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::White, 15.0)),
        rt60: None,
    },
    Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::Pink, 15.0)),
        rt60: None,
    },
    Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::Pink, 25.0)),
        rt60: Some(0.4),
    },
];

/// Why an enrollment upload was not added to the profile.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EnrollmentRefused {
    /// The upload holds less speech than an enrollment can use.
    #[error(
        "only {speech_seconds:.1} s of speech found (at least {required_seconds:.1} s per upload): please record more speech"
    )]
    TooLittleSpeech {
        /// Speech found.
        speech_seconds: f64,
        /// Speech required per upload.
        required_seconds: f64,
    },
    /// The upload's estimated SNR is too low for a reliable profile.
    #[error(
        "the recording is too noisy (estimated SNR {snr_db:.1} dB, at least {required_db:.1} dB needed): please record again somewhere quieter or closer to the microphone"
    )]
    TooNoisy {
        /// Estimated SNR.
        snr_db: f64,
        /// SNR required.
        required_db: f64,
    },
}

/// Frames of the short windows used for short clips (0.5 s).
pub const SHORT_WINDOW_FRAMES: usize = 50;

/// Identification parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifierConfig {
    /// Speech (after silence trimming) an enrollment needs to be considered complete, in seconds
    /// (default 20).
    pub enough_speech_seconds: f64,
    /// Best scores below this are "unknown" for a query of high SNR (at or above `snr_high_db`;
    /// default [`IdentifierConfig::DEFAULT_THRESHOLD`]).
    pub threshold: f32,
    /// The same for a query of low SNR (at or below `snr_low_db`); in between, the threshold is
    /// interpolated piecewise linearly in the query's estimated SNR through `mid_snr_threshold` (a
    /// quality measure function, see the module docs). Default [`IdentifierConfig::DEFAULT_LOW_SNR_THRESHOLD`].
    pub low_snr_threshold: f32,
    /// The threshold for a query of `snr_mid_db` (default [`IdentifierConfig::DEFAULT_MID_SNR_THRESHOLD`]).
    pub mid_snr_threshold: f32,
    /// SNR (dB) at and below which `low_snr_threshold` applies (default 10).
    pub snr_low_db: f64,
    /// SNR (dB) of `mid_snr_threshold` (default 20).
    pub snr_mid_db: f64,
    /// SNR (dB) at and above which `threshold` applies (default 30).
    pub snr_high_db: f64,
    /// Enrollment audio whose estimated SNR is below this is refused as too noisy (default 12 dB).
    pub min_enroll_snr_db: f64,
    /// An enrollment upload with less speech than this is refused (default 1 s).
    pub min_enroll_upload_seconds: f64,
    /// Enrollment speech is embedded in whole chunks of this length, as queries are (default 2.5 s).
    pub enroll_chunk_seconds: f64,
    /// Also embed noisy and reverberant copies of the enrollment speech (multi-condition enrollment,
    /// default true), so that a profile holds the voice as a room will deliver it.
    pub augment_enrollment: bool,
    /// The same for short clips, whose scores against the short-window profile run higher (default
    /// [`IdentifierConfig::DEFAULT_SHORT_THRESHOLD`]).
    pub short_threshold: f32,
    /// Segments with less speech than this use the short-clip path, in seconds (default 1.0).
    pub short_clip_seconds: f64,
    /// Segments shorter than this (but not short clips) are embedded as one sequence, without
    /// cutting or padding, in seconds (default 3.2, two partials).
    pub whole_below_seconds: f64,
    /// Partials for longer segments (default 2.5 s without overlap, the enrollment chunk length).
    pub query_partials: PartialConfig,
}

impl IdentifierConfig {
    /// The acceptance threshold for a query of estimated SNR `snr_db` (see `low_snr_threshold`).
    pub fn threshold_at(&self, snr_db: f64) -> f32 {
        let between = |snr: f64, (x0, y0): (f64, f32), (x1, y1): (f64, f32)| {
            let t = ((snr - x0) / (x1 - x0).max(1e-9)).clamp(0.0, 1.0) as f32;
            y0 + (y1 - y0) * t
        };
        let low = (self.snr_low_db, self.low_snr_threshold);
        let mid = (self.snr_mid_db, self.mid_snr_threshold);
        let high = (self.snr_high_db, self.threshold);
        if snr_db <= self.snr_mid_db {
            between(snr_db, low, mid)
        } else {
            between(snr_db, mid, high)
        }
    }
}

impl IdentifierConfig {
    /// High-SNR threshold: the mean over the `speaker_id` benchmark's six leave-two-speakers-out
    /// calibrations of the equal-error threshold on queries of 30 dB SNR and cleaner.
    pub const DEFAULT_THRESHOLD: f32 = 0.667;
    /// Mid-SNR threshold: the same on queries of 20 dB SNR (and the reverberant room).
    pub const DEFAULT_MID_SNR_THRESHOLD: f32 = 0.718;
    /// Low-SNR threshold: the same on queries of 10 dB SNR.
    pub const DEFAULT_LOW_SNR_THRESHOLD: f32 = 0.697;
    /// Threshold for short clips (~0.4 s): the equal-error point of the `speaker_id` benchmark's
    /// single recordings (EER ~4 %).
    pub const DEFAULT_SHORT_THRESHOLD: f32 = 0.83;
}

impl Default for IdentifierConfig {
    fn default() -> Self {
        Self {
            enough_speech_seconds: 20.0,
            threshold: Self::DEFAULT_THRESHOLD,
            low_snr_threshold: Self::DEFAULT_LOW_SNR_THRESHOLD,
            mid_snr_threshold: Self::DEFAULT_MID_SNR_THRESHOLD,
            snr_low_db: 10.0,
            snr_mid_db: 20.0,
            snr_high_db: 30.0,
            min_enroll_snr_db: 12.0,
            min_enroll_upload_seconds: 1.0,
            enroll_chunk_seconds: 2.5,
            augment_enrollment: true,
            short_threshold: Self::DEFAULT_SHORT_THRESHOLD,
            short_clip_seconds: 1.0,
            whole_below_seconds: 3.2,
            query_partials: PartialConfig {
                rate: 0.4,
                min_coverage: 0.5,
                frames: 250,
            },
        }
    }
}

/// Why profile bytes could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// Not a profile of this format (wrong magic or version).
    #[error("not a speaker profile (bad header)")]
    BadHeader,
    /// Shorter or longer than its header says.
    #[error("speaker profile has {found} bytes, expected {expected}")]
    BadLength {
        /// Bytes present.
        found: usize,
        /// Bytes the header implies.
        expected: usize,
    },
    /// Negative or non-finite values.
    #[error("speaker profile holds invalid values")]
    InvalidValues,
}

/// What a speaker's enrollment has accumulated: unnormalised sums of unit embeddings, so that adding
/// audio later is exact.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SpeakerProfile {
    /// Seconds of speech (after silence trimming) enrolled so far.
    pub speech_seconds: f64,
    /// Number of enrollment chunk embeddings summed in `partial_sum` (2.5 s chunks of the speech and
    /// of its augmented copies; 1.6 s partials in profiles made before).
    pub partial_count: u32,
    /// Sum of the chunk embeddings.
    pub partial_sum: Vec<f32>,
    /// Number of short windows summed in `short_sum`.
    pub short_count: u32,
    /// Sum of the short-window embeddings.
    pub short_sum: Vec<f32>,
}

const PROFILE_MAGIC: &[u8; 8] = b"CAIRSPK1";

impl SpeakerProfile {
    /// Unit-norm embedding for segments of normal length (zero before any enrollment).
    pub fn embedding(&self) -> Vec<f32> {
        normalised(&self.partial_sum)
    }

    /// Unit-norm embedding for short clips.
    pub fn short_embedding(&self) -> Vec<f32> {
        normalised(&self.short_sum)
    }

    /// True when nothing has been enrolled.
    pub fn is_empty(&self) -> bool {
        self.partial_count == 0
    }

    /// Serialises: magic `CAIRSPK1`, then little-endian f64 seconds, u32 partial count, u32 short
    /// count, and the two sums of [`EMBEDDING`] f32 each.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(8 + 16 + 8 * EMBEDDING);
        out.extend_from_slice(PROFILE_MAGIC);
        out.extend_from_slice(&self.speech_seconds.to_le_bytes());
        out.extend_from_slice(&self.partial_count.to_le_bytes());
        out.extend_from_slice(&self.short_count.to_le_bytes());
        for sum in [&self.partial_sum, &self.short_sum] {
            for i in 0..EMBEDDING {
                out.extend_from_slice(&sum.get(i).copied().unwrap_or(0.0).to_le_bytes());
            }
        }
        out
    }

    /// Reads what [`SpeakerProfile::to_bytes`] wrote.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ProfileError> {
        let expected = 8 + 16 + 8 * EMBEDDING;
        if bytes.len() < 8 || &bytes[..8] != PROFILE_MAGIC {
            return Err(ProfileError::BadHeader);
        }
        if bytes.len() != expected {
            return Err(ProfileError::BadLength {
                found: bytes.len(),
                expected,
            });
        }
        let f64_at = |at: usize| f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or([0; 8]));
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap_or([0; 4]));
        let floats = |at: usize| -> Vec<f32> {
            bytes[at..at + 4 * EMBEDDING]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let profile = Self {
            speech_seconds: f64_at(8),
            partial_count: u32_at(16),
            short_count: u32_at(20),
            partial_sum: floats(24),
            short_sum: floats(24 + 4 * EMBEDDING),
        };
        let finite = profile
            .partial_sum
            .iter()
            .chain(&profile.short_sum)
            .all(|v| v.is_finite());
        if !finite || !profile.speech_seconds.is_finite() || profile.speech_seconds < 0.0 {
            return Err(ProfileError::InvalidValues);
        }
        Ok(profile)
    }
}

fn normalised(sum: &[f32]) -> Vec<f32> {
    if sum.is_empty() {
        return vec![0.0; EMBEDDING];
    }
    mean_embedding(&[sum.to_vec()])
}

/// Where an enrollment stands after adding audio.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnrollmentStatus {
    /// Seconds of speech held (after silence trimming).
    pub speech_seconds: f64,
    /// Seconds still missing for a complete enrollment (0 when enough).
    pub remaining_seconds: f64,
    /// True when `speech_seconds >= enough_speech_seconds`.
    pub enough: bool,
}

/// A segment's embedding, computed once and scored against any number of profiles.
#[derive(Debug, Clone, PartialEq)]
pub struct Query {
    /// Seconds of speech after preprocessing.
    pub speech_seconds: f64,
    /// True when the segment took the short-clip path.
    pub short: bool,
    /// Estimated SNR of the segment in dB ([`PreprocessReport::snr_db`]).
    pub snr_db: f64,
    /// Unit-norm embedding.
    pub embedding: Vec<f32>,
}

/// One candidate's score.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scored<K> {
    /// The caller's key for the profile (e.g. the speaker id).
    pub speaker: K,
    /// Cosine similarity, -1..1 (in practice 0..1: embeddings are non-negative).
    pub score: f32,
}

/// The answer to "who is speaking?".
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Identification<K> {
    /// Every candidate, best first.
    pub ranking: Vec<Scored<K>>,
    /// The best candidate when its score reaches the threshold; `None` means the generic speaker.
    pub speaker: Option<K>,
    /// The threshold that was applied.
    pub threshold: f32,
    /// Seconds of speech the decision rests on (0: nothing to identify).
    pub speech_seconds: f64,
}

/// Enrollment and identification with one loaded encoder. Immutable: share it between threads.
pub struct SpeakerIdentifier {
    encoder: VoiceEncoder,
    config: IdentifierConfig,
}

impl SpeakerIdentifier {
    /// Wraps a loaded encoder.
    pub fn new(encoder: VoiceEncoder, config: IdentifierConfig) -> Self {
        Self { encoder, config }
    }

    /// The configuration in force.
    pub fn config(&self) -> &IdentifierConfig {
        &self.config
    }

    /// The encoder.
    pub fn encoder(&self) -> &VoiceEncoder {
        &self.encoder
    }

    /// Adds the speech of `audio` (any rate) to `profile`.
    pub fn enroll(&self, profile: &mut SpeakerProfile, audio: &Audio) -> EnrollmentStatus {
        let wav = preprocess_wav(audio);
        self.enroll_preprocessed(profile, &wav)
    }

    /// Checks an enrollment upload and, when it is usable, adds it to `profile`. Too little speech
    /// or too much noise leaves the profile untouched and says so: a weak profile is never made
    /// silently.
    pub fn enroll_checked(
        &self,
        profile: &mut SpeakerProfile,
        audio: &Audio,
    ) -> Result<(EnrollmentStatus, PreprocessReport), EnrollmentRefused> {
        let (wav, report) = preprocess_wav_report(audio);
        if report.speech_seconds < self.config.min_enroll_upload_seconds {
            return Err(EnrollmentRefused::TooLittleSpeech {
                speech_seconds: report.speech_seconds,
                required_seconds: self.config.min_enroll_upload_seconds,
            });
        }
        if report.snr_db < self.config.min_enroll_snr_db {
            return Err(EnrollmentRefused::TooNoisy {
                snr_db: report.snr_db,
                required_db: self.config.min_enroll_snr_db,
            });
        }
        Ok((self.enroll_preprocessed(profile, &wav), report))
    }

    /// [`SpeakerIdentifier::enroll`] for audio already through [`preprocess_wav`].
    pub fn enroll_preprocessed(
        &self,
        profile: &mut SpeakerProfile,
        wav: &[f32],
    ) -> EnrollmentStatus {
        let seconds = wav.len() as f64 / 16_000.0;
        if !wav.is_empty() {
            let long = self.chunk_embeddings(wav);
            accumulate(&mut profile.partial_sum, &long);
            profile.partial_count += long.len() as u32;
            let short = self.window_embeddings(wav);
            accumulate(&mut profile.short_sum, &short);
            profile.short_count += short.len() as u32;
            profile.speech_seconds += seconds;
        }
        self.status(profile)
    }

    /// Where `profile`'s enrollment stands.
    pub fn status(&self, profile: &SpeakerProfile) -> EnrollmentStatus {
        let need = self.config.enough_speech_seconds;
        EnrollmentStatus {
            speech_seconds: profile.speech_seconds,
            remaining_seconds: (need - profile.speech_seconds).max(0.0),
            enough: profile.speech_seconds >= need,
        }
    }

    /// Embeds a segment (any rate) for scoring.
    pub fn query(&self, audio: &Audio) -> Query {
        let (wav, report) = preprocess_wav_report(audio);
        self.query_preprocessed_with_snr(&wav, report.snr_db)
    }

    /// [`SpeakerIdentifier::query`] for audio already through [`preprocess_wav`], taken as clean.
    pub fn query_preprocessed(&self, wav: &[f32]) -> Query {
        self.query_preprocessed_with_snr(wav, MAX_REPORTED_SNR_DB)
    }

    /// [`SpeakerIdentifier::query_preprocessed`] with the SNR preprocessing estimated.
    pub fn query_preprocessed_with_snr(&self, wav: &[f32], snr_db: f64) -> Query {
        let speech_seconds = wav.len() as f64 / 16_000.0;
        let short = speech_seconds < self.config.short_clip_seconds;
        let embedding = if wav.is_empty() {
            vec![0.0; EMBEDDING]
        } else if short || speech_seconds < self.config.whole_below_seconds {
            self.encoder.embed_whole(wav)
        } else {
            self.encoder
                .embed_utterance_with(wav, &self.config.query_partials)
                .embedding
        };
        Query {
            speech_seconds,
            short,
            snr_db,
            embedding,
        }
    }

    /// Cosine similarity of a query with a profile, on the profile side that matches its length.
    pub fn score(&self, query: &Query, profile: &SpeakerProfile) -> f32 {
        if query.short && profile.short_count > 0 {
            cosine(&query.embedding, &profile.short_embedding())
        } else {
            cosine(&query.embedding, &profile.embedding())
        }
    }

    /// Ranks `candidates` for `audio`; see [`Identification`].
    pub fn identify<'p, K: Clone>(
        &self,
        audio: &Audio,
        candidates: impl IntoIterator<Item = (K, &'p SpeakerProfile)>,
    ) -> Identification<K> {
        self.identify_query(&self.query(audio), candidates)
    }

    /// [`SpeakerIdentifier::identify`] for an already computed [`Query`].
    pub fn identify_query<'p, K: Clone>(
        &self,
        query: &Query,
        candidates: impl IntoIterator<Item = (K, &'p SpeakerProfile)>,
    ) -> Identification<K> {
        let mut ranking: Vec<Scored<K>> = candidates
            .into_iter()
            .filter(|(_, p)| !p.is_empty())
            .map(|(speaker, p)| Scored {
                speaker,
                score: if query.speech_seconds > 0.0 {
                    self.score(query, p)
                } else {
                    0.0
                },
            })
            .collect();
        ranking.sort_by(|a, b| b.score.total_cmp(&a.score));
        let threshold = if query.short {
            self.config.short_threshold
        } else {
            self.config.threshold_at(query.snr_db)
        };
        let speaker = ranking
            .first()
            .filter(|s| query.speech_seconds > 0.0 && s.score >= threshold)
            .map(|s| s.speaker.clone());
        Identification {
            ranking,
            speaker,
            threshold,
            speech_seconds: query.speech_seconds,
        }
    }

    /// The enrollment embeddings of a preprocessed waveform: whole `enroll_chunk_seconds` chunks (the
    /// last kept when at least half a chunk; a shorter recording is one chunk), of the speech as
    /// recorded and, with `augment_enrollment`, of [`ENROLLMENT_AUGMENTATIONS`] copies of it.
    pub fn chunk_embeddings(&self, wav: &[f32]) -> Vec<Vec<f32>> {
        let mut versions = vec![wav.to_vec()];
        if self.config.augment_enrollment {
            for (i, p) in ENROLLMENT_AUGMENTATIONS.iter().enumerate() {
                let copy = p.apply(wav, SAMPLE_RATE, &[], 0xE11 + i as u64);
                versions.push(normalize_volume(copy, TARGET_DBFS));
            }
        }
        let n = ((self.config.enroll_chunk_seconds * f64::from(SAMPLE_RATE)) as usize).max(HOP);
        let mut out = Vec::new();
        for v in &versions {
            let mut chunks: Vec<&[f32]> = v.chunks(n).collect();
            if chunks.len() > 1 && chunks.last().is_some_and(|c| c.len() < n / 2) {
                chunks.pop();
            }
            // Equal-length chunks run as one batch; the shorter last one alone.
            let (full, rest): (Vec<&[f32]>, Vec<&[f32]>) =
                chunks.into_iter().partition(|c| c.len() == n);
            if !full.is_empty() {
                let mels: Vec<Vec<f32>> = full
                    .iter()
                    .map(|c| self.encoder.mel_spectrogram(c))
                    .collect();
                let frames = mels[0].len() / N_MELS;
                let refs: Vec<&[f32]> = mels.iter().map(Vec::as_slice).collect();
                out.extend(self.encoder.embed_mel_segments(&refs, frames));
            }
            out.extend(rest.iter().map(|c| self.encoder.embed_whole(c)));
        }
        out
    }

    /// Embeddings of consecutive non-overlapping 0.5 s windows of a preprocessed waveform, run as
    /// one batch (the last, partial window is kept when it is at least half a window).
    pub fn window_embeddings(&self, wav: &[f32]) -> Vec<Vec<f32>> {
        let mel = self.encoder.mel_spectrogram(wav);
        let frames = mel.len() / N_MELS;
        let w = SHORT_WINDOW_FRAMES;
        let segments: Vec<&[f32]> = (0..frames / w)
            .map(|i| &mel[i * w * N_MELS..(i + 1) * w * N_MELS])
            .collect();
        if segments.is_empty() && frames > 0 {
            return vec![self.encoder.embed_whole(wav)];
        }
        let tail = frames % w;
        let mut out = self.encoder.embed_mel_segments(&segments, w);
        if tail >= w / 2 {
            out.extend(
                self.encoder
                    .embed_mel_segments(&[&mel[(frames - tail) * N_MELS..]], tail),
            );
        }
        out
    }
}

fn accumulate(sum: &mut Vec<f32>, vectors: &[Vec<f32>]) {
    if sum.len() != EMBEDDING {
        *sum = vec![0.0; EMBEDDING];
    }
    for v in vectors {
        for (s, x) in sum.iter_mut().zip(v) {
            *s += x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_bytes_round_trip_and_reject_garbage() {
        let p = SpeakerProfile {
            speech_seconds: 21.5,
            partial_count: 27,
            partial_sum: (0..EMBEDDING).map(|i| i as f32 * 0.01).collect(),
            short_count: 40,
            short_sum: (0..EMBEDDING).map(|i| 1.0 - i as f32 * 0.001).collect(),
        };
        let bytes = p.to_bytes();
        assert_eq!(SpeakerProfile::from_bytes(&bytes).expect("round trip"), p);
        assert!(matches!(
            SpeakerProfile::from_bytes(b"hello"),
            Err(ProfileError::BadHeader)
        ));
        assert!(matches!(
            SpeakerProfile::from_bytes(&bytes[..100]),
            Err(ProfileError::BadLength { .. })
        ));
        let mut nan = bytes.clone();
        nan[24..28].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(matches!(
            SpeakerProfile::from_bytes(&nan),
            Err(ProfileError::InvalidValues)
        ));
    }
}
