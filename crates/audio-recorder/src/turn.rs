//! One turn: segments in, pieces out. Each segment is transcribed (speech-to-text, in a blocking
//! task) and identified (the Registration service's `POST /identify`) concurrently, and all
//! segments of a turn concurrently; the results are put back in speaking order, a speaker is kept
//! when the confidence is above `min_confidence` (default 0.3) and otherwise replaced by the
//! generic one, and consecutive pieces of one speaker are merged.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use dialogue_state::{GENERIC_SPEAKER, Piece, Turn};
use serde::{Deserialize, Serialize};
use service_kit::auth::Principal;
use speech::audio::{Audio, write_wav_16bit};
use speech::segmenter::{Segment, SegmenterConfig, Threshold};
use speech_to_text::{Language, LanguageChoice};

use crate::{AppState, RecorderError};

/// The query parameters of `POST /turn` and `GET /stream`; every one has a default.
#[derive(Debug, Clone, Default, Serialize, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TurnParams {
    /// `"adaptive"` (default) or a fixed RMS threshold on the recorder's 0-1000 scale (the
    /// original used `40`).
    #[serde(default)]
    pub threshold: Option<String>,
    /// Quiet chunks kept before a segment (default 20).
    #[serde(default)]
    pub pre_roll_chunks: Option<usize>,
    /// Silence that ends a segment, in seconds (default 0.5).
    #[serde(default)]
    pub segment_end_silence: Option<f64>,
    /// Longest segment, in seconds (default 30).
    #[serde(default)]
    pub max_segment: Option<f64>,
    /// Silence that ends the turn, in seconds (default 2).
    #[serde(default)]
    pub turn_end_silence: Option<f64>,
    /// Speech-to-text language: `it-IT`, `en-US`, or `auto` (whichever of the two is spoken);
    /// default the service's.
    #[serde(default)]
    pub language: Option<String>,
    /// A speaker is accepted above this confidence (default 0.3).
    #[serde(default)]
    pub min_confidence: Option<f64>,
    /// Sample rate of the PCM frames (`GET /stream` only; required there).
    #[serde(default)]
    pub rate: Option<u32>,
}

/// What the parameters resolve to.
#[derive(Debug, Clone, Copy)]
pub struct TurnSettings {
    /// The segmenter's rules.
    pub segmenter: SegmenterConfig,
    /// Speech-to-text language.
    pub language: LanguageChoice,
    /// Speaker acceptance threshold on the confidence.
    pub min_confidence: f64,
}

fn positive(name: &str, v: Option<f64>, default: f64, max: f64) -> Result<f64, RecorderError> {
    match v {
        None => Ok(default),
        Some(x) if x.is_finite() && x > 0.0 && x <= max => Ok(x),
        Some(x) => Err(RecorderError::InvalidParameter(format!(
            "{name} must be a number of seconds in (0, {max}], got {x}"
        ))),
    }
}

