//! The Audio Recorder's RMS segmenter as a pure, incremental state machine.
//!
//! Audio is cut into chunks (1024 frames at 44.1 kHz, the same duration at other rates). A chunk is
//! *loud* when `1000 * sqrt(mean((s - mean(s))^2)) >= threshold`, with `s` on the -1..1 scale (the
//! level about the chunk's own mean: a microphone's DC offset is no sound; the original recorder
//! measured `sqrt(mean(s^2))`, so an offset of half full scale made every chunk loud, or, under the
//! adaptive threshold, the speech no louder than the floor). A segment starts at
//! a loud chunk and keeps up to 20 preceding quiet chunks as pre-roll; it ends after 0.5 s of quiet
//! chunks (which it includes) or when it reaches 30 s; the turn ends after 2 s without a loud chunk
//! following at least one segment. These are the original recorder's rules.
//!
//! The original threshold was a fixed 40, which misses quiet speakers (in FSDD, theo's recordings peak
//! at an RMS of about 10). The default here is [`Threshold::Adaptive`]: a factor times a running
//! low percentile of the chunk RMS (the noise floor), never below a minimum.
//!
//! Feed samples in any pieces with [`Segmenter::push`]; call [`Segmenter::finish`] at the end of the
//! stream. Both return the [`Event`]s that the new audio completed, so the same code serves a whole
//! WAV file and a live stream.

use std::collections::VecDeque;

/// How the loudness threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Threshold {
    /// The original recorder's rule: a fixed RMS threshold (it used 40).
    Fixed(f32),
    /// `max(min, factor * noise_floor)`, where the noise floor is the `percentile` of the chunk RMS
    /// over the last `window_seconds` (all chunks so far at the start), digitally silent chunks
    /// (below `min`) left out.
    Adaptive {
        /// Multiple of the noise floor a chunk must reach to be loud.
        factor: f32,
        /// Lowest threshold, so that digital silence does not make any hiss loud.
        min: f32,
        /// Which low percentile of recent chunk RMS is the noise floor (0..1).
        percentile: f32,
        /// Length of the running window, in seconds.
        window_seconds: f32,
    },
}

impl Threshold {
    /// The original recorder's fixed threshold of 40.
    pub const ORIGINAL: Threshold = Threshold::Fixed(40.0);
}

impl Default for Threshold {
    /// Adaptive: 3 x the 10th percentile of the last 10 s of chunk RMS (the recording's own noise
    /// floor, +9.5 dB), at least 0.01 (-100 dBFS, below 16-bit dither: only digital silence is under it).
    ///
    /// On FSDD the background between words sits at RMS 0.5-10 depending on the speaker, theo's
    /// speech at 6-11 and the others' at 45-330; a microphone 12 dB quieter divides all of them by
    /// 4, so no absolute level (the original 40, or a minimum of 2) can tell theo from silence.
    fn default() -> Self {
        Threshold::Adaptive {
            factor: 3.0,
            min: 0.01,
            percentile: 0.1,
            window_seconds: 10.0,
        }
    }
}

/// Segmenter parameters; `Default` gives the original recorder's timings with the adaptive threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SegmenterConfig {
    /// Chunk length in frames at `chunk_reference_rate` (default 1024).
    pub chunk_frames: usize,
    /// The rate `chunk_frames` refers to (default 44 100 Hz); other rates use the same duration.
    pub chunk_reference_rate: u32,
    /// Loudness threshold (default adaptive, see [`Threshold::default`]).
    pub threshold: Threshold,
    /// Quiet chunks kept before the first loud chunk (default 20).
    pub pre_roll_chunks: usize,
    /// Quiet time that ends a segment, in seconds (default 0.5).
    pub segment_end_silence: f64,
    /// Longest segment, in seconds (default 30).
    pub max_segment: f64,
    /// Quiet time after the last loud chunk that ends the turn, in seconds (default 2).
    pub turn_end_silence: f64,
}

