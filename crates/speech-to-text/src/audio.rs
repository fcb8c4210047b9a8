//! Checks every engine applies to its input, and the conversion to what the engines decode.

use speech::audio::{Audio, MAX_SAMPLE_RATE, MIN_SAMPLE_RATE, resample};

use crate::SttError;

/// The rate pocketsphinx's acoustic model, Whisper and most servers work at.
pub(crate) const ENGINE_RATE: u32 = 16_000;

/// Longest audio accepted, in seconds. The recorder cuts segments at 30 s; ten times that bounds
/// the decoder's memory without refusing anything a conversation produces.
pub const MAX_AUDIO_SECONDS: f64 = 300.0;

/// Refuses audio no engine can transcribe meaningfully.
pub(crate) fn validate(audio: &Audio) -> Result<(), SttError> {
    if audio.sample_rate < MIN_SAMPLE_RATE || audio.sample_rate > MAX_SAMPLE_RATE {
        return Err(SttError::InvalidAudio(format!(
            "sample rate {} Hz is outside {MIN_SAMPLE_RATE}..={MAX_SAMPLE_RATE} Hz",
            audio.sample_rate
        )));
    }
    if audio.samples.is_empty() {
        return Err(SttError::InvalidAudio("no samples".into()));
    }
    if audio.duration_seconds() > MAX_AUDIO_SECONDS {
        return Err(SttError::InvalidAudio(format!(
            "{:.1} s is longer than the accepted {MAX_AUDIO_SECONDS} s",
            audio.duration_seconds()
        )));
    }
    if let Some(i) = audio.samples.iter().position(|s| !s.is_finite()) {
        return Err(SttError::InvalidAudio(format!(
            "sample {i} is not a finite number"
        )));
    }
    Ok(())
}

/// Validates, then resamples to [`ENGINE_RATE`] (a no-op at that rate already).
pub(crate) fn to_engine_rate(audio: &Audio) -> Result<Audio, SttError> {
    validate(audio)?;
    if audio.sample_rate == ENGINE_RATE {
        Ok(audio.clone())
    } else {
        Ok(resample(audio, ENGINE_RATE))
    }
}

/// Validates, resamples and quantises to 16-bit PCM (clipping samples outside -1..1).
// Only the pocketsphinx engine decodes PCM itself; the HTTP engine sends a WAV.
#[cfg_attr(not(feature = "pocketsphinx"), allow(dead_code))]
pub(crate) fn to_pcm16(audio: &Audio) -> Result<Vec<i16>, SttError> {
    let audio = to_engine_rate(audio)?;
    Ok(audio
        .samples
        .iter()
        .map(|s| (s.clamp(-1.0, 1.0) * f32::from(i16::MAX)).round() as i16)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_audio() {
        let bad = [
            Audio::new(vec![], 16_000),
            Audio::new(vec![0.0; 10], 0),
            Audio::new(vec![0.0; 10], 1_000_000),
            Audio::new(vec![0.0, f32::NAN, 0.0], 16_000),
            Audio::new(vec![f32::INFINITY], 16_000),
            Audio::new(vec![0.0; 4_000 * 301], 4_000),
        ];
        for a in bad {
            assert!(
                matches!(validate(&a), Err(SttError::InvalidAudio(_))),
                "accepted {} samples at {} Hz",
                a.samples.len(),
                a.sample_rate
            );
        }
    }

    #[test]
    fn quantises_with_clipping() {
        let pcm = to_pcm16(&Audio::new(vec![0.0, 0.5, -1.0, 2.0, -3.0], 16_000)).unwrap();
        assert_eq!(pcm, vec![0, 16384, -32767, 32767, -32767]);
    }

    #[test]
    fn resamples_to_the_engine_rate() {
        let one_second = Audio::new(vec![0.1; 44_100], 44_100);
        let pcm = to_pcm16(&one_second).unwrap();
        assert!(
            (pcm.len() as i64 - 16_000).abs() <= 2,
            "{} samples",
            pcm.len()
        );
    }
}
