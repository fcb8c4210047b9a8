//! Mono audio in memory: WAV decoding (hound), a windowed-sinc resampler and a 16-bit WAV writer.
//!
//! Every decoded signal is mono `f32` on the -1..1 scale (integer samples divided by 2^(bits-1),
//! channels averaged), whatever the source format, so the segmenter and the encoder see one shape.

use std::io::Read;

/// Lowest sample rate accepted from a WAV file, in Hz. Below this nothing intelligible survives and
/// such headers are almost always corrupt.
pub const MIN_SAMPLE_RATE: u32 = 4_000;
/// Highest sample rate accepted from a WAV file, in Hz.
pub const MAX_SAMPLE_RATE: u32 = 192_000;
/// Longest audio [`load_wav`] accepts, in seconds: ten minutes is far beyond a conversation turn or an
/// enrollment and bounds the memory an untrusted upload can claim.
pub const MAX_DURATION_SECONDS: f64 = 600.0;

/// A mono signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Audio {
    /// Samples on the -1..1 scale.
    pub samples: Vec<f32>,
    /// Samples per second.
    pub sample_rate: u32,
}

impl Audio {
    /// Wraps samples already on the -1..1 scale.
    pub fn new(samples: Vec<f32>, sample_rate: u32) -> Self {
        Self {
            samples,
            sample_rate,
        }
    }

    /// Duration in seconds (0 for a zero rate).
    pub fn duration_seconds(&self) -> f64 {
        if self.sample_rate == 0 {
            0.0
        } else {
            self.samples.len() as f64 / f64::from(self.sample_rate)
        }
    }
}

/// Why a WAV file could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum AudioError {
    /// The bytes do not start with a RIFF/WAVE header, or its chunks are malformed.
    #[error("not a WAV file: {0}")]
    NotWav(String),
    /// A valid WAV whose encoding we do not decode (e.g. 64-bit float, A-law, ADPCM).
    #[error("unsupported WAV encoding: {0}")]
    Unsupported(String),
    /// The format chunk says the file has no channels.
    #[error("the WAV file declares zero channels")]
    ZeroChannels,
    /// The format chunk says the sample rate is 0 Hz.
    #[error("the WAV file declares a sample rate of 0 Hz")]
    ZeroSampleRate,
    /// A sample rate outside [`MIN_SAMPLE_RATE`]..=[`MAX_SAMPLE_RATE`].
    #[error("sample rate {rate} Hz is outside the accepted range {min}..={max} Hz")]
    SampleRateOutOfRange {
        /// The declared rate.
        rate: u32,
        /// Lowest accepted rate.
        min: u32,
        /// Highest accepted rate.
        max: u32,
    },
    /// The data chunk holds no sample.
    #[error("the WAV file holds no samples")]
    Empty,
    /// The data chunk is shorter than its header declares.
    #[error(
        "truncated WAV data: the header declares {declared} bytes of samples but {available} are present"
    )]
    Truncated {
        /// Bytes of sample data the header declares.
        declared: u64,
        /// Bytes of sample data present.
        available: u64,
    },
    /// Longer than [`MAX_DURATION_SECONDS`].
    #[error("audio of {seconds:.1} s is longer than the accepted {max:.0} s")]
    TooLong {
        /// Declared duration.
        seconds: f64,
        /// Accepted maximum.
        max: f64,
    },
    /// The decoder failed on the samples themselves.
    #[error("cannot decode WAV samples: {0}")]
    Decode(String),
}

impl AudioError {
    /// A short, stable, machine-readable name of the problem (`"not_wav"`, ...): what every
    /// service that takes audio answers as its JSON `error`.
    pub fn code(&self) -> &'static str {
        match self {
            Self::NotWav(_) => "not_wav",
            Self::Unsupported(_) => "unsupported_wav",
            Self::ZeroChannels => "zero_channels",
            Self::ZeroSampleRate => "zero_sample_rate",
            Self::SampleRateOutOfRange { .. } => "sample_rate_out_of_range",
            Self::Empty => "empty_audio",
            Self::Truncated { .. } => "truncated_wav",
            Self::TooLong { .. } => "audio_too_long",
            Self::Decode(_) => "bad_wav_samples",
        }
    }
}

