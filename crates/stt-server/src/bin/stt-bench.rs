//! Speech-to-text benchmark: word error rate (WER) and real-time factor (RTF: processing time over
//! audio duration, lower is faster; `RTF` is wall-clock, `CPU-RTF` the process's CPU time, which
//! the other jobs on a shared machine do not inflate) of each engine on the project's espeak-ng fixtures
//! (`crates/test-support/fixtures/espeak/sentences.tsv`) and on real speech, the Free Spoken Digit Dataset in
//! the repository's subset in `crates/test-support/fixtures/fsdd` (one digit word per recording;
//! `--fsdd` for the whole dataset).
//!
//! Other sentences and voices: `--fixtures DIR,...` (directories in the espeak fixtures' layout;
//! `scripts/bench/festival-set.sh DIR` writes 48 utterances by four festival voices).
//!
//! Run: `cargo run --release -p stt-server --bin stt-bench -- [--engines whisper,pocketsphinx,http]
//! [--whisper-variants int8,float32,int8-speech] [--faster-whisper PYTHON] [--fsdd-per-speaker-digit 2]
//! [--detect-language] [--verbose]`. The `http` engine is measured against `openai_compatible_router` serving
//! pocketsphinx on a loopback port, so its numbers are pocketsphinx's plus the cost of the HTTP
//! round trip. `--faster-whisper` runs `scripts/bench/faster_whisper_bench.py` with that Python
//! (which must have `faster-whisper` installed) on the same weights and the same audio, written to
//! WAV files, for each compute type: the reference the Whisper engine is held to.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use speech::audio::{Audio, load_wav, write_wav_16bit};
use speech_to_text::{
    EncoderWindow, EngineKind, HttpConfig, Language, LanguageChoice, SpeechToText, SttConfig,
    SttError, WhisperCompute, WhisperConfig, WhisperEngine, WordErrors, build_engine, normalise,
    word_error_rate,
};
use stt_server::openai_compatible_router;

#[derive(Parser)]
struct Args {
    /// Engines to measure, comma-separated: whisper, pocketsphinx, http.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "whisper,pocketsphinx,http"
    )]
    engines: Vec<EngineKind>,
    /// Whisper variants: compute type (int8, float32), optionally `-full` (30 s encoder window)
    /// or `-speechN` (the clip plus N s), `-tK` (K threads).
    #[arg(long, value_delimiter = ',', default_value = "int8,float32,int8-full")]
    whisper_variants: Vec<String>,
    /// Threads of one Whisper transcription (ours and faster-whisper's).
    #[arg(long, default_value_t = 2)]
    whisper_threads: usize,
    /// A Python with faster-whisper installed: adds its rows (int8 and float32) on the same audio.
    #[arg(long)]
    faster_whisper: Option<PathBuf>,
    /// Sets of sentences, comma-separated: directories holding a sentences.tsv and its WAVs (the
    /// repository's espeak-ng fixtures by default; `scripts/bench/festival-set.sh` writes another).
    /// Each is measured per language, named by its directory.
    #[arg(long, value_delimiter = ',', default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../test-support/fixtures/espeak"))]
    fixtures: Vec<PathBuf>,
    /// The FSDD recordings' directory (the repository's subset holds indices 0-12).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../test-support/fixtures/fsdd/recordings"))]
    fsdd: PathBuf,
    /// FSDD recordings per (speaker, digit), taken from the test indices 0..; 0 skips FSDD.
    #[arg(long, default_value_t = 2)]
    fsdd_per_speaker_digit: usize,
    /// Print every hypothesis.
    #[arg(long)]
    verbose: bool,
    /// Also measure each engine with the language detected (`language=auto`, the other
    /// language as fallback), counting the utterances whose language it got wrong.
    #[arg(long)]
    detect_language: bool,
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