impl Default for SegmenterConfig {
    fn default() -> Self {
        Self {
            chunk_frames: 1024,
            chunk_reference_rate: 44_100,
            threshold: Threshold::default(),
            pre_roll_chunks: 20,
            segment_end_silence: 0.5,
            max_segment: 30.0,
            turn_end_silence: 2.0,
        }
    }
}

impl SegmenterConfig {
    /// The original recorder exactly: fixed threshold 40.
    pub fn original() -> Self {
        Self {
            threshold: Threshold::ORIGINAL,
            ..Self::default()
        }
    }
}

/// A cut segment. Times are seconds from the first sample pushed.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start of the audio, pre-roll included.
    pub start: f64,
    /// End of the audio, trailing quiet chunks included.
    pub end: f64,
    /// Start of the first loud chunk.
    pub speech_start: f64,
    /// End of the last loud chunk.
    pub speech_end: f64,
    /// True when the segment was cut at the maximum length rather than by silence.
    pub cut_at_max: bool,
    /// The samples from `start` to `end`.
    pub samples: Vec<f32>,
}

/// What the pushed audio completed.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A loud chunk opened a segment (at `speech_start`, seconds): the robot can show it listens.
    SpeechStarted {
        /// Start of the first loud chunk.
        speech_start: f64,
    },
    /// A segment was closed.
    Segment(Segment),
    /// The 2 s of silence that end the turn began at `silence_start` and were completed at `at`.
    TurnEnded {
        /// End of the last loud chunk.
        silence_start: f64,
        /// When the turn-ending silence was complete.
        at: f64,
    },
}

/// The open segment.
struct Open {
    start_sample: usize,
    speech_start_sample: usize,
    last_loud_end_sample: usize,
    quiet_chunks: usize,
    samples: Vec<f32>,
}

/// The incremental segmenter.
pub struct Segmenter {
    config: SegmenterConfig,
    sample_rate: u32,
    chunk_samples: usize,
    segment_end_chunks: usize,
    turn_end_chunks: usize,
    max_segment_samples: usize,
    /// Samples not yet making a whole chunk.
    pending: Vec<f32>,
    /// Samples consumed into whole chunks so far.
    position: usize,
    /// Recent quiet chunks for the pre-roll, oldest first.
    pre_roll: VecDeque<Vec<f32>>,
    open: Option<Open>,
    /// Quiet chunks since the last loud one, while a turn is in progress.
    turn_quiet_chunks: Option<usize>,
    last_loud_end_sample: usize,
    /// Recent chunk RMS values for the adaptive threshold.
    history: VecDeque<f32>,
    history_len: usize,
    last_threshold: f32,
}

impl Segmenter {
    /// A segmenter for audio at `sample_rate` Hz (0 is treated as 1).
    pub fn new(config: SegmenterConfig, sample_rate: u32) -> Self {
        let rate = f64::from(sample_rate.max(1));
        let chunk_seconds =
            config.chunk_frames.max(1) as f64 / f64::from(config.chunk_reference_rate.max(1));
        let chunk_samples = ((chunk_seconds * rate).round() as usize).max(1);
        let chunk_dur = chunk_samples as f64 / rate;
        // A tiny epsilon so that 0.5 s made of 21.53 chunks needs 22, while an exact multiple is not
        // pushed one chunk further by rounding noise.
        let chunks_for = |seconds: f64| ((seconds / chunk_dur - 1e-9).ceil().max(1.0)) as usize;
        let history_len = match config.threshold {
            Threshold::Adaptive { window_seconds, .. } => chunks_for(f64::from(window_seconds)),
            Threshold::Fixed(_) => 0,
        };
        Self {
            config,
            sample_rate: sample_rate.max(1),
            chunk_samples,
            segment_end_chunks: chunks_for(config.segment_end_silence),
            turn_end_chunks: chunks_for(config.turn_end_silence),
            max_segment_samples: ((config.max_segment * rate).round() as usize).max(chunk_samples),
            pending: Vec::with_capacity(chunk_samples),
            position: 0,
            pre_roll: VecDeque::new(),
            open: None,
            turn_quiet_chunks: None,
            last_loud_end_sample: 0,
            history: VecDeque::new(),
            history_len,
            last_threshold: match config.threshold {
                Threshold::Fixed(t) => t,
                Threshold::Adaptive { min, .. } => min,
            },
        }
    }