/// What the RIFF walk found in the `fmt ` and `data` chunks.
struct Header {
    format_tag: u16,
    channels: u16,
    sample_rate: u32,
    bits_per_sample: u16,
    data_declared: u64,
    data_available: u64,
    /// Where the `fmt ` chunk (with its 8-byte header) lies, and where the samples start.
    fmt_chunk: (usize, usize),
    data_start: usize,
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Walks the RIFF chunks ourselves before hound decodes, so that each malformed header gets its own
/// error variant instead of one opaque decoder message.
fn scan_header(bytes: &[u8]) -> Result<Header, AudioError> {
    if bytes.len() < 12 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err(AudioError::NotWav("missing RIFF/WAVE header".into()));
    }
    let mut at = 12usize;
    let mut fmt: Option<(u16, u16, u32, u16)> = None;
    let mut fmt_chunk = (0, 0);
    while at + 8 <= bytes.len() {
        let id = &bytes[at..at + 4];
        let size = u32_at(bytes, at + 4).unwrap_or(0) as u64;
        let body = at + 8;
        if id == b"fmt " {
            if size < 16 || body + 16 > bytes.len() {
                return Err(AudioError::NotWav("format chunk too short".into()));
            }
            let format_tag = u16_at(bytes, body).unwrap_or(0);
            let channels = u16_at(bytes, body + 2).unwrap_or(0);
            let rate = u32_at(bytes, body + 4).unwrap_or(0);
            let bits = u16_at(bytes, body + 14).unwrap_or(0);
            fmt = Some((format_tag, channels, rate, bits));
            fmt_chunk = (at, (body as u64 + size).min(bytes.len() as u64) as usize);
        } else if id == b"data" {
            let Some((format_tag, channels, sample_rate, bits_per_sample)) = fmt else {
                return Err(AudioError::NotWav(
                    "data chunk before the format chunk".into(),
                ));
            };
            let available = (bytes.len() - body) as u64;
            return Ok(Header {
                format_tag,
                channels,
                sample_rate,
                bits_per_sample,
                data_declared: size,
                data_available: available,
                fmt_chunk,
                data_start: body,
            });
        }
        // Chunks are padded to an even size.
        let next = body as u64 + size + (size & 1);
        if next > bytes.len() as u64 {
            break;
        }
        at = next as usize;
    }
    if fmt.is_none() {
        Err(AudioError::NotWav("no format chunk".into()))
    } else {
        Err(AudioError::NotWav("no data chunk".into()))
    }
}

/// hound's integer samples of `bits` bits, on the unit scale.
fn int_samples<R: std::io::Read>(
    reader: hound::WavReader<R>,
    bits: u16,
) -> Result<Vec<f32>, AudioError> {
    let scale = 1.0 / (1u64 << (bits - 1)) as f64;
    reader
        .into_samples::<i32>()
        .map(|s| s.map(|v| (f64::from(v) * scale) as f32))
        .collect::<Result<_, _>>()
        .map_err(|e| AudioError::Decode(e.to_string()))
}

/// The samples of 32-bit containers holding `valid_bits` left-justified (the padding bits, at the
/// bottom, all zero), on the unit scale; `None` when some padding bit is set, i.e. the file holds
/// its samples in the low bits as hound itself writes them.
fn left_justified_samples(data: &[u8], valid_bits: u16) -> Option<Vec<f32>> {
    let padding_mask = (1u32 << (32 - u32::from(valid_bits).min(31))) - 1;
    let words = data
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
    if words.clone().any(|w| w & padding_mask != 0) {
        return None;
    }
    Some(
        words
            .map(|w| (f64::from(w as i32) / 2_147_483_648.0) as f32)
            .collect(),
    )
}