impl TurnParams {
    /// Validates and resolves the parameters.
    pub fn settings(
        &self,
        default_language: LanguageChoice,
    ) -> Result<TurnSettings, RecorderError> {
        let mut seg = SegmenterConfig::default();
        if let Some(t) = self.threshold.as_deref() {
            seg.threshold = if t.eq_ignore_ascii_case("adaptive") {
                Threshold::default()
            } else {
                match t.parse::<f32>() {
                    Ok(x) if x.is_finite() && x > 0.0 && x <= 1000.0 => Threshold::Fixed(x),
                    _ => {
                        return Err(RecorderError::InvalidParameter(format!(
                            "threshold must be \"adaptive\" or an RMS in (0, 1000], got {t:?}"
                        )));
                    }
                }
            };
        }
        if let Some(n) = self.pre_roll_chunks {
            if n > 1000 {
                return Err(RecorderError::InvalidParameter(format!(
                    "pre_roll_chunks must be at most 1000, got {n}"
                )));
            }
            seg.pre_roll_chunks = n;
        }
        seg.segment_end_silence = positive(
            "segment_end_silence",
            self.segment_end_silence,
            seg.segment_end_silence,
            60.0,
        )?;
        seg.max_segment = positive("max_segment", self.max_segment, seg.max_segment, 120.0)?;
        seg.turn_end_silence = positive(
            "turn_end_silence",
            self.turn_end_silence,
            seg.turn_end_silence,
            60.0,
        )?;
        let language = match self.language.as_deref() {
            None => default_language,
            Some(code) => LanguageChoice::parse(code, default_language.fallback())
                .map_err(|e| RecorderError::SttUnavailable(e.into()))?,
        };
        let min_confidence = match self.min_confidence {
            None => 0.3,
            Some(c) if (0.0..=1.0).contains(&c) => c,
            Some(c) => {
                return Err(RecorderError::InvalidParameter(format!(
                    "min_confidence must be in [0, 1], got {c}"
                )));
            }
        };
        Ok(TurnSettings {
            segmenter: seg,
            language,
            min_confidence,
        })
    }
}

/// One piece of the answer (a segment, or consecutive segments of one speaker merged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PieceOut {
    /// The speaker, or the generic id.
    pub profile_id: String,
    /// What was said (normalised: lower case, no punctuation).
    pub sentence: String,
    /// Seconds of speech (first to last loud chunk of each segment, summed when merged).
    pub speaking_time: f64,
    /// Whitespace-separated words of `sentence`.
    pub number_of_words: u64,
    /// Start of the speech, seconds from the start of the audio.
    pub start_s: f64,
    /// End of the speech.
    pub end_s: f64,
    /// Identification confidence (speaking-time weighted mean when merged).
    pub confidence: f64,
    /// The language it was transcribed in (`"it"`, `"en"`; detected under `language=auto`; the
    /// first segment's when merged).
    #[schema(value_type = String, example = "it")]
    pub language: Language,
}

/// The answer for one turn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TurnAnswer {
    /// The turn XML the robot client sends to the Hub; `""` when no speech was recognised.
    pub client_sentence: String,
    /// Merged pieces in speaking order.
    pub pieces: Vec<PieceOut>,
    /// Every segment before merging (including those with an empty transcript, which make no
    /// piece), for inspection.
    pub segments: Vec<PieceOut>,
    /// Problems that did not stop the turn (the Registration service unreachable, ...).
    pub warnings: Vec<String>,
}

/// The outcome of one segment.
#[derive(Debug, Clone)]
pub struct SegmentResult {
    /// The segment's piece (speaker already decided).
    pub piece: PieceOut,
    /// A problem with the identification, if any.
    pub warning: Option<String>,
}

#[derive(Deserialize)]
struct IdentifyAnswer {
    profile_id: String,
    confidence: f64,
}

/// Transcribes and identifies one segment concurrently; the transcription stops between its
/// steps once `stop` is set (the request's client has gone).
pub async fn process_segment(
    state: &AppState,
    caller: &Principal,
    segment: Segment,
    sample_rate: u32,
    settings: TurnSettings,
    stop: Arc<AtomicBool>,
) -> Result<SegmentResult, RecorderError> {
    let audio = Audio::new(segment.samples, sample_rate);
    let stt = state.stt.clone();
    let stt_audio = audio.clone();
    let language = settings.language;
    let transcription =
        tokio::task::spawn_blocking(move || stt.transcribe_until(&stt_audio, language, &stop));
    let identification = identify(state, caller, &audio);
    let (transcript, identified) = tokio::join!(transcription, identification);
    let transcript = transcript.map_err(|e| RecorderError::Task(e.to_string()))??;
    let (profile_id, confidence, warning) = match identified {
        Ok(answer) if answer.confidence > settings.min_confidence => {
            (answer.profile_id, answer.confidence, None)
        }
        Ok(answer) => (GENERIC_SPEAKER.to_owned(), answer.confidence, None),
        Err(problem) => (GENERIC_SPEAKER.to_owned(), 0.0, Some(problem)),
    };
    let speaking_time = round_ms(segment.speech_end - segment.speech_start);
    Ok(SegmentResult {
        piece: PieceOut {
            profile_id,
            number_of_words: transcript.text.split_whitespace().count() as u64,
            sentence: transcript.text,
            speaking_time,
            start_s: round_ms(segment.speech_start),
            end_s: round_ms(segment.speech_end),
            confidence,
            language: transcript.language,
        },
        warning,
    })
}