    /// Samples per chunk at this rate.
    pub fn chunk_samples(&self) -> usize {
        self.chunk_samples
    }

    /// The threshold applied to the latest chunk.
    pub fn current_threshold(&self) -> f32 {
        self.last_threshold
    }

    /// True while a segment is open.
    pub fn in_segment(&self) -> bool {
        self.open.is_some()
    }

    /// Feeds samples (on the -1..1 scale); returns the events they completed.
    pub fn push(&mut self, samples: &[f32]) -> Vec<Event> {
        let mut events = Vec::new();
        let mut rest = samples;
        while !rest.is_empty() {
            let take = (self.chunk_samples - self.pending.len()).min(rest.len());
            self.pending.extend_from_slice(&rest[..take]);
            rest = &rest[take..];
            if self.pending.len() == self.chunk_samples {
                let chunk = std::mem::take(&mut self.pending);
                self.process_chunk(chunk, &mut events);
                self.pending = Vec::with_capacity(self.chunk_samples);
            }
        }
        events
    }

    /// Ends the stream: the last partial chunk is processed and an open segment is closed.
    pub fn finish(&mut self) -> Vec<Event> {
        let mut events = Vec::new();
        if !self.pending.is_empty() {
            let chunk = std::mem::take(&mut self.pending);
            self.process_chunk(chunk, &mut events);
        }
        if let Some(open) = self.open.take() {
            events.push(self.close(open, false));
        }
        events
    }

    fn seconds(&self, samples: usize) -> f64 {
        samples as f64 / f64::from(self.sample_rate)
    }

    /// RMS about the chunk's mean (its DC offset removed) on the recorder's scale:
    /// 1000 * sqrt(mean((s - mean(s))^2)).
    pub fn chunk_rms(chunk: &[f32]) -> f32 {
        if chunk.is_empty() {
            return 0.0;
        }
        let n = chunk.len() as f64;
        let mean = chunk.iter().map(|&s| f64::from(s)).sum::<f64>() / n;
        let power = chunk
            .iter()
            .map(|&s| (f64::from(s) - mean).powi(2))
            .sum::<f64>()
            / n;
        (1000.0 * power.sqrt()) as f32
    }

    fn threshold(&mut self, rms: f32) -> f32 {
        match self.config.threshold {
            Threshold::Fixed(t) => t,
            Threshold::Adaptive {
                factor,
                min,
                percentile,
                ..
            } => {
                // Digital silence (below `min`) says nothing about the room's noise: a source that
                // pads with zeros between noisy stretches must not pull the floor to zero.
                if rms >= min {
                    self.history.push_back(rms);
                    if self.history.len() > self.history_len {
                        self.history.pop_front();
                    }
                }
                if self.history.is_empty() {
                    return min;
                }
                let mut sorted: Vec<f32> = self.history.iter().copied().collect();
                sorted.sort_by(f32::total_cmp);
                let idx = ((sorted.len() - 1) as f32 * percentile.clamp(0.0, 1.0)).round() as usize;
                (factor * sorted[idx]).max(min)
            }
        }
    }