/// Decodes a WAV file (8/16/24/32-bit integer or 32-bit float PCM, any channel count, downmixed to
/// mono by averaging) into [`Audio`] on the -1..1 scale.
pub fn load_wav(bytes: &[u8]) -> Result<Audio, AudioError> {
    let header = scan_header(bytes)?;
    if header.channels == 0 {
        return Err(AudioError::ZeroChannels);
    }
    if header.sample_rate == 0 {
        return Err(AudioError::ZeroSampleRate);
    }
    if !(MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&header.sample_rate) {
        return Err(AudioError::SampleRateOutOfRange {
            rate: header.sample_rate,
            min: MIN_SAMPLE_RATE,
            max: MAX_SAMPLE_RATE,
        });
    }
    if header.data_declared > header.data_available {
        return Err(AudioError::Truncated {
            declared: header.data_declared,
            available: header.data_available,
        });
    }
    // PCM, IEEE float and WAVE_FORMAT_EXTENSIBLE (whose sub-format hound checks); float only as f32.
    let supported = match header.format_tag {
        1 => matches!(header.bits_per_sample, 8 | 16 | 24 | 32),
        3 => header.bits_per_sample == 32,
        0xFFFE => true,
        _ => false,
    };
    if !supported {
        return Err(AudioError::Unsupported(format!(
            "format tag {:#06x} with {} bits per sample",
            header.format_tag, header.bits_per_sample
        )));
    }
    let bytes_per_frame =
        u64::from(header.channels) * u64::from(header.bits_per_sample.div_ceil(8));
    if bytes_per_frame == 0 {
        return Err(AudioError::Unsupported(format!(
            "{} bits per sample",
            header.bits_per_sample
        )));
    }
    let frames = header.data_declared / bytes_per_frame;
    if frames == 0 {
        return Err(AudioError::Empty);
    }
    let seconds = frames as f64 / f64::from(header.sample_rate);
    if seconds > MAX_DURATION_SECONDS {
        return Err(AudioError::TooLong {
            seconds,
            max: MAX_DURATION_SECONDS,
        });
    }

    // hound reads the `fmt ` and `data` chunks the walk found and nothing else: it does not
    // skip the pad byte of an odd-sized chunk, so other chunks could throw it off.
    let fmt = &bytes[header.fmt_chunk.0..header.fmt_chunk.1];
    let data = &bytes[header.data_start..header.data_start + header.data_declared as usize];
    let riff_len = u32::try_from(4 + fmt.len() + 8 + data.len()).unwrap_or(u32::MAX);
    let riff = [b"RIFF".as_slice(), &riff_len.to_le_bytes(), b"WAVE"].concat();
    let data_head = [b"data".as_slice(), &(data.len() as u32).to_le_bytes()].concat();
    let chunks = riff
        .as_slice()
        .chain(fmt)
        .chain(data_head.as_slice())
        .chain(data);
    let reader = hound::WavReader::new(chunks).map_err(|e| match e {
        hound::Error::Unsupported => {
            AudioError::Unsupported("encoding not supported by the decoder".into())
        }
        hound::Error::FormatError(m) => AudioError::NotWav(m.to_string()),
        other => AudioError::Decode(other.to_string()),
    })?;
    let spec = reader.spec();
    let channels = usize::from(spec.channels);
    let interleaved: Vec<f32> = match (spec.sample_format, spec.bits_per_sample) {
        // Float samples may lie anywhere: NaN and infinities are refused, and finite samples
        // beyond full scale are clipped to -1..1 like the integer ones, so that what follows
        // (resampling, RNNoise, the encoder, Whisper) never sees a value it cannot handle.
        (hound::SampleFormat::Float, 32) => reader
            .into_samples::<f32>()
            .enumerate()
            .map(|(i, s)| match s {
                Ok(v) if v.is_finite() => Ok(v.clamp(-1.0, 1.0)),
                Ok(v) => Err(AudioError::Decode(format!(
                    "sample {i} is {v}, not a finite number"
                ))),
                Err(e) => Err(AudioError::Decode(e.to_string())),
            })
            .collect::<Result<_, _>>()?,
        // WAVE_FORMAT_EXTENSIBLE with fewer valid bits than its 32-bit container: the format
        // puts the valid bits at the top (left-justified), hound reads the low ones.
        (hound::SampleFormat::Int, bits) if bits < 32 && header.bits_per_sample == 32 => {
            match left_justified_samples(data, bits) {
                Some(samples) => samples,
                None => int_samples(reader, bits)?,
            }
        }
        (hound::SampleFormat::Int, bits @ (8 | 16 | 24 | 32)) => int_samples(reader, bits)?,
        (format, bits) => {
            return Err(AudioError::Unsupported(format!(
                "{format:?} samples of {bits} bits"
            )));
        }
    };
    let samples: Vec<f32> = if channels == 1 {
        interleaved
    } else {
        let inv = 1.0 / channels as f32;
        interleaved
            .chunks_exact(channels)
            .map(|frame| frame.iter().sum::<f32>() * inv)
            .collect()
    };
    if samples.is_empty() {
        return Err(AudioError::Empty);
    }
    Ok(Audio {
        samples,
        sample_rate: spec.sample_rate,
    })
}