fn round_ms(s: f64) -> f64 {
    (s * 1000.0).round() / 1000.0
}

/// `POST {registration}/identify` with the caller's token, so the segment is compared only
/// with the caller's site's profiles; an error is a description for the warnings.
async fn identify(
    state: &AppState,
    caller: &Principal,
    audio: &Audio,
) -> Result<IdentifyAnswer, String> {
    let url = format!(
        "{}/identify",
        state.config.registration_url.trim_end_matches('/')
    );
    let wav = write_wav_16bit(audio);
    let request = caller.on_behalf(state.http.post(&url));
    let response = request
        .header("content-type", "audio/wav")
        .timeout(Duration::from_secs(30))
        .body(wav)
        .send()
        .await
        .map_err(|e| format!("registration service {url} unreachable: {e}"))?;
    let status = response.status();
    if !status.is_success() {
        let body = response.text().await.unwrap_or_default();
        return Err(format!("registration service answered {status}: {body}"));
    }
    response
        .json::<IdentifyAnswer>()
        .await
        .map_err(|e| format!("registration service sent a malformed answer: {e}"))
}

/// Puts segment results (in speaking order) together into the turn answer.
pub fn assemble(results: Vec<SegmentResult>) -> TurnAnswer {
    let mut warnings: Vec<String> = Vec::new();
    let mut segments = Vec::with_capacity(results.len());
    for r in results {
        if let Some(w) = r.warning
            && !warnings.contains(&w)
        {
            warnings.push(w);
        }
        segments.push(r.piece);
    }
    // Segments where nothing was recognised make no piece: the client would count words of
    // nothing, and the original cloud recogniser returned no result for them either.
    let spoken: Vec<&PieceOut> = segments.iter().filter(|p| !p.sentence.is_empty()).collect();
    let unmerged = Turn {
        pieces: spoken
            .iter()
            .map(|p| {
                Piece::new(
                    p.profile_id.clone(),
                    p.sentence.clone(),
                    format!("{:.3}", p.speaking_time),
                )
            })
            .collect(),
    };
    // Every time is a plain 3-decimal string, so merging cannot fail; if it ever did, the pieces
    // are sent unmerged rather than losing the turn.
    let merged = unmerged
        .merge_consecutive()
        .unwrap_or_else(|_| unmerged.clone());
    let mut pieces: Vec<PieceOut> = Vec::with_capacity(merged.pieces.len());
    let mut i = 0;
    // Merged pieces are exactly the runs of one speaker among the spoken segments.
    for m in &merged.pieces {
        let mut group = vec![spoken[i]];
        i += 1;
        while i < spoken.len() && spoken[i].profile_id == m.profile_id {
            group.push(spoken[i]);
            i += 1;
        }
        let time: f64 = group.iter().map(|p| p.speaking_time).sum();
        let weighted: f64 = group.iter().map(|p| p.confidence * p.speaking_time).sum();
        pieces.push(PieceOut {
            profile_id: m.profile_id.clone(),
            sentence: m.text.clone(),
            speaking_time: m.seconds().unwrap_or(time),
            number_of_words: m.number_of_words(),
            start_s: group[0].start_s,
            end_s: group[group.len() - 1].end_s,
            confidence: if time > 0.0 {
                weighted / time
            } else {
                group.iter().map(|p| p.confidence).fold(0.0, f64::max)
            },
            language: group[0].language,
        });
    }
    TurnAnswer {
        client_sentence: if merged.pieces.is_empty() {
            String::new()
        } else {
            merged.to_xml()
        },
        pieces,
        segments,
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(id: &str, text: &str, start: f64, end: f64, confidence: f64) -> SegmentResult {
        SegmentResult {
            piece: PieceOut {
                profile_id: id.into(),
                sentence: text.into(),
                speaking_time: round_ms(end - start),
                number_of_words: text.split_whitespace().count() as u64,
                start_s: start,
                end_s: end,
                confidence,
                language: Language::En,
            },
            warning: None,
        }
    }

    #[test]
    fn consecutive_pieces_of_one_speaker_merge() {
        let a = "52e6b438-f2a7-4269-8651-0c5ca6a3a450";
        let answer = assemble(vec![
            seg(a, "i like", 0.5, 1.5, 0.5),
            seg(a, "football", 2.0, 3.0, 0.7),
            seg(GENERIC_SPEAKER, "", 3.5, 3.9, 0.0),
            seg(GENERIC_SPEAKER, "me too", 5.0, 6.25, 0.1),
        ]);
        assert_eq!(answer.segments.len(), 4);
        assert_eq!(answer.pieces.len(), 2);
        assert_eq!(answer.pieces[0].sentence, "i like football");
        assert_eq!(answer.pieces[0].speaking_time, 2.0);
        assert_eq!(answer.pieces[0].number_of_words, 3);
        assert_eq!(
            (answer.pieces[0].start_s, answer.pieces[0].end_s),
            (0.5, 3.0)
        );
        assert!((answer.pieces[0].confidence - 0.6).abs() < 1e-9);
        assert_eq!(answer.pieces[1].profile_id, GENERIC_SPEAKER);
        let turn = Turn::from_xml(&answer.client_sentence).unwrap();
        assert_eq!(turn.pieces.len(), 2);
        assert_eq!(turn.pieces[0].speaking_time, "2.000");
        assert_eq!(turn.pieces[1].text, "me too");
    }

    #[test]
    fn no_speech_gives_an_empty_sentence() {
        let answer = assemble(vec![seg(GENERIC_SPEAKER, "", 0.0, 1.0, 0.0)]);
        assert_eq!(answer.client_sentence, "");
        assert!(answer.pieces.is_empty());
        assert_eq!(answer.segments.len(), 1);
    }

    #[test]
    fn parameters_are_validated() {
        let en = LanguageChoice::Given(Language::En);
        let ok = TurnParams {
            threshold: Some("40".into()),
            turn_end_silence: Some(1.0),
            ..TurnParams::default()
        }
        .settings(en)
        .unwrap();
        assert_eq!(ok.segmenter.threshold, Threshold::Fixed(40.0));
        assert_eq!(ok.segmenter.turn_end_silence, 1.0);
        assert_eq!(ok.language, en);
        let auto = TurnParams {
            language: Some("auto".into()),
            ..TurnParams::default()
        }
        .settings(en)
        .unwrap();
        assert_eq!(
            auto.language,
            LanguageChoice::Detect {
                fallback: Language::En
            }
        );
        for bad in [
            TurnParams {
                threshold: Some("loud".into()),
                ..TurnParams::default()
            },
            TurnParams {
                segment_end_silence: Some(-1.0),
                ..TurnParams::default()
            },
            TurnParams {
                max_segment: Some(f64::NAN),
                ..TurnParams::default()
            },
            TurnParams {
                min_confidence: Some(2.0),
                ..TurnParams::default()
            },
            TurnParams {
                language: Some("xx-YY".into()),
                ..TurnParams::default()
            },
        ] {
            assert!(bad.settings(en).is_err(), "{bad:?}");
        }
    }
}