    fn process_chunk(&mut self, chunk: Vec<f32>, events: &mut Vec<Event>) {
        let start = self.position;
        let end = start + chunk.len();
        self.position = end;
        let rms = Self::chunk_rms(&chunk);
        let threshold = self.threshold(rms);
        self.last_threshold = threshold;
        let loud = rms >= threshold;

        if loud {
            self.last_loud_end_sample = end;
            self.turn_quiet_chunks = Some(0);
            match &mut self.open {
                Some(open) => {
                    open.samples.extend_from_slice(&chunk);
                    open.quiet_chunks = 0;
                    open.last_loud_end_sample = end;
                }
                None => {
                    let mut samples: Vec<f32> = self.pre_roll.drain(..).flatten().collect();
                    let start_sample = start - samples.len();
                    samples.extend_from_slice(&chunk);
                    self.open = Some(Open {
                        start_sample,
                        speech_start_sample: start,
                        last_loud_end_sample: end,
                        quiet_chunks: 0,
                        samples,
                    });
                    events.push(Event::SpeechStarted {
                        speech_start: self.seconds(start),
                    });
                }
            }
        } else {
            if let Some(open) = &mut self.open {
                open.samples.extend_from_slice(&chunk);
                open.quiet_chunks += 1;
                if open.quiet_chunks >= self.segment_end_chunks {
                    let open = self.open.take().expect("checked above");
                    events.push(self.close(open, false));
                }
            } else {
                self.pre_roll.push_back(chunk);
                if self.pre_roll.len() > self.config.pre_roll_chunks {
                    self.pre_roll.pop_front();
                }
            }
            if let Some(q) = &mut self.turn_quiet_chunks {
                *q += 1;
                if *q >= self.turn_end_chunks && self.open.is_none() {
                    self.turn_quiet_chunks = None;
                    events.push(Event::TurnEnded {
                        silence_start: self.seconds(self.last_loud_end_sample),
                        at: self.seconds(end),
                    });
                }
            }
        }
        if self
            .open
            .as_ref()
            .is_some_and(|o| o.samples.len() >= self.max_segment_samples)
        {
            let open = self.open.take().expect("checked above");
            events.push(self.close(open, true));
        }
    }

    fn close(&mut self, open: Open, cut_at_max: bool) -> Event {
        let end_sample = open.start_sample + open.samples.len();
        Event::Segment(Segment {
            start: self.seconds(open.start_sample),
            end: self.seconds(end_sample),
            speech_start: self.seconds(open.speech_start_sample),
            speech_end: self.seconds(open.last_loud_end_sample),
            cut_at_max,
            samples: open.samples,
        })
    }
}

/// Runs a whole signal through a segmenter; returns every event.
pub fn segment_all(samples: &[f32], sample_rate: u32, config: SegmenterConfig) -> Vec<Event> {
    let mut s = Segmenter::new(config, sample_rate);
    let mut events = s.push(samples);
    events.extend(s.finish());
    events
}