/// Encodes mono 16-bit PCM WAV (samples clamped to -1..1, scaled by 32767 and rounded).
pub fn write_wav_16bit(audio: &Audio) -> Vec<u8> {
    let data_len = audio.samples.len() * 2;
    let mut out = Vec::with_capacity(44 + data_len);
    // RIFF sizes are 32-bit; saturate rather than wrap for (unrealistic) > 4 GiB signals.
    let riff_len = u32::try_from(36 + data_len).unwrap_or(u32::MAX);
    let data_len32 = u32::try_from(data_len).unwrap_or(u32::MAX);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&riff_len.to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes()); // PCM
    out.extend_from_slice(&1u16.to_le_bytes()); // mono
    out.extend_from_slice(&audio.sample_rate.to_le_bytes());
    out.extend_from_slice(&audio.sample_rate.saturating_mul(2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes()); // block align
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len32.to_le_bytes());
    for &s in &audio.samples {
        let v = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Zero crossings of the sinc on each side of the kernel centre (at the lower of the two rates).
/// 32 gives a transition band of about 5 % of Nyquist with the Kaiser window below.
const SINC_ZEROS: usize = 32;
/// Kaiser window shape: about 100 dB of stop-band attenuation.
const KAISER_BETA: f64 = 10.0;
/// Cut-off as a fraction of the lower Nyquist frequency, leaving room for the transition band so that
/// almost nothing aliases.
const ROLLOFF: f64 = 0.945;
/// Above this many distinct phases (e.g. 44100 -> 44101) the kernel is evaluated per output sample
/// instead of tabulated.
const MAX_TABLE_PHASES: usize = 2048;

/// Zeroth-order modified Bessel function of the first kind, by its power series.
fn bessel_i0(x: f64) -> f64 {
    let mut sum = 1.0;
    let mut term = 1.0;
    let q = x * x / 4.0;
    for k in 1..64 {
        term *= q / (k as f64 * k as f64);
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

/// Low-pass kernel value at offset `x` input samples from the output instant.
fn kernel(x: f64, cutoff: f64, half_width: f64, i0_beta: f64) -> f64 {
    if x.abs() >= half_width {
        return 0.0;
    }
    let t = x * cutoff;
    let sinc = if t.abs() < 1e-12 {
        1.0
    } else {
        (std::f64::consts::PI * t).sin() / (std::f64::consts::PI * t)
    };
    let r = x / half_width;
    let window = bessel_i0(KAISER_BETA * (1.0 - r * r).max(0.0).sqrt()) / i0_beta;
    cutoff * sinc * window
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Band-limited resampling with a Kaiser-windowed sinc (polyphase table for rational ratios). The
/// output has `ceil(len * target / source)` samples, time-aligned with the input (zero phase); outside
/// the signal it is taken as silence. A zero rate on either side gives an empty signal.
pub fn resample(audio: &Audio, target_rate: u32) -> Audio {
    let source_rate = audio.sample_rate;
    if source_rate == target_rate || audio.samples.is_empty() {
        return Audio {
            samples: audio.samples.clone(),
            sample_rate: target_rate,
        };
    }
    if source_rate == 0 || target_rate == 0 {
        return Audio {
            samples: Vec::new(),
            sample_rate: target_rate,
        };
    }
    let (src, dst) = (u64::from(source_rate), u64::from(target_rate));
    let n_in = audio.samples.len();
    let n_out = (n_in as u64 * dst).div_ceil(src) as usize;
    // Cut-off relative to the input Nyquist: the lower of the two Nyquist frequencies, with roll-off.
    let cutoff = ROLLOFF * (dst as f64 / src as f64).min(1.0);
    let half_width = SINC_ZEROS as f64 / cutoff;
    let i0_beta = bessel_i0(KAISER_BETA);
    let taps = 2 * half_width.ceil() as usize + 1;
    let reach = half_width.ceil() as i64;
    let x = &audio.samples;

    let g = gcd(src, dst);
    // Output n sits at input position n * src / dst = (n * step_num) / phases.
    let phases = (dst / g) as usize;
    let step_num = src / g;
    let mut out = Vec::with_capacity(n_out);
    if phases <= MAX_TABLE_PHASES {
        // table[p][j]: weight of input sample (base - reach + j) for fractional position p / phases.
        let mut table = vec![0f32; phases * taps];
        for p in 0..phases {
            let frac = p as f64 / phases as f64;
            for j in 0..taps {
                let k = j as f64 - reach as f64;
                table[p * taps + j] = kernel(frac - k, cutoff, half_width, i0_beta) as f32;
            }
        }
        for n in 0..n_out as u64 {
            let pos = n * step_num;
            let base = (pos / phases as u64) as i64;
            let p = (pos % phases as u64) as usize;
            let row = &table[p * taps..(p + 1) * taps];
            out.push(dot_clipped(x, base - reach, row));
        }
    } else {
        let mut row = vec![0f32; taps];
        for n in 0..n_out as u64 {
            let pos = n as f64 * src as f64 / dst as f64;
            let base = pos.floor() as i64;
            let frac = pos - base as f64;
            for (j, w) in row.iter_mut().enumerate() {
                *w = kernel(
                    frac - (j as f64 - reach as f64),
                    cutoff,
                    half_width,
                    i0_beta,
                ) as f32;
            }
            out.push(dot_clipped(x, base - reach, &row));
        }
    }
    Audio {
        samples: out,
        sample_rate: target_rate,
    }
}

/// Sum of `x[start + j] * w[j]` over the indices that fall inside `x`.
fn dot_clipped(x: &[f32], start: i64, w: &[f32]) -> f32 {
    let lo = start.max(0);
    let hi = (start + w.len() as i64).min(x.len() as i64);
    if lo >= hi {
        return 0.0;
    }
    let xs = &x[lo as usize..hi as usize];
    let ws = &w[(lo - start) as usize..(hi - start) as usize];
    xs.iter().zip(ws).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    /// A WAV with the given format fields and raw data bytes.
    fn wav_bytes(format: u16, channels: u16, rate: u32, bits: u16, data: &[u8]) -> Vec<u8> {
        let mut v = Vec::new();
        v.extend_from_slice(b"RIFF");
        v.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
        v.extend_from_slice(b"WAVEfmt ");
        v.extend_from_slice(&16u32.to_le_bytes());
        v.extend_from_slice(&format.to_le_bytes());
        v.extend_from_slice(&channels.to_le_bytes());
        v.extend_from_slice(&rate.to_le_bytes());
        let align = channels * bits.div_ceil(8);
        v.extend_from_slice(&(rate * u32::from(align)).to_le_bytes());
        v.extend_from_slice(&align.to_le_bytes());
        v.extend_from_slice(&bits.to_le_bytes());
        v.extend_from_slice(b"data");
        v.extend_from_slice(&(data.len() as u32).to_le_bytes());
        v.extend_from_slice(data);
        v
    }

    fn write_with_hound(
        spec: hound::WavSpec,
        write: impl FnOnce(&mut hound::WavWriter<&mut Cursor<Vec<u8>>>),
    ) -> Vec<u8> {
        let mut cursor = Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cursor, spec).expect("writer");
            write(&mut w);
            w.finalize().expect("finalize");
        }
        cursor.into_inner()
    }

    #[test]
    fn decodes_every_integer_depth_and_float() {
        for bits in [8u16, 16, 24, 32] {
            let spec = hound::WavSpec {
                channels: 1,
                sample_rate: 8000,
                bits_per_sample: bits,
                sample_format: hound::SampleFormat::Int,
            };
            let full = (1i64 << (bits - 1)) as f64;
            let bytes = write_with_hound(spec, |w| {
                for v in [0.5f64, -0.25, -1.0] {
                    w.write_sample((v * full) as i32).expect("write");
                }
            });
            let a = load_wav(&bytes).expect("decodes");
            assert_eq!(a.sample_rate, 8000);
            assert_eq!(a.samples, vec![0.5, -0.25, -1.0], "{bits} bits");
        }
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 16000,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
        };
        let bytes = write_with_hound(spec, |w| {
            for v in [0.125f32, -0.75] {
                w.write_sample(v).expect("write");
            }
        });
        assert_eq!(
            load_wav(&bytes).expect("decodes").samples,
            vec![0.125, -0.75]
        );
    }

    #[test]
    fn float_samples_are_finite_and_on_the_unit_scale() {
        let floats = |v: &[f32]| -> Vec<u8> {
            let data: Vec<u8> = v.iter().flat_map(|s| s.to_le_bytes()).collect();
            wav_bytes(3, 1, 8000, 32, &data)
        };
        assert_eq!(
            load_wav(&floats(&[0.5, 3.0, -1e30, f32::MAX]))
                .expect("decodes")
                .samples,
            vec![0.5, 1.0, -1.0, 1.0]
        );
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let err = load_wav(&floats(&[0.0, bad])).unwrap_err();
            assert!(matches!(err, AudioError::Decode(_)), "{bad}: {err}");
            assert!(err.to_string().contains("sample 1"), "{err}");
        }
    }

    /// WAVE_FORMAT_EXTENSIBLE, one channel at 16 kHz, 32-bit containers of 24 valid bits.
    fn extensible_24_in_32(words: &[u32]) -> Vec<u8> {
        extensible_in_32(words, 24)
    }

    /// The same with `valid_bits` valid bits.
    fn extensible_in_32(words: &[u32], valid_bits: u16) -> Vec<u8> {
        let data: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let mut v = b"RIFF\0\0\0\0WAVEfmt ".to_vec();
        v.extend_from_slice(&40u32.to_le_bytes());
        v.extend_from_slice(&0xFFFEu16.to_le_bytes());
        v.extend_from_slice(&1u16.to_le_bytes());
        v.extend_from_slice(&16_000u32.to_le_bytes());
        v.extend_from_slice(&64_000u32.to_le_bytes());
        v.extend_from_slice(&4u16.to_le_bytes());
        v.extend_from_slice(&32u16.to_le_bytes());
        v.extend_from_slice(&22u16.to_le_bytes());
        v.extend_from_slice(&valid_bits.to_le_bytes());
        v.extend_from_slice(&4u32.to_le_bytes());
        // KSDATAFORMAT_SUBTYPE_PCM
        v.extend_from_slice(&[
            1, 0, 0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xaa, 0, 0x38, 0x9b, 0x71,
        ]);
        v.extend_from_slice(b"data");
        v.extend_from_slice(&(data.len() as u32).to_le_bytes());
        v.extend_from_slice(&data);
        let n = (v.len() - 8) as u32;
        v[4..8].copy_from_slice(&n.to_le_bytes());
        v
    }

    #[test]
    fn extensible_valid_bits_are_read_from_the_top_of_their_container() {
        // As the format defines them: 24 valid bits left-justified, the low byte zero.
        let a = load_wav(&extensible_24_in_32(&[
            0x4000_0000,
            0xC000_0000,
            0x0000_0100,
        ]))
        .expect("decodes");
        assert_eq!(a.samples, vec![0.5, -0.5, 1.0 / 8_388_608.0]);
        // As hound writes them (the low 24 bits, sign-extended): a set low byte tells them apart.
        let a = load_wav(&extensible_24_in_32(&[0x0040_0001, 0xFFC0_0000])).expect("decodes");
        assert!((a.samples[0] - 0.5).abs() < 1e-6, "{:?}", a.samples);
        assert!((a.samples[1] + 0.5).abs() < 1e-6, "{:?}", a.samples);
    }

    #[test]
    fn any_declared_valid_bits_decode_or_are_refused() {
        // The shifts of the left-justified read must not overflow, whatever a header declares.
        for bits in 0..=40u16 {
            if let Ok(a) = load_wav(&extensible_in_32(&[0x4000_0000, 0], bits)) {
                assert_eq!(a.samples, vec![0.5, 0.0], "{bits} valid bits");
            }
        }
    }

    #[test]
    fn a_chunk_of_odd_size_before_the_data_is_skipped_with_its_pad_byte() {
        let good = wav_bytes(1, 1, 8000, 16, &[0, 0x40, 0, 0xc0]);
        // A 3-byte `LIST` chunk and its pad byte between the header and `fmt `, and a 1-byte
        // `junk` chunk between `fmt ` and `data`.
        let mut odd = b"RIFF\0\0\0\0WAVE".to_vec();
        odd.extend_from_slice(b"LIST\x03\0\0\0abc\0");
        odd.extend_from_slice(&good[12..36]);
        odd.extend_from_slice(b"junk\x01\0\0\0z\0");
        odd.extend_from_slice(&good[36..]);
        let n = (odd.len() - 8) as u32;
        odd[4..8].copy_from_slice(&n.to_le_bytes());
        let a = load_wav(&odd).expect("decodes");
        assert_eq!(a.samples, vec![0.5, -0.5]);
        assert_eq!(a, load_wav(&good).unwrap());
    }

    #[test]
    fn stereo_is_averaged_to_mono() {
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 44100,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let bytes = write_with_hound(spec, |w| {
            for v in [16384i16, 0, -8192, -8192] {
                w.write_sample(v).expect("write");
            }
        });
        let a = load_wav(&bytes).expect("decodes");
        assert_eq!(a.samples, vec![0.25, -0.25]);
        assert_eq!(a.sample_rate, 44100);
    }

    #[test]
    fn bad_inputs_get_their_own_errors() {
        let pcm = [0u8, 1, 2, 3];
        assert!(matches!(
            load_wav(b"hello, not a wav"),
            Err(AudioError::NotWav(_))
        ));
        assert!(matches!(load_wav(&[]), Err(AudioError::NotWav(_))));
        assert!(matches!(
            load_wav(&wav_bytes(1, 0, 8000, 16, &pcm)),
            Err(AudioError::ZeroChannels)
        ));
        assert!(matches!(
            load_wav(&wav_bytes(1, 1, 0, 16, &pcm)),
            Err(AudioError::ZeroSampleRate)
        ));
        assert!(matches!(
            load_wav(&wav_bytes(1, 1, 1, 16, &pcm)),
            Err(AudioError::SampleRateOutOfRange { rate: 1, .. })
        ));
        assert!(matches!(
            load_wav(&wav_bytes(1, 1, 8000, 16, &[])),
            Err(AudioError::Empty)
        ));
        let mut truncated = wav_bytes(1, 1, 8000, 16, &[0u8; 100]);
        truncated.truncate(truncated.len() - 10);
        assert!(matches!(
            load_wav(&truncated),
            Err(AudioError::Truncated {
                declared: 100,
                available: 90
            })
        ));
        // A header declaring an hour at 8 kHz mono 16-bit: refused before any allocation.
        let mut long = wav_bytes(1, 1, 8000, 16, &[]);
        let n = long.len();
        long[n - 4..].copy_from_slice(&(8000u32 * 2 * 3600).to_le_bytes());
        long.extend_from_slice(&vec![0u8; 8000 * 2 * 3600]);
        assert!(matches!(load_wav(&long), Err(AudioError::TooLong { .. })));
        // 64-bit float PCM is valid WAV but not decoded.
        assert!(matches!(
            load_wav(&wav_bytes(3, 1, 8000, 64, &[0u8; 16])),
            Err(AudioError::Unsupported(_))
        ));
    }

    #[test]
    fn corrupted_wavs_never_panic() {
        let good = write_wav_16bit(&Audio::new(
            (0..64).map(|i| i as f32 / 64.0).collect(),
            8000,
        ));
        for i in 0..good.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut bad = good.clone();
                bad[i] ^= flip;
                let _ = load_wav(&bad);
            }
            let _ = load_wav(&good[..i]);
        }
    }

    #[test]
    fn written_wav_round_trips() {
        let a = Audio::new(vec![0.0, 0.5, -0.5, 1.0, -1.0, 2.0], 16000);
        let b = load_wav(&write_wav_16bit(&a)).expect("round trip");
        assert_eq!(b.sample_rate, 16000);
        let expected = [0.0, 0.5, -0.5, 1.0, -1.0, 1.0];
        for (x, y) in b.samples.iter().zip(expected) {
            assert!((x - y).abs() < 1e-4, "{x} vs {y}");
        }
    }

    fn sine(freq: f64, rate: u32, seconds: f64) -> Audio {
        let n = (seconds * f64::from(rate)) as usize;
        let samples = (0..n)
            .map(|i| {
                (0.5 * (2.0 * std::f64::consts::PI * freq * i as f64 / f64::from(rate)).sin())
                    as f32
            })
            .collect();
        Audio::new(samples, rate)
    }

    /// Largest error against the ideal sine, away from the edges.
    fn max_error(a: &Audio, freq: f64) -> f64 {
        let n = a.samples.len();
        let margin = a.sample_rate as usize / 20;
        (margin..n - margin)
            .map(|i| {
                let ideal = 0.5
                    * (2.0 * std::f64::consts::PI * freq * i as f64 / f64::from(a.sample_rate))
                        .sin();
                (f64::from(a.samples[i]) - ideal).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn resampling_keeps_pass_band_and_removes_aliases() {
        for (from, to) in [
            (8000, 16000),
            (44100, 16000),
            (16000, 44100),
            (48000, 16000),
            (8000, 8001),
        ] {
            let out = resample(&sine(1000.0, from, 0.5), to);
            assert_eq!(out.sample_rate, to);
            assert_eq!(
                out.samples.len(),
                (from as usize / 2 * to as usize).div_ceil(from as usize)
            );
            let err = max_error(&out, 1000.0);
            assert!(err < 2e-3, "{from}->{to}: error {err}");
        }
        // 7 kHz cannot exist at 8 kHz: it must be filtered out, not folded to 1 kHz.
        let out = resample(&sine(7000.0, 44100, 0.5), 8000);
        let rms = (out.samples[400..3600]
            .iter()
            .map(|s| f64::from(*s).powi(2))
            .sum::<f64>()
            / 3200.0)
            .sqrt();
        assert!(rms < 1e-3, "alias rms {rms}");
    }
}
