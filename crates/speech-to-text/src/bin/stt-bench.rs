//! Speech-to-text benchmark: word error rate (WER) and real-time factor (RTF: processing time over
//! audio duration, lower is faster; `RTF` is wall-clock, `CPU-RTF` the process's CPU time, which
//! the other jobs on a shared machine do not inflate) of each engine on the project's espeak-ng fixtures
//! (`tests/fixtures/sentences.tsv`) and on real speech, the Free Spoken Digit Dataset in
//! the repository's subset in `crates/test-support/fixtures/fsdd` (one digit word per recording;
//! `--fsdd` for the whole dataset).
//!
//! Run: `cargo run --release -p speech-to-text --bin stt-bench -- [--engines pocketsphinx,http]
//! [--fsdd-per-speaker-digit 2] [--verbose]`. The `http` engine is measured against
//! `openai_compatible_router` serving pocketsphinx on a loopback port, so its numbers are
//! pocketsphinx's plus the cost of the HTTP round trip.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use speech::audio::{Audio, load_wav};
use speech_to_text::{
    EngineKind, HttpConfig, Language, SpeechToText, SttConfig, SttError, WordErrors, build_engine,
    normalise, openai_compatible_router, word_error_rate,
};

#[derive(Parser)]
struct Args {
    /// Engines to measure, comma-separated: pocketsphinx, http.
    #[arg(long, value_delimiter = ',', default_value = "pocketsphinx,http")]
    engines: Vec<EngineKind>,
    /// The fixtures' directory (holding sentences.tsv).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures"))]
    fixtures: PathBuf,
    /// The FSDD recordings' directory (the repository's subset holds indices 0-12).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../test-support/fixtures/fsdd/recordings"))]
    fsdd: PathBuf,
    /// FSDD recordings per (speaker, digit), taken from the test indices 0..; 0 skips FSDD.
    #[arg(long, default_value_t = 2)]
    fsdd_per_speaker_digit: usize,
    /// Print every hypothesis.
    #[arg(long)]
    verbose: bool,
}

struct Utterance {
    name: String,
    language: Language,
    reference: String,
    audio: Audio,
}

fn read_wav(path: &Path) -> Result<Audio> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    load_wav(&bytes).with_context(|| format!("decoding {}", path.display()))
}

fn fixtures(dir: &Path) -> Result<Vec<Utterance>> {
    let tsv =
        std::fs::read_to_string(dir.join("sentences.tsv")).context("reading sentences.tsv")?;
    let mut out = Vec::new();
    for line in tsv
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
    {
        let cols: Vec<&str> = line.split('\t').collect();
        let [file, language, _voice, text] = cols[..] else {
            bail!("sentences.tsv: expected 4 tab-separated columns in {line:?}");
        };
        out.push(Utterance {
            name: file.to_owned(),
            language: language.parse()?,
            reference: normalise(text),
            audio: read_wav(&dir.join(file))?,
        });
    }
    Ok(out)
}

const DIGITS: [&str; 10] = [
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
];
const SPEAKERS: [&str; 4] = ["george", "jackson", "nicolas", "theo"];

fn fsdd(dir: &Path, per: usize) -> Result<Vec<Utterance>> {
    let mut out = Vec::new();
    for speaker in SPEAKERS {
        for (digit, word) in DIGITS.iter().enumerate() {
            for index in 0..per {
                let name = format!("{digit}_{speaker}_{index}.wav");
                out.push(Utterance {
                    audio: pad(read_wav(&dir.join(&name))?),
                    name,
                    language: Language::En,
                    reference: (*word).to_owned(),
                });
            }
        }
    }
    Ok(out)
}

/// FSDD recordings are trimmed to the word; the recorder's segments keep pre-roll before the speech
/// and 0.5 s of quiet after it, so 0.25 s of silence is added at both ends.
fn pad(audio: Audio) -> Audio {
    let n = audio.sample_rate as usize / 4;
    let mut samples = vec![0.0; n];
    samples.extend_from_slice(&audio.samples);
    samples.extend(std::iter::repeat_n(0.0, n));
    Audio::new(samples, audio.sample_rate)
}