/// The segments among `events`.
pub fn segments(events: &[Event]) -> Vec<&Segment> {
    events
        .iter()
        .filter_map(|e| {
            if let Event::Segment(s) = e {
                Some(s)
            } else {
                None
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const RATE: u32 = 44_100;
    const CHUNK: f64 = 1024.0 / 44_100.0;

    /// Deterministic white-ish noise of the given RMS on the recorder's scale.
    fn noise(seconds: f64, rms: f32, seed: u64) -> Vec<f32> {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let amp = rms / 1000.0 * 3f32.sqrt(); // uniform in [-a, a] has RMS a / sqrt(3)
        (0..(seconds * f64::from(RATE)) as usize)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * amp
            })
            .collect()
    }

    fn tone(seconds: f64, rms: f32) -> Vec<f32> {
        let amp = rms / 1000.0 * 2f32.sqrt();
        (0..(seconds * f64::from(RATE)) as usize)
            .map(|i| amp * (i as f32 * 2.0 * std::f32::consts::PI * 220.0 / RATE as f32).sin())
            .collect()
    }

    fn mix(a: &mut [f32], b: &[f32]) {
        a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
    }

    fn near(got: f64, expected: f64, what: &str) {
        assert!(
            (got - expected).abs() <= CHUNK + 1e-9,
            "{what}: {got:.4} s, expected {expected:.4} s ± 1 chunk"
        );
    }

    /// silence 1 s, tone 1 s, silence 1 s, tone 0.3 s, silence 3 s.
    /// (Over a faint noise bed at RMS 0.1, as any microphone has: digital silence is no noise floor.)
    fn two_bursts(rms: f32) -> Vec<f32> {
        let mut s = vec![0.0; RATE as usize];
        s.extend(tone(1.0, rms));
        s.extend(vec![0.0; RATE as usize]);
        s.extend(tone(0.3, rms));
        s.extend(vec![0.0; 3 * RATE as usize]);
        let bed = noise(s.len() as f64 / f64::from(RATE), 0.1, 11);
        mix(&mut s, &bed);
        s
    }

    #[test]
    fn bursts_give_segments_with_pre_roll_tail_and_turn_end() {
        for config in [SegmenterConfig::original(), SegmenterConfig::default()] {
            let events = segment_all(&two_bursts(100.0), RATE, config);
            let segs = segments(&events);
            assert_eq!(segs.len(), 2, "{config:?}");
            near(segs[0].speech_start, 1.0, "first speech start");
            near(segs[0].speech_end, 2.0, "first speech end");
            near(segs[1].speech_start, 3.0, "second speech start");
            near(segs[1].speech_end, 3.3, "second speech end");
            for s in &segs {
                near(s.start, s.speech_start - 20.0 * CHUNK, "pre-roll");
                near(s.end, s.speech_end + 22.0 * CHUNK, "0.5 s tail");
                assert_eq!(
                    s.samples.len(),
                    ((s.end - s.start) * f64::from(RATE)).round() as usize
                );
                assert!(!s.cut_at_max);
            }
            let turn_ends: Vec<_> = events
                .iter()
                .filter_map(|e| {
                    if let Event::TurnEnded { at, .. } = e {
                        Some(*at)
                    } else {
                        None
                    }
                })
                .collect();
            assert_eq!(turn_ends.len(), 1);
            near(turn_ends[0], segs[1].speech_end + 2.0, "turn end");
            assert!(matches!(events.last(), Some(Event::TurnEnded { .. })));
        }
    }

    #[test]
    fn pushing_in_pieces_gives_the_same_events() {
        let signal = two_bursts(100.0);
        let whole = segment_all(&signal, RATE, SegmenterConfig::default());
        let mut s = Segmenter::new(SegmenterConfig::default(), RATE);
        let mut pieces = Vec::new();
        let mut at = 0;
        let mut size = 1;
        while at < signal.len() {
            let end = (at + size).min(signal.len());
            pieces.extend(s.push(&signal[at..end]));
            at = end;
            size = size * 7 % 3001 + 1;
        }
        pieces.extend(s.finish());
        assert_eq!(pieces, whole);
    }

    #[test]
    fn long_speech_is_cut_at_thirty_seconds() {
        let mut signal = tone(65.0, 100.0);
        signal.extend(vec![0.0; 3 * RATE as usize]);
        let events = segment_all(&signal, RATE, SegmenterConfig::original());
        let segs = segments(&events);
        assert_eq!(segs.len(), 3);
        assert!(segs[0].cut_at_max && segs[1].cut_at_max && !segs[2].cut_at_max);
        near(segs[0].end, 30.0, "first cut");
        near(segs[1].end, 60.0, "second cut");
        near(segs[2].speech_end, 65.0, "speech end");
    }

    #[test]
    fn adaptive_threshold_catches_a_quiet_speaker_the_fixed_one_misses() {
        let mut quiet = two_bursts(8.0);
        let n = noise(quiet.len() as f64 / f64::from(RATE), 0.5, 1);
        mix(&mut quiet, &n);
        assert!(segments(&segment_all(&quiet, RATE, SegmenterConfig::original())).is_empty());
        let events = segment_all(&quiet, RATE, SegmenterConfig::default());
        let segs = segments(&events);
        assert_eq!(segs.len(), 2);
        near(segs[0].speech_start, 1.0, "quiet speech start");
        near(segs[1].speech_end, 3.3, "quiet speech end");
    }

    #[test]
    fn the_adaptive_threshold_does_not_depend_on_the_level() {
        // theo's speech (RMS 8) over a noise floor of 0.5, then the same 12 dB and 24 dB quieter:
        // the same segments every time.
        let mut base = two_bursts(8.0);
        let n = noise(base.len() as f64 / f64::from(RATE), 0.5, 4);
        mix(&mut base, &n);
        let found = |gain: f32| {
            let signal: Vec<f32> = base.iter().map(|s| s * gain).collect();
            segments(&segment_all(&signal, RATE, SegmenterConfig::default()))
                .iter()
                .map(|s| (s.speech_start, s.speech_end))
                .collect::<Vec<_>>()
        };
        let loud = found(1.0);
        assert_eq!(loud.len(), 2, "{loud:?}");
        assert_eq!(found(0.25), loud);
        assert_eq!(found(0.063), loud);
    }

    #[test]
    fn a_dc_offset_changes_no_segment() {
        // A cheap microphone's offset, up to half full scale: the same segments as without it,
        // under the original threshold and the adaptive one.
        for config in [SegmenterConfig::original(), SegmenterConfig::default()] {
            let found = |offset: f32| {
                let signal: Vec<f32> = two_bursts(100.0).iter().map(|s| s + offset).collect();
                segments(&segment_all(&signal, RATE, config))
                    .iter()
                    .map(|s| (s.speech_start, s.speech_end))
                    .collect::<Vec<_>>()
            };
            let plain = found(0.0);
            assert_eq!(plain.len(), 2, "{config:?}: {plain:?}");
            for offset in [0.05, -0.2, 0.49] {
                assert_eq!(found(offset), plain, "{config:?}, offset {offset}");
            }
        }
    }

    #[test]
    fn digital_silence_does_not_pull_the_noise_floor_down() {
        // Zeros, then a burst, then 3 s of noise at RMS 0.7: the noise is no speech, so the turn
        // ends 2 s after the burst.
        let mut signal = noise(2.0, 0.7, 6);
        signal.extend(vec![0.0; 2 * RATE as usize]);
        signal.extend(tone(0.5, 50.0));
        signal.extend(vec![0.0; RATE as usize / 2]);
        signal.extend(noise(3.0, 0.7, 5));
        let events = segment_all(&signal, RATE, SegmenterConfig::default());
        assert_eq!(segments(&events).len(), 1);
        assert!(events.iter().any(|e| matches!(e, Event::TurnEnded { .. })));
    }

    #[test]
    fn adaptive_threshold_rises_above_steady_noise() {
        // Noise at RMS 30 (below the original 40) and speech at 150: the adaptive threshold settles
        // at ~90, so only the bursts count even though the noise alone is far above the minimum.
        let mut loud_room = two_bursts(150.0);
        let n = noise(loud_room.len() as f64 / f64::from(RATE), 30.0, 2);
        mix(&mut loud_room, &n);
        let segs_events = segment_all(&loud_room, RATE, SegmenterConfig::default());
        let segs = segments(&segs_events);
        assert_eq!(
            segs.len(),
            2,
            "{:?}",
            segs.iter()
                .map(|s| (s.speech_start, s.speech_end))
                .collect::<Vec<_>>()
        );
        near(segs[0].speech_start, 1.0, "start in noise");
        // Pure noise at 30 never opens a segment once the floor is measured.
        let only_noise = noise(5.0, 30.0, 3);
        let mut s = Segmenter::new(SegmenterConfig::default(), RATE);
        let events = s.push(&only_noise);
        assert!(segments(&events).is_empty());
        assert!(s.current_threshold() > 80.0, "{}", s.current_threshold());
    }

    #[test]
    fn other_rates_use_the_same_chunk_duration() {
        let s = Segmenter::new(SegmenterConfig::default(), 16_000);
        assert_eq!(s.chunk_samples(), 372); // 1024 / 44100 * 16000 = 371.5
        let s = Segmenter::new(SegmenterConfig::default(), 8_000);
        assert_eq!(s.chunk_samples(), 186);
    }
}