/// Transcribes every utterance in its own language or, with `detect`, in the one detected (the
/// other language as fallback), and prints a row.
fn measure(
    engine: &dyn SpeechToText,
    label: &str,
    set: &str,
    utts: &[Utterance],
    verbose: bool,
    detect: bool,
) {
    let mut errors = WordErrors::default();
    let (mut audio_s, mut busy_s, mut done, mut failed) = (0.0, 0.0, 0usize, Vec::new());
    let mut wrong_language = 0;
    let cpu_start = cpu_seconds();
    for u in utts {
        let choice = if detect {
            LanguageChoice::Detect {
                fallback: u.language.other(),
            }
        } else {
            LanguageChoice::Given(u.language)
        };
        let start = Instant::now();
        let result = engine.transcribe_in(&u.audio, choice);
        let elapsed = start.elapsed().as_secs_f64();
        match result {
            Ok(t) => {
                wrong_language += usize::from(t.language != u.language);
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
        let label = if detect {
            format!("{label} auto")
        } else {
            label.to_owned()
        };
        print_row(&label, set, done, errors, busy_s, cpu, audio_s);
        if detect {
            println!(
                "{:<26} {set:<22} language wrong on {wrong_language} of {done}",
                ""
            );
        }
    }
    if let Some(e) = failed.first() {
        let what = match e {
            SttError::ModelMissing { .. } => "no model",
            _ => "failed",
        };
        println!("{label:<20} {set:<22} {:>5} {what}: {e}", failed.len());
    }
}

fn print_row(
    label: &str,
    set: &str,
    done: usize,
    errors: WordErrors,
    busy_s: f64,
    cpu_s: Option<f64>,
    audio_s: f64,
) {
    let cpu_rtf = cpu_s.map_or("n/a".to_owned(), |c| format!("{:.3}", c / audio_s));
    println!(
        "{label:<26} {set:<22} {done:>5} {:>6} {:>7.1}% {:>8.3} {cpu_rtf:>8} {audio_s:>7.1}",
        errors.reference_words,
        100.0 * errors.rate(),
        busy_s / audio_s
    );
}

/// One Whisper variant: `int8`, `float32`, with `-full` for the 30 s encoder window, `-speechN`
/// for the clip plus N seconds (default: the engine's default window), and `-tK` for K threads.
fn whisper_variant(name: &str, threads: usize) -> Result<WhisperEngine> {
    let (name, threads) = match name.rsplit_once("-t") {
        Some((rest, k)) if k.parse::<usize>().is_ok() => (rest, k.parse()?),
        _ => (name, threads),
    };
    let default = WhisperConfig::default();
    let (compute, window, pad) = match (name.strip_suffix("-full"), name.split_once("-speech")) {
        (Some(compute), _) => (compute, EncoderWindow::Full, default.window_pad_secs),
        (None, Some((compute, secs))) => {
            // `-speech` alone: the engine's default padding.
            let pad = if secs.is_empty() {
                default.window_pad_secs
            } else {
                secs.parse()?
            };
            (compute, EncoderWindow::Speech, pad)
        }
        (None, None) => (name, default.window, default.window_pad_secs),
    };
    let compute_type = match compute {
        "int8" => WhisperCompute::Int8,
        "float32" => WhisperCompute::Float32,
        other => bail!("unknown whisper variant {other:?} (int8, float32, int8-speech, ...)"),
    };
    Ok(WhisperEngine::new(&WhisperConfig {
        compute_type,
        window,
        window_pad_secs: pad,
        threads,
        ..WhisperConfig::default()
    })?)
}

/// faster-whisper's rows: every utterance written to a WAV file, the script run once per compute
/// type, its hypotheses scored here with the same normalisation and WER.
fn faster_whisper(python: &Path, sets: &[(String, Vec<Utterance>)], threads: usize) -> Result<()> {
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/bench/faster_whisper_bench.py");
    let dir = std::env::temp_dir().join(format!("stt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut manifest = String::new();
    let mut wavs = Vec::new();
    for (s, (_, utts)) in sets.iter().enumerate() {
        for (i, u) in utts.iter().enumerate() {
            let path = dir.join(format!("{s}-{i}.wav"));
            std::fs::write(&path, write_wav_16bit(&u.audio))?;
            let language = match u.language {
                Language::It => "it",
                Language::En => "en",
            };
            manifest.push_str(&serde_json::json!({"wav": path, "language": language}).to_string());
            manifest.push('\n');
            wavs.push(path);
        }
    }
    for compute in ["int8", "float32"] {
        use std::io::Write;
        let mut child = std::process::Command::new(python)
            .arg(&script)
            .args([
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../models/whisper-base")
                    .as_os_str(),
                compute.as_ref(),
                threads.to_string().as_ref(),
                "5".as_ref(),
            ])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .with_context(|| format!("running {}", python.display()))?;
        child
            .stdin
            .take()
            .context("stdin")?
            .write_all(manifest.as_bytes())?;
        let output = child.wait_with_output()?;
        if !output.status.success() {
            bail!("faster-whisper ({compute}) failed: {}", output.status);
        }
        let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&output.stdout)
            .lines()
            .map(serde_json::from_str)
            .collect::<Result<_, _>>()?;
        let mut next = lines.iter();
        for (set, utts) in sets {
            let (mut errors, mut wall, mut cpu, mut audio_s) =
                (WordErrors::default(), 0.0, 0.0, 0.0);
            for u in utts {
                let line = next.next().context("faster-whisper skipped an utterance")?;
                let text = normalise(line["text"].as_str().unwrap_or_default());
                errors.add(word_error_rate(&u.reference, &text));
                wall += line["wall_s"].as_f64().unwrap_or(0.0);
                cpu += line["cpu_s"].as_f64().unwrap_or(0.0);
                audio_s += u.audio.duration_seconds();
            }
            print_row(
                &format!("faster-whisper {compute}"),
                set,
                utts.len(),
                errors,
                wall,
                Some(cpu),
                audio_s,
            );
        }
    }
    for w in wavs {
        let _ = std::fs::remove_file(w);
    }
    let _ = std::fs::remove_dir(&dir);
    Ok(())
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut sets: Vec<(String, Vec<Utterance>)> = Vec::new();
    for dir in &args.fixtures {
        let all = fixtures(dir).with_context(|| format!("the set in {}", dir.display()))?;
        let set_name = match dir.file_name().and_then(|n| n.to_str()) {
            Some("espeak") => "espeak-ng".to_owned(),
            Some(name) => name.to_owned(),
            None => dir.display().to_string(),
        };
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
            if !utts.is_empty() {
                sets.push((format!("{set_name} {lang}"), utts));
            }
        }
    }
    if args.fsdd_per_speaker_digit > 0 {
        sets.push((
            "fsdd digits (real)".into(),
            fsdd(&args.fsdd, args.fsdd_per_speaker_digit)?,
        ));
    }

    println!(
        "{:<26} {:<22} {:>5} {:>6} {:>8} {:>8} {:>8} {:>7}",
        "engine", "set", "utts", "words", "WER", "RTF", "CPU-RTF", "audio s"
    );
    let pocketsphinx = SttConfig {
        engine: EngineKind::Pocketsphinx,
        ..SttConfig::default()
    };
    let mut engines: Vec<(String, Box<dyn SpeechToText>)> = Vec::new();
    for kind in &args.engines {
        match kind {
            EngineKind::Whisper => {
                for variant in &args.whisper_variants {
                    engines.push((
                        format!("whisper {variant}"),
                        Box::new(whisper_variant(variant, args.whisper_threads)?),
                    ));
                }
            }
            EngineKind::Pocketsphinx => {
                engines.push(("pocketsphinx".into(), build_engine(&pocketsphinx)?));
            }
            EngineKind::Http => {
                let backend: Arc<dyn SpeechToText> = Arc::from(build_engine(&pocketsphinx)?);
                let config = SttConfig {
                    engine: EngineKind::Http,
                    http: HttpConfig {
                        base_url: serve(backend)?,
                        ..HttpConfig::default()
                    },
                    ..SttConfig::default()
                };
                engines.push(("http→pocketsphinx".into(), build_engine(&config)?));
            }
        }
    }
    for (label, engine) in engines {
        // One untimed call first: the first decode pays for page faults in the model files.
        if let Some((_, utts)) = sets.first()
            && let Some(u) = utts.first()
        {
            let _ = engine.transcribe(&u.audio, u.language);
        }
        for detect in [false, true] {
            if detect && !args.detect_language {
                continue;
            }
            for (set, utts) in &sets {
                measure(engine.as_ref(), &label, set, utts, args.verbose, detect);
            }
        }
    }
    if let Some(python) = &args.faster_whisper {
        faster_whisper(python, &sets, args.whisper_threads)?;
    }
    Ok(())
}
