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
//! **Noise.** Enrollment and queries are denoised first (RNNoise,
//! [`crate::encoder::preprocess::denoise`]). Without it, white or pink noise moved every voice's
//! embedding towards the others (unenrolled speakers' best score rose
//! from 0.61 clean to 0.67-0.70 at 20 dB while their own stayed near 0.75-0.82). On the
//! `speaker_id` benchmark (24 utterances per speaker and condition, all four enrolled) the open-set
//! equal error rate went from 2.9 / 11.5 / 20.1 % (clean and 30 dB / 20 dB and the room / 10 dB)
//! to 1.3 / 4.4 / 16.0 % with denoising and the per-condition scoring below. It costs closed-set
//! accuracy in babble and white noise at 10 dB (top-1 84 and 92 % instead of 98 and 100 %; why
//! was not measured).
//!
//! **Enrollment** (multi-condition): the kept speech is cut into whole 2.5 s chunks, the length of
//! a typical query, each embedded as one sequence; the same is done for four copies of it with
//! white and pink noise at 15 dB, a reverberant room, and babble at 15 dB
//! ([`ENROLLMENT_AUGMENTATIONS`]), each denoised as a query would be. Enrollment has no other
//! voices, so its babble is the speaker's own speech from 3-5 random offsets: a voice model that
//! has heard talk over talk. It lowered the 10 dB equal error rate from 16.3 / 16.3 / 15.3 % to
//! 13.5 / 12.5 / 11.5 % (benchmark seeds 2026 / 1 / 2), and at 20 dB and the room from 4.4 / 4.7 /
//! 3.6 to 4.2 / 4.4 / 3.4 %, with 1-2 s segments 0.5-1.1 points worse. The profile keeps one model (mean embedding) per condition, and a
//! query's score is its best cosine over them: one mean over all conditions blurred the clean
//! voice with the reverberant one (EER 2.1 / 6.8 / 14.6 % with the mean, 1.3 / 4.4 / 16.0 % with
//! the best). Uploads with less than 1 s of speech or an estimated SNR under 12 dB are refused
//! ([`SpeakerIdentifier::enroll_checked`]).
//!
//! **Open-set rule**: a quality measure function (QMF) threshold, i.e. score calibration that
//! depends on a measured quality of the trial (Mandasari, Saeidi, McLaren, van Leeuwen, "Quality
//! Measure Functions for Calibration of Speaker Recognition Systems in Various Duration
//! Conditions", IEEE TASLP 2013, used there with duration; SNR, estimated before denoising, is the
//! other common quality measure). The threshold is piecewise linear in the segment's estimated SNR
//! through anchors at 10, 20 and 30 dB, each the equal-error threshold of speakers held out of the
//! evaluation (`benches/speaker_id.rs`, leave two speakers out, six rotations, the calibration
//! speakers' utterances scored against every enrolled profile as in use; the defaults are their
//! mean). With denoising the anchors are nearly equal (0.801 / 0.802 / 0.795): the scores no
//! longer drift with the noise. Segments of 1-2 s of speech are judged 0.056 lower (`brief_offset`).
//! Why not cohort score normalisation (T-norm / AS-norm): the only human voices here are the four
//! FSDD speakers, which any check also enrolls, so a shipped cohort would contain the targets; a
//! cohort of 80 espeak-ng voices was tried (before denoising) and barely moved the equal error rate
//! (24.8 % to 22.0 % pooled over conditions), and the other enrolled profiles are too few (one to
//! three) for the cohort statistics.
//!
//! **Short clips** (a single word, ~0.4 s): resemblyzer zero-pads such a clip to 1.6 s, which
//! drowns it; it is embedded as it is and compared with the profile's mean of 0.5 s windows, and
//! judged by `short_threshold`.
//!
//! Segments of 1 to 3.2 s are embedded whole (one LSTM pass, no padding); longer ones in
//! non-overlapping 2.5 s partials.