/// Starts the OpenAI-compatible server with `engine` on a loopback port, on its own thread.
fn serve(engine: Arc<dyn SpeechToText>) -> Result<String> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("tokio runtime");
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).expect("listener");
            axum::serve(listener, openai_compatible_router(engine))
                .await
                .expect("server");
        });
    });
    Ok(format!("http://{addr}/v1"))
}

/// CPU time (user + system) this process has used, from `/proc/self/stat`, in seconds; `None`
/// off Linux. Fields 14 and 15 are in clock ticks, 100 per second on Linux.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) may hold spaces; the fields after its closing parenthesis don't.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split(' ').collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

fn measure(engine: &dyn SpeechToText, label: &str, set: &str, utts: &[Utterance], verbose: bool) {
    let mut errors = WordErrors::default();
    let (mut audio_s, mut busy_s, mut done, mut failed) = (0.0, 0.0, 0usize, Vec::new());
    let cpu_start = cpu_seconds();
    for u in utts {
        let start = Instant::now();
        let result = engine.transcribe(&u.audio, u.language);
        let elapsed = start.elapsed().as_secs_f64();
        match result {
            Ok(t) => {
                let e = word_error_rate(&u.reference, &t.text);
                errors.add(e);
                audio_s += u.audio.duration_seconds();
                busy_s += elapsed;
                done += 1;
                if verbose {
                    println!(
                        "  {:<18} {:>2}/{:<2} ref: {:<48} hyp: {}",
                        u.name, e.edits, e.reference_words, u.reference, t.text
                    );
                }
            }
            Err(e) => failed.push(e),
        }
    }
    let cpu = cpu_start.zip(cpu_seconds()).map(|(a, b)| b - a);
    if done > 0 {
        let cpu_rtf = cpu.map_or("n/a".to_owned(), |c| format!("{:.3}", c / audio_s));
        println!(
            "{label:<20} {set:<22} {done:>5} {:>6} {:>7.1}% {:>8.3} {cpu_rtf:>8} {audio_s:>7.1}",
            errors.reference_words,
            100.0 * errors.rate(),
            busy_s / audio_s
        );
    }
    if let Some(e) = failed.first() {
        let what = match e {
            SttError::ModelMissing { .. } => "no model",
            _ => "failed",
        };
        println!("{label:<20} {set:<22} {:>5} {what}: {e}", failed.len());
    }
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut sets: Vec<(String, Vec<Utterance>)> = Vec::new();
    let all = fixtures(&args.fixtures)?;
    for lang in [Language::En, Language::It] {
        let utts: Vec<Utterance> = all
            .iter()
            .filter(|u| u.language == lang)
            .map(|u| Utterance {
                name: u.name.clone(),
                language: u.language,
                reference: u.reference.clone(),
                audio: u.audio.clone(),
            })
            .collect();
        sets.push((format!("espeak-ng {lang}"), utts));
    }
    if args.fsdd_per_speaker_digit > 0 {
        sets.push((
            "fsdd digits (real)".into(),
            fsdd(&args.fsdd, args.fsdd_per_speaker_digit)?,
        ));
    }

    println!(
        "{:<20} {:<22} {:>5} {:>6} {:>8} {:>8} {:>8} {:>7}",
        "engine", "set", "utts", "words", "WER", "RTF", "CPU-RTF", "audio s"
    );
    for kind in &args.engines {
        let (label, engine): (String, Box<dyn SpeechToText>) = match kind {
            EngineKind::Pocketsphinx => {
                ("pocketsphinx".into(), build_engine(&SttConfig::default())?)
            }
            EngineKind::Http => {
                let backend: Arc<dyn SpeechToText> =
                    Arc::from(build_engine(&SttConfig::default())?);
                let config = SttConfig {
                    engine: EngineKind::Http,
                    http: HttpConfig {
                        base_url: serve(backend)?,
                        ..HttpConfig::default()
                    },
                    ..SttConfig::default()
                };
                ("http→pocketsphinx".into(), build_engine(&config)?)
            }
        };
        // One untimed call first: the first decode pays for page faults in the model files.
        if let Some((_, utts)) = sets.first()
            && let Some(u) = utts.first()
        {
            let _ = engine.transcribe(&u.audio, u.language);
        }
        for (set, utts) in &sets {
            measure(engine.as_ref(), &label, set, utts, args.verbose);
        }
    }
    Ok(())
}