use crate::audio::Audio;
use crate::encoder::preprocess::{
    MAX_REPORTED_SNR_DB, PreprocessReport, TARGET_DBFS, VadConfig, denoise, normalize_volume,
    preprocess_wav_with,
};
use crate::encoder::{
    EMBEDDING, HOP, N_MELS, PartialConfig, SAMPLE_RATE, VoiceEncoder, cosine, mean_embedding,
};
use crate::perturb::{NoiseKind, Perturbation};

/// The copies of the enrollment speech that multi-condition enrollment also embeds: white and pink
/// noise at 15 dB SNR, a reverberant room (RT60 0.4 s) with pink noise at 25 dB, and babble at 15 dB
/// made of the enrollment speech itself (see the module docs). New conditions go at the end: a
/// profile's sums are kept in this order.
pub const ENROLLMENT_AUGMENTATIONS: [Perturbation; 4] = [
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
    Perturbation {
        gain_db: 0.0,
        noise: Some((NoiseKind::Babble, 15.0)),
        rt60: None,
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
    /// Segments with less speech than this (but not short clips) are brief: their own speaker's score
    /// runs lower, so `brief_offset` is added to their threshold (default 2 s; the duration quality
    /// measure of Mandasari et al.).
    pub brief_seconds: f64,
    /// Added to the threshold of brief segments (default [`IdentifierConfig::DEFAULT_BRIEF_OFFSET`]).
    pub brief_offset: f32,
    /// Enrollment audio whose estimated SNR is below this is refused as too noisy (default 12 dB).
    pub min_enroll_snr_db: f64,
    /// An enrollment upload with less speech than this is refused (default 1 s).
    pub min_enroll_upload_seconds: f64,
    /// Enrollment speech is embedded in whole chunks of this length, as queries are (default 2.5 s).
    pub enroll_chunk_seconds: f64,
    /// Also embed noisy and reverberant copies of the enrollment speech (multi-condition enrollment,
    /// default true), so that a profile holds the voice as a room will deliver it.
    pub augment_enrollment: bool,
    /// Suppress background noise before embedding, in enrollment (the speech and its augmented
    /// copies) and in queries alike (default true; see the module docs).
    pub denoise: bool,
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
    /// This configuration with the threshold for clean queries (≥ `snr_high_db`) set to
    /// `threshold`, and the 20 dB and 10 dB anchors moved by the same amount, so that an operator's
    /// stricter or looser choice keeps the calibrated dependence on noise.
    pub fn with_threshold(self, threshold: f32) -> Self {
        let shift = threshold - self.threshold;
        Self {
            threshold,
            mid_snr_threshold: self.mid_snr_threshold + shift,
            low_snr_threshold: self.low_snr_threshold + shift,
            ..self
        }
    }

    /// The acceptance threshold for `query`: by its estimated SNR and length.
    pub fn threshold_for(&self, query: &Query) -> f32 {
        if query.short {
            self.short_threshold
        } else if query.speech_seconds < self.brief_seconds {
            self.threshold_at(query.snr_db) + self.brief_offset
        } else {
            self.threshold_at(query.snr_db)
        }
    }

    /// Offset for brief segments (1-2 s of speech): the `speaker_id` benchmark's equal-error
    /// threshold of its 1-2 s utterances (clean and pink 20 dB) less the mean of its 30 dB and 20 dB
    /// thresholds, averaged over the six rotations.
    pub const DEFAULT_BRIEF_OFFSET: f32 = -0.056;
    /// High-SNR threshold: the mean over the `speaker_id` benchmark's six leave-two-speakers-out
    /// calibrations of the equal-error threshold on queries of 30 dB SNR and cleaner.
    pub const DEFAULT_THRESHOLD: f32 = 0.801;
    /// Mid-SNR threshold: the same on queries of 20 dB SNR (and the reverberant room).
    pub const DEFAULT_MID_SNR_THRESHOLD: f32 = 0.802;
    /// Low-SNR threshold: the same on queries of 10 dB SNR.
    pub const DEFAULT_LOW_SNR_THRESHOLD: f32 = 0.795;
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
            brief_seconds: 2.0,
            brief_offset: Self::DEFAULT_BRIEF_OFFSET,
            min_enroll_snr_db: 12.0,
            min_enroll_upload_seconds: 1.0,
            enroll_chunk_seconds: 2.5,
            augment_enrollment: true,
            denoise: true,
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
    /// Number of enrollment chunk embeddings summed in `partial_sum` (2.5 s chunks of the speech as
    /// recorded; in version 1 profiles also of its augmented copies).
    pub partial_count: u32,
    /// Sum of the chunk embeddings of the speech as recorded.
    pub partial_sum: Vec<f32>,
    /// Number of short windows summed in `short_sum`.
    pub short_count: u32,
    /// Sum of the short-window embeddings.
    pub short_sum: Vec<f32>,
    /// Sums of the chunk embeddings of each augmented copy ([`ENROLLMENT_AUGMENTATIONS`], in its
    /// order; the same chunks as `partial_sum`, when enrollment augments): one model of the voice
    /// per room condition.
    #[serde(default)]
    pub augmented_sums: Vec<Vec<f32>>,
    /// A version 1 profile: made without the denoiser, its augmented copies summed into
    /// `partial_sum`. It is still scored (one model, so it scores lower than a new profile would);
    /// the next enrollment upload replaces it rather than mixing the two kinds of sums.
    #[serde(default)]
    pub legacy: bool,
}

const PROFILE_MAGIC_V1: &[u8; 8] = b"CAIRSPK1";
const PROFILE_MAGIC: &[u8; 8] = b"CAIRSPK2";
/// Most condition sums a profile file may hold (bounds what `from_bytes` reads).
const MAX_AUGMENTED_SUMS: usize = 16;

impl SpeakerProfile {
    /// Unit-norm embedding of the speech as recorded, for segments of normal length (zero before
    /// any enrollment).
    pub fn embedding(&self) -> Vec<f32> {
        normalised(&self.partial_sum)
    }

    /// Unit-norm embeddings of every condition the profile holds: the speech as recorded, then each
    /// augmented copy.
    pub fn condition_embeddings(&self) -> Vec<Vec<f32>> {
        std::iter::once(&self.partial_sum)
            .chain(self.augmented_sums.iter().filter(|s| !s.is_empty()))
            .map(|s| normalised(s))
            .collect()
    }

    /// Adds what `other` holds (profiles hold unnormalised sums, so this is exact). A new profile
    /// added to a [`SpeakerProfile::legacy`] one replaces it.
    pub fn add(&mut self, other: &SpeakerProfile) {
        if self.legacy && !other.legacy && !other.is_empty() {
            *self = other.clone();
            return;
        }
        accumulate(
            &mut self.partial_sum,
            std::slice::from_ref(&other.partial_sum),
        );
        accumulate(&mut self.short_sum, std::slice::from_ref(&other.short_sum));
        if self.augmented_sums.len() < other.augmented_sums.len() {
            self.augmented_sums
                .resize(other.augmented_sums.len(), Vec::new());
        }
        for (sum, more) in self.augmented_sums.iter_mut().zip(&other.augmented_sums) {
            accumulate(sum, std::slice::from_ref(more));
        }
        self.partial_count += other.partial_count;
        self.short_count += other.short_count;
        self.speech_seconds += other.speech_seconds;
    }

    /// Unit-norm embedding for short clips.
    pub fn short_embedding(&self) -> Vec<f32> {
        normalised(&self.short_sum)
    }

    /// True when nothing has been enrolled.
    pub fn is_empty(&self) -> bool {
        self.partial_count == 0
    }

    /// Serialises (version 2): magic `CAIRSPK2`, then little-endian f64 seconds, u32 partial count,
    /// u32 short count, u32 number of augmented sums, and the sums of [`EMBEDDING`] f32 each:
    /// partial, short, then the augmented ones.
    pub fn to_bytes(&self) -> Vec<u8> {
        let augmented = if self.legacy {
            &[][..]
        } else {
            &self.augmented_sums[..self.augmented_sums.len().min(MAX_AUGMENTED_SUMS)]
        };
        let mut out = Vec::with_capacity(8 + 20 + (2 + augmented.len()) * 4 * EMBEDDING);
        // A legacy profile stays version 1, so that it is still known as one when read back.
        out.extend_from_slice(if self.legacy {
            PROFILE_MAGIC_V1
        } else {
            PROFILE_MAGIC
        });
        out.extend_from_slice(&self.speech_seconds.to_le_bytes());
        out.extend_from_slice(&self.partial_count.to_le_bytes());
        out.extend_from_slice(&self.short_count.to_le_bytes());
        if !self.legacy {
            out.extend_from_slice(&(augmented.len() as u32).to_le_bytes());
        }
        for sum in [&self.partial_sum, &self.short_sum]
            .into_iter()
            .chain(augmented)
        {
            for i in 0..EMBEDDING {
                out.extend_from_slice(&sum.get(i).copied().unwrap_or(0.0).to_le_bytes());
            }
        }
        out
    }

    /// Reads what [`SpeakerProfile::to_bytes`] wrote, and version 1 profiles (`CAIRSPK1`: no
    /// augmented sums, which were added into the partial sum).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ProfileError> {
        let f64_at = |at: usize| f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or([0; 8]));
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap_or([0; 4]));
        let floats = |at: usize| -> Vec<f32> {
            bytes[at..at + 4 * EMBEDDING]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let magic = bytes.get(..8).ok_or(ProfileError::BadHeader)?;
        let (header, augmented) = if magic == PROFILE_MAGIC_V1 {
            (24, 0)
        } else if magic == PROFILE_MAGIC && bytes.len() >= 28 {
            let n = u32_at(24) as usize;
            if n > MAX_AUGMENTED_SUMS {
                return Err(ProfileError::InvalidValues);
            }
            (28, n)
        } else {
            return Err(ProfileError::BadHeader);
        };
        let expected = header + (2 + augmented) * 4 * EMBEDDING;
        if bytes.len() != expected {
            return Err(ProfileError::BadLength {
                found: bytes.len(),
                expected,
            });
        }
        let sum_at = |k: usize| floats(header + k * 4 * EMBEDDING);
        let profile = Self {
            speech_seconds: f64_at(8),
            partial_count: u32_at(16),
            short_count: u32_at(20),
            partial_sum: sum_at(0),
            short_sum: sum_at(1),
            augmented_sums: (0..augmented).map(|k| sum_at(2 + k)).collect(),
            legacy: header == 24,
        };
        let finite = profile
            .partial_sum
            .iter()
            .chain(&profile.short_sum)
            .chain(profile.augmented_sums.iter().flatten())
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
        let (wav, _) = self.preprocess(audio);
        self.enroll_preprocessed(profile, &wav)
    }

    /// The preprocessing of enrollment and queries: [`preprocess_wav_with`] with the default VAD
    /// and this configuration's `denoise`.
    pub fn preprocess(&self, audio: &Audio) -> (Vec<f32>, PreprocessReport) {
        preprocess_wav_with(audio, &VadConfig::default(), self.config.denoise)
    }

    /// Checks an enrollment upload and, when it is usable, adds it to `profile`. Too little speech
    /// or too much noise leaves the profile untouched and says so: a weak profile is never made
    /// silently.
    pub fn enroll_checked(
        &self,
        profile: &mut SpeakerProfile,
        audio: &Audio,
    ) -> Result<(EnrollmentStatus, PreprocessReport), EnrollmentRefused> {
        let (wav, report) = self.preprocess(audio);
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

    /// [`SpeakerIdentifier::enroll`] for audio already through [`SpeakerIdentifier::preprocess`].
    pub fn enroll_preprocessed(
        &self,
        profile: &mut SpeakerProfile,
        wav: &[f32],
    ) -> EnrollmentStatus {
        let seconds = wav.len() as f64 / 16_000.0;
        if !wav.is_empty() {
            if profile.legacy {
                // See `SpeakerProfile::legacy`: start again rather than mix the two kinds of sums.
                *profile = SpeakerProfile::default();
            }
            let mut versions = self.chunk_embeddings(wav).into_iter();
            let recorded = versions.next().unwrap_or_default();
            accumulate(&mut profile.partial_sum, &recorded);
            profile.partial_count += recorded.len() as u32;
            for (k, copy) in versions.enumerate() {
                if profile.augmented_sums.len() <= k {
                    profile.augmented_sums.push(Vec::new());
                }
                accumulate(&mut profile.augmented_sums[k], &copy);
            }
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
        let (wav, report) = self.preprocess(audio);
        self.query_preprocessed_with_snr(&wav, report.snr_db)
    }

    /// [`SpeakerIdentifier::query`] for audio already through [`SpeakerIdentifier::preprocess`],
    /// taken as clean.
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

    /// Cosine similarity of a query with a profile, on the profile side that matches its length:
    /// for segments of normal length, the best over the profile's conditions (the speech as
    /// recorded and each augmented copy).
    pub fn score(&self, query: &Query, profile: &SpeakerProfile) -> f32 {
        if query.short && profile.short_count > 0 {
            cosine(&query.embedding, &profile.short_embedding())
        } else {
            profile
                .condition_embeddings()
                .iter()
                .map(|e| cosine(&query.embedding, e))
                .fold(f32::NEG_INFINITY, f32::max)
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
        let threshold = self.config.threshold_for(query);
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

    /// The enrollment embeddings of a preprocessed waveform, one list per version: whole
    /// `enroll_chunk_seconds` chunks (the last kept when at least half a chunk; a shorter recording
    /// is one chunk), of the speech as recorded and, with `augment_enrollment`, of each
    /// [`ENROLLMENT_AUGMENTATIONS`] copy of it (denoised as a query would be, with `denoise`).
    pub fn chunk_embeddings(&self, wav: &[f32]) -> Vec<Vec<Vec<f32>>> {
        let mut versions = vec![wav.to_vec()];
        if self.config.augment_enrollment {
            for (i, p) in ENROLLMENT_AUGMENTATIONS.iter().enumerate() {
                // The babble sources: the speech itself, the only voice enrollment has.
                let mut copy = p.apply(wav, SAMPLE_RATE, &[wav], 0xE11 + i as u64);
                if self.config.denoise {
                    copy = denoise(&copy);
                }
                versions.push(normalize_volume(copy, TARGET_DBFS));
            }
        }
        let n = ((self.config.enroll_chunk_seconds * f64::from(SAMPLE_RATE)) as usize).max(HOP);
        let mut all = Vec::new();
        for v in &versions {
            let mut out = Vec::new();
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
            all.push(out);
        }
        all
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

/// Adds `vectors` into `sum`; an empty vector adds nothing, and a sum of another length (empty,
/// or from another format) starts again from zero.
fn accumulate(sum: &mut Vec<f32>, vectors: &[Vec<f32>]) {
    for v in vectors.iter().filter(|v| !v.is_empty()) {
        if sum.len() != v.len() {
            *sum = vec![0.0; v.len()];
        }
        for (s, x) in sum.iter_mut().zip(v) {
            *s += x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_follow_snr_and_length() {
        let config = IdentifierConfig::default();
        let query = |speech_seconds: f64, snr_db: f64, short: bool| Query {
            speech_seconds,
            short,
            snr_db,
            embedding: Vec::new(),
        };
        assert_eq!(
            config.threshold_for(&query(2.5, 40.0, false)),
            config.threshold
        );
        assert_eq!(
            config.threshold_for(&query(2.5, 5.0, false)),
            config.low_snr_threshold
        );
        let between = config.threshold_for(&query(2.5, 15.0, false));
        let (lo, hi) = (
            config.low_snr_threshold.min(config.mid_snr_threshold),
            config.low_snr_threshold.max(config.mid_snr_threshold),
        );
        assert!((lo..=hi).contains(&between), "{between}");
        assert_eq!(
            config.threshold_for(&query(1.5, 40.0, false)),
            config.threshold + config.brief_offset
        );
        assert_eq!(
            config.threshold_for(&query(0.5, 40.0, true)),
            config.short_threshold
        );
        let stricter = config.with_threshold(0.9);
        assert_eq!(stricter.threshold, 0.9);
        let shift = 0.9 - config.threshold;
        assert!((stricter.mid_snr_threshold - (config.mid_snr_threshold + shift)).abs() < 1e-6);
        assert!((stricter.low_snr_threshold - (config.low_snr_threshold + shift)).abs() < 1e-6);
    }

    #[test]
    fn a_profile_enrolled_with_fewer_conditions_gains_the_new_ones_in_place() {
        // A profile stored before the babble condition (three augmented sums) and a new upload
        // (all of ENROLLMENT_AUGMENTATIONS): the old sums add up position by position, the new
        // condition starts from the upload alone.
        let sums = |n: usize, v: f32| (0..n).map(|k| vec![v + k as f32; EMBEDDING]).collect();
        let mut stored = SpeakerProfile {
            partial_count: 8,
            partial_sum: vec![1.0; EMBEDDING],
            augmented_sums: sums(ENROLLMENT_AUGMENTATIONS.len() - 1, 1.0),
            ..SpeakerProfile::default()
        };
        let upload = SpeakerProfile {
            partial_count: 4,
            partial_sum: vec![2.0; EMBEDDING],
            augmented_sums: sums(ENROLLMENT_AUGMENTATIONS.len(), 10.0),
            ..SpeakerProfile::default()
        };
        stored.add(&upload);
        assert_eq!(stored.augmented_sums.len(), ENROLLMENT_AUGMENTATIONS.len());
        for (k, sum) in stored.augmented_sums.iter().enumerate() {
            let want = if k + 1 < ENROLLMENT_AUGMENTATIONS.len() {
                11.0 + 2.0 * k as f32
            } else {
                10.0 + k as f32
            };
            assert_eq!(sum, &vec![want; EMBEDDING], "condition {k}");
        }
        assert_eq!(
            stored.condition_embeddings().len(),
            1 + ENROLLMENT_AUGMENTATIONS.len()
        );
    }

    #[test]
    fn profile_bytes_round_trip_and_reject_garbage() {
        let p = SpeakerProfile {
            speech_seconds: 21.5,
            partial_count: 27,
            partial_sum: (0..EMBEDDING).map(|i| i as f32 * 0.01).collect(),
            short_count: 40,
            short_sum: (0..EMBEDDING).map(|i| 1.0 - i as f32 * 0.001).collect(),
            augmented_sums: vec![vec![0.25; EMBEDDING], vec![0.5; EMBEDDING]],
            legacy: false,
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
        // A version 1 profile (no augmented sums) still reads.
        let mut v1 = b"CAIRSPK1".to_vec();
        v1.extend_from_slice(&bytes[8..24]);
        v1.extend_from_slice(&bytes[28..28 + 8 * EMBEDDING]);
        let old = SpeakerProfile::from_bytes(&v1).expect("version 1");
        assert_eq!(old.partial_sum, p.partial_sum);
        assert_eq!(old.short_sum, p.short_sum);
        assert!(old.augmented_sums.is_empty());
        assert!(old.legacy && !p.legacy);
        assert_eq!(old.condition_embeddings().len(), 1);
        // It is written back as version 1, and a new enrollment replaces it.
        assert_eq!(old.to_bytes(), v1);
        let mut merged = old.clone();
        merged.add(&p);
        assert_eq!(merged, p);
        assert_eq!(p.condition_embeddings().len(), 3);
        let mut too_many = bytes.clone();
        too_many[24..28].copy_from_slice(&1000u32.to_le_bytes());
        assert!(SpeakerProfile::from_bytes(&too_many).is_err());
        let mut nan = bytes.clone();
        nan[28..32].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(matches!(
            SpeakerProfile::from_bytes(&nan),
            Err(ProfileError::InvalidValues)
        ));
    }
}
