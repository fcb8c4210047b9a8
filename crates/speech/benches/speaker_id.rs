//! Speaker identification in a room: FSDD speakers enrolled with 20 s of speech each, held-out 2-3 s
//! utterances (and, in a group of their own, 1-2 s ones) under gain -12..+6 dB, white, pink and babble noise at SNR 10-30 dB and synthetic room
//! reverberation (`speech::perturb`, seeded), with the open-set threshold calibrated on speakers that
//! are then left out of the evaluation.
//!
//! Run: `scripts/setup/voice-encoder.sh && cargo bench -p speech --bench speaker_id`
//! (recordings from the repository's FSDD subset, indices 0-12; `CAIR_FSDD_DIR` names a folder
//! holding the whole dataset's `recordings/`, for enrolment from indices 5-49;
//! `SPEAKER_ID_SPEAKERS` the speakers, comma-separated, default every speaker of the dataset in use
//! with the ten digits of indices 0-4 and of at least one of 5-49 (four here; at least four);
//! `SPEAKER_ID_UTTERANCES` the utterances per speaker and condition, default 24;
//! `SPEAKER_ID_SEED` the seed of the utterances and perturbations, default 2026;
//! `SPEAKER_ID_DENOISE=0` runs without the denoiser; `SPEAKER_ID_DUMP=FILE` writes every trial's
//! embedding and the profiles' as JSON, for studying other rules offline:
//! `scripts/bench/speaker_id_rules.py FILE` replays this protocol on it for the shipped rule, a
//! condition-posterior rule and an oracle that knows each query's noise kind).
//!
//! Protocol (leave two speakers out): the recordings here hold four speakers (george, jackson,
//! nicolas, theo). Each rotation (every pair of speakers: six with four) calibrates the rule's
//! three SNR anchors and its offset for 1-2 s segments (`IdentifierConfig::threshold_for`) on two
//! speakers and evaluates on the others. The calibration pair's utterances are scored against
//! every profile, as in a room where everyone is enrolled (so the evaluation speakers' profiles,
//! never their utterances, take part in calibration as distractors). "All enrolled":
//! everyone is enrolled, the calibration pair only as distractor profiles (none of their utterances
//! is scored); an unenrolled trial scores an evaluation speaker's utterance with his own profile
//! removed. "Evaluation speakers only": only they are enrolled (with four speakers an unenrolled
//! trial faces one profile). Enrollment uses FSDD's training split (index 5-12 here, 5-49 with the
//! whole set), tests its test split (0-4); babble is made of the other speakers' test recordings.
//! Enrollment reads the training recordings in the dataset's order (one session); with
//! `SPEAKER_ID_ENROLL=mixed` it draws them from all training indices (FSDD's sessions differ: theo's
//! later indices match his test recordings much less). Prints tables; asserts nothing.
//!
//! How far the figures move between draws (all four enrolled, 20 dB + room): open-set EER 4.2 /
//! 4.4 / 3.4 % and accepted-and-right 93.8 / 94.6 / 95.2 % with `SPEAKER_ID_SEED` 2026 / 1 / 2
//! (four enrollment conditions; with the first three, 4.4 / 4.7 / 3.6 and 94.7 / 95.0 / 95.1). The
//! seeds of the enrollment augmentations alone (`identify::ENROLLMENT_AUGMENTATIONS`, three
//! conditions, shifted by 1, 2, 3 and 10) moved that EER over 3.1-4.4 %.
//! A change that moves a group's figures by less than about a point is within this noise: compare
//! it on several seeds.

use std::time::Instant;

use speech::audio::Audio;
use speech::identify::{IdentifierConfig, Query, SpeakerIdentifier, SpeakerProfile};
use speech::perturb::{NoiseKind, Perturbation, Rng};

const RATE: u32 = 8000;
const ENROLL_SPEECH: f64 = 20.0;
/// FSDD's test split: indices 0-4 of each digit.
const TEST_INDICES: std::ops::Range<usize> = 0..5;
/// The training split used: indices 5-49 where a speaker has all ten digits.
const TRAINING_INDICES: std::ops::Range<usize> = 5..50;

/// The speakers to enroll and evaluate: `SPEAKER_ID_SPEAKERS` (comma-separated), else every
/// speaker of the dataset in use with all ten digits of the test split and of at least one
/// training index (the four of the repository's subset, or those of `CAIR_FSDD_DIR`).
fn speakers() -> Vec<String> {
    let usable = |s: &str| {
        TEST_INDICES.clone().all(|i| has_all_digits(s, i)) && !training_indices(s).is_empty()
    };
    let chosen: Vec<String> = match std::env::var("SPEAKER_ID_SPEAKERS") {
        Ok(list) => {
            let chosen: Vec<String> = list
                .split(',')
                .map(|s| s.trim().to_owned())
                .filter(|s| !s.is_empty())
                .collect();
            for s in &chosen {
                assert!(
                    usable(s),
                    "{s}: the dataset lacks the ten digits of indices 0-4 (the test split) or has no training index (5-49) with all ten"
                );
            }
            chosen
        }
        Err(_) => {
            let dir = test_support::fsdd::dir().join("recordings");
            let mut names: Vec<String> = std::fs::read_dir(&dir)
                .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .filter_map(|e| {
                    let name = e.ok()?.file_name().into_string().ok()?;
                    Some(name.split('_').nth(1)?.to_owned())
                })
                .collect();
            names.sort();
            names.dedup();
            names.retain(|s| usable(s));
            names
        }
    };
    // Leave two out: two to calibrate, at least two to evaluate.
    assert!(
        chosen.len() >= 4,
        "the benchmark needs at least 4 speakers (two calibrate, the others are evaluated), got {chosen:?}"
    );
    chosen
}

fn has_all_digits(speaker: &str, index: usize) -> bool {
    (0..10).all(|d| test_support::fsdd::path(&format!("{d}_{speaker}_{index}")).is_file())
}

/// The training indices of `speaker` with all ten digits: 5-12 in the repository's subset (about
/// 35 s of speech per speaker), up to 5-49 with the whole dataset.
fn training_indices(speaker: &str) -> Vec<usize> {
    TRAINING_INDICES
        .filter(|&i| has_all_digits(speaker, i))
        .collect()
}

fn recording(digit: usize, speaker: &str, index: usize) -> Vec<f32> {
    test_support::fsdd::recording(digit, speaker, index, RATE)
}

/// CPU time of this thread in seconds (Linux schedstat), falling back to wall time elsewhere.
fn thread_cpu_seconds(wall: Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// Recordings in random order joined with pauses of 0.1-0.3 s (digital silence, which the
/// perturbation fills with noise), until `min_speech` seconds of speech (at most `max_speech`).
/// Returns the signal and its seconds of speech (the recordings' own durations).
fn utterance(
    pool: &[Vec<f32>],
    rng: &mut Rng,
    min_speech: f64,
    max_speech: f64,
) -> (Vec<f32>, f64) {
    let mut order: Vec<usize> = (0..pool.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let pause = |rng: &mut Rng| (rng.range(0.1, 0.3) * f64::from(RATE)) as usize;
    let (mut out, mut speech) = (Vec::new(), 0.0);
    for &i in &order {
        let secs = pool[i].len() as f64 / f64::from(RATE);
        if speech >= min_speech {
            break;
        }
        if speech + secs > max_speech {
            continue;
        }
        out.extend(std::iter::repeat_n(0.0, pause(rng)));
        out.extend_from_slice(&pool[i]);
        speech += secs;
    }
    out.extend(std::iter::repeat_n(0.0, pause(rng)));
    (out, speech)
}

/// Recordings in the dataset's order (index 5, digits 0-9, then index 6, ...: one recording session,
/// as a person enrolling would speak) joined with pauses of 0.1-0.3 s, until `speech` seconds.
fn in_order(pool: &[Vec<f32>], rng: &mut Rng, speech: f64) -> (Vec<f32>, f64) {
    let (mut out, mut total) = (Vec::new(), 0.0);
    for r in pool {
        if total >= speech {
            break;
        }
        out.extend(std::iter::repeat_n(
            0.0,
            (rng.range(0.1, 0.3) * f64::from(RATE)) as usize,
        ));
        out.extend_from_slice(r);
        total += r.len() as f64 / f64::from(RATE);
    }
    out.extend(std::iter::repeat_n(
        0.0,
        (rng.range(0.1, 0.3) * f64::from(RATE)) as usize,
    ));
    (out, total)
}

/// Condition name, noise, reverberation, and its group for the tables (0: clean and 30 dB, 1: 20 dB
/// and reverberation, 2: 10 dB, 3: 1-2 s utterances).
type Condition = (&'static str, Option<(NoiseKind, f64)>, bool, usize);

fn conditions() -> Vec<Condition> {
    use NoiseKind::*;
    vec![
        ("clean", None, false, 0),
        ("white 30 dB", Some((White, 30.0)), false, 0),
        ("pink 30 dB", Some((Pink, 30.0)), false, 0),
        ("babble 30 dB", Some((Babble, 30.0)), false, 0),
        ("white 20 dB", Some((White, 20.0)), false, 1),
        ("pink 20 dB", Some((Pink, 20.0)), false, 1),
        ("babble 20 dB", Some((Babble, 20.0)), false, 1),
        (
            "room RT60 0.3-0.6 s + pink 20 dB",
            Some((Pink, 20.0)),
            true,
            1,
        ),
        ("white 10 dB", Some((White, 10.0)), false, 2),
        ("pink 10 dB", Some((Pink, 10.0)), false, 2),
        ("babble 10 dB", Some((Babble, 10.0)), false, 2),
        ("clean, 1-2 s", None, false, 3),
        ("pink 20 dB, 1-2 s", Some((Pink, 20.0)), false, 3),
    ]
}

const GROUPS: [&str; 4] = [
    "clean + 30 dB",
    "20 dB + room",
    "10 dB",
    "1-2 s, clean + pink 20 dB",
];
/// The group of brief utterances (1-2 s of speech instead of 2-3 s).
const BRIEF_GROUP: usize = 3;

struct Trial {
    speaker: usize,
    condition: usize,
    group: usize,
    query: Query,
    /// Cosine score against each speaker's profile.
    scores: Vec<f32>,
}

impl Trial {
    /// The best of `enrolled` profiles: (speaker, score).
    fn best(&self, enrolled: &[usize]) -> (usize, f32) {
        enrolled
            .iter()
            .map(|&p| (p, self.scores[p]))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("someone enrolled")
    }
}

/// Equal error rate and its threshold.
fn equal_error_rate(genuine: &[f32], impostor: &[f32]) -> (f64, f32) {
    let mut thresholds: Vec<f32> = genuine.iter().chain(impostor).copied().collect();
    thresholds.sort_by(f32::total_cmp);
    let mut best = (f64::INFINITY, 0.0, 0.0f32);
    for &t in &thresholds {
        let frr = genuine.iter().filter(|&&s| s < t).count() as f64 / genuine.len().max(1) as f64;
        let far =
            impostor.iter().filter(|&&s| s >= t).count() as f64 / impostor.len().max(1) as f64;
        if (frr - far).abs() < best.0 {
            best = ((frr - far).abs(), (frr + far) / 2.0, t);
        }
    }
    (best.1, best.2)
}

/// Open-set genuine scores (own profile among `enrolled`, best and right) and impostor scores
/// (best of `enrolled` without the speaker's own) for the trials of `speakers` that `pick` keeps.
fn open_set_scores(
    trials: &[Trial],
    speakers: &[usize],
    enrolled: &[usize],
    pick: &dyn Fn(&Trial) -> bool,
) -> (Vec<f32>, Vec<f32>) {
    let (mut genuine, mut impostor) = (Vec::new(), Vec::new());
    for t in trials
        .iter()
        .filter(|t| speakers.contains(&t.speaker) && pick(t))
    {
        let (who, score) = t.best(enrolled);
        genuine.push(if who == t.speaker { score } else { -1.0 });
        let others: Vec<usize> = enrolled
            .iter()
            .copied()
            .filter(|&p| p != t.speaker)
            .collect();
        if !others.is_empty() {
            impostor.push(t.best(&others).1);
        }
    }
    (genuine, impostor)
}

/// Counts for one table cell.
#[derive(Default, Clone, Copy)]
struct Tally {
    trials: usize,
    top1: usize,
    accepted_right: usize,
    unenrolled: usize,
    false_accepted: usize,
}

impl Tally {
    fn add(&mut self, o: Tally) {
        self.trials += o.trials;
        self.top1 += o.top1;
        self.accepted_right += o.accepted_right;
        self.unenrolled += o.unenrolled;
        self.false_accepted += o.false_accepted;
    }
    fn pct(n: usize, d: usize) -> f64 {
        100.0 * n as f64 / d.max(1) as f64
    }
}

fn evaluate(
    trials: &[Trial],
    config: &IdentifierConfig,
    speakers: &[usize],
    enrolled: &[usize],
    filter: &dyn Fn(&Trial) -> bool,
) -> Tally {
    let mut tally = Tally::default();
    for t in trials
        .iter()
        .filter(|t| speakers.contains(&t.speaker) && filter(t))
    {
        let threshold = config.threshold_for(&t.query);
        let (who, score) = t.best(enrolled);
        tally.trials += 1;
        tally.top1 += usize::from(who == t.speaker);
        tally.accepted_right += usize::from(who == t.speaker && score >= threshold);
        let others: Vec<usize> = enrolled
            .iter()
            .copied()
            .filter(|&p| p != t.speaker)
            .collect();
        if !others.is_empty() {
            tally.unenrolled += 1;
            tally.false_accepted += usize::from(t.best(&others).1 >= threshold);
        }
    }
    tally
}

fn main() {
    let encoder = speech::encoder::VoiceEncoder::load(None).unwrap_or_else(|e| panic!("{e}"));
    // SPEAKER_ID_DENOISE=0 measures the same trials without the denoiser.
    let denoise = std::env::var("SPEAKER_ID_DENOISE").map_or(true, |v| v != "0");
    let id = SpeakerIdentifier::new(
        encoder,
        IdentifierConfig {
            denoise,
            ..IdentifierConfig::default()
        },
    );
    let per_condition: usize = std::env::var("SPEAKER_ID_UTTERANCES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24);
    let mixed_enrollment = std::env::var("SPEAKER_ID_ENROLL").is_ok_and(|v| v == "mixed");
    let start = Instant::now();
    let seed = std::env::var("SPEAKER_ID_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2026);
    let mut rng = Rng::new(seed);
    let pool = |indices: &[usize], s: &str| -> Vec<Vec<f32>> {
        indices
            .iter()
            .flat_map(|&i| (0..10).map(move |d| (d, i)))
            .map(|(d, i)| recording(d, s, i))
            .collect()
    };
    // Index-major (index 5 digits 0-9, index 6, ...), so that `in_order` reads one session.
    let speakers = speakers();
    let n = speakers.len();
    let train: Vec<Vec<Vec<f32>>> = speakers
        .iter()
        .map(|s| pool(&training_indices(s), s))
        .collect();
    let test_indices: Vec<usize> = TEST_INDICES.collect();
    let test: Vec<Vec<Vec<f32>>> = speakers.iter().map(|s| pool(&test_indices, s)).collect();
    println!("speakers: {} ({n})\n", speakers.join(", "));

    println!(
        "## Enrollment: 20 s of speech ({}) with pauses, gain -12..+6 dB, pink noise at 30 dB\n",
        if mixed_enrollment {
            "recordings drawn from every training index, SPEAKER_ID_ENROLL=mixed"
        } else {
            "index 5, 6, ... in order"
        }
    );
    println!(
        "| speaker | gain dB | speech s | kept s | kept / speech | estimated SNR dB | enough |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut profiles = Vec::new();
    let (mut enroll_audio, mut enroll_cpu) = (0.0, 0.0);
    for (s, speaker) in speakers.iter().enumerate() {
        let (clean, speech) = if mixed_enrollment {
            utterance(&train[s], &mut rng, ENROLL_SPEECH, ENROLL_SPEECH + 1.0)
        } else {
            in_order(&train[s], &mut rng, ENROLL_SPEECH)
        };
        let gain = rng.range(-12.0, 6.0);
        let p = Perturbation {
            gain_db: gain,
            noise: Some((NoiseKind::Pink, 30.0)),
            rt60: None,
        };
        let noisy = Audio::new(p.apply(&clean, RATE, &[], rng.next_u64()), RATE);
        let mut profile = SpeakerProfile::default();
        let t0 = thread_cpu_seconds(start);
        let (status, report) = id
            .enroll_checked(&mut profile, &noisy)
            .unwrap_or_else(|e| panic!("{speaker}: {e}"));
        enroll_cpu += thread_cpu_seconds(start) - t0;
        enroll_audio += report.speech_seconds;
        println!(
            "| {speaker} | {gain:+.1} | {speech:.1} | {:.1} | {:.0} % | {:.1} | {} |",
            report.speech_seconds,
            100.0 * report.speech_seconds / speech,
            report.snr_db,
            status.enough
        );
        profiles.push(profile);
    }

    let conds = conditions();
    let mut trials = Vec::new();
    let (mut query_audio, mut query_cpu, mut pre_audio, mut pre_cpu) = (0.0, 0.0, 0.0, 0.0);
    let mut est_snr: Vec<Vec<f64>> = vec![Vec::new(); conds.len()];
    for s in 0..n {
        let others: Vec<&[f32]> = (0..n)
            .filter(|&o| o != s)
            .flat_map(|o| test[o].iter().map(Vec::as_slice))
            .collect();
        for (c, (_, noise, room, group)) in conds.iter().enumerate() {
            for _ in 0..per_condition {
                let (min, max) = if *group == BRIEF_GROUP {
                    (1.0, 2.0)
                } else {
                    (2.0, 3.0)
                };
                let (clean, _) = utterance(&test[s], &mut rng, min, max);
                let p = Perturbation {
                    gain_db: rng.range(-12.0, 6.0),
                    noise: *noise,
                    rt60: room.then(|| rng.range(0.3, 0.6)),
                };
                let audio = Audio::new(p.apply(&clean, RATE, &others, rng.next_u64()), RATE);
                let t0 = thread_cpu_seconds(start);
                let (wav, report) = id.preprocess(&audio);
                let t1 = thread_cpu_seconds(start);
                let query = id.query_preprocessed_with_snr(&wav, report.snr_db);
                query_cpu += thread_cpu_seconds(start) - t1;
                pre_cpu += t1 - t0;
                pre_audio += audio.duration_seconds();
                query_audio += wav.len() as f64 / 16_000.0;
                est_snr[c].push(report.snr_db);
                let scores = profiles.iter().map(|p| id.score(&query, p)).collect();
                trials.push(Trial {
                    speaker: s,
                    condition: c,
                    group: *group,
                    query,
                    scores,
                });
            }
        }
    }

    // For studying other open-set rules offline: every trial's embedding and the profiles'.
    if let Some(path) = std::env::var_os("SPEAKER_ID_DUMP") {
        let dump = serde_json::json!({
            "speakers": speakers,
            "conditions": conds.iter().map(|c| c.0).collect::<Vec<_>>(),
            "profiles": profiles.iter().map(|p| p.condition_embeddings()).collect::<Vec<_>>(),
            "short_profiles": profiles.iter().map(|p| p.short_embedding()).collect::<Vec<_>>(),
            "trials": trials.iter().map(|t| serde_json::json!({
                "speaker": t.speaker,
                "condition": t.condition,
                "group": t.group,
                "snr_db": t.query.snr_db,
                "speech_seconds": t.query.speech_seconds,
                "embedding": t.query.embedding,
            })).collect::<Vec<_>>(),
        });
        std::fs::write(&path, dump.to_string()).unwrap_or_else(|e| panic!("dump: {e}"));
    }

    // Calibration per rotation: the three anchors are the equal-error thresholds of the calibration
    // pair's open-set scores in the 30 dB, 20 dB and 10 dB groups (queries of at least
    // `brief_seconds` of speech, which the anchors judge), the brief offset that of the 1-2 s group's
    // queries the offset applies to (brief, not short clips) less the mean of the first two.
    let all: Vec<usize> = (0..n).collect();
    let rotations: Vec<(Vec<usize>, Vec<usize>)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .map(|(a, b)| {
            let cal = vec![a, b];
            let eval = all.iter().copied().filter(|s| !cal.contains(s)).collect();
            (cal, eval)
        })
        .collect();
    println!("\n## Calibration (leave two speakers out)\n");
    println!(
        "| calibrated on | evaluated on | threshold at >= 30 dB | at 20 dB | at <= 10 dB | offset for 1-2 s |"
    );
    println!("|---|---|---|---|---|---|");
    let mut configs = Vec::new();
    let defaults = IdentifierConfig::default();
    let brief = |t: &Trial| !t.query.short && t.query.speech_seconds < defaults.brief_seconds;
    let anchor = |t: &Trial| !t.query.short && t.query.speech_seconds >= defaults.brief_seconds;
    for (cal, eval) in &rotations {
        let threshold = |pick: &dyn Fn(&Trial) -> bool| {
            let (g, i) = open_set_scores(&trials, cal, &all, pick);
            equal_error_rate(&g, &i).1
        };
        let high = threshold(&|t| t.group == 0 && anchor(t));
        let mid = threshold(&|t| t.group == 1 && anchor(t));
        let low = threshold(&|t| t.group == 2 && anchor(t));
        let brief = threshold(&|t| t.group == BRIEF_GROUP && brief(t));
        // The brief group is half clean, half 20 dB.
        let brief_offset = brief - (high + mid) / 2.0;
        let names = |v: &[usize]| {
            v.iter()
                .map(|&s| speakers[s].as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "| {} | {} | {high:.3} | {mid:.3} | {low:.3} | {brief_offset:+.3} |",
            names(cal),
            names(eval)
        );
        configs.push(IdentifierConfig {
            threshold: high,
            mid_snr_threshold: mid,
            low_snr_threshold: low,
            brief_offset,
            ..IdentifierConfig::default()
        });
    }
    let mean = |f: &dyn Fn(&IdentifierConfig) -> f32| {
        configs.iter().map(f).sum::<f32>() / configs.len() as f32
    };
    let shipped = IdentifierConfig::default();
    println!(
        "\nmean over rotations: {:.3} / {:.3} / {:.3} / {:+.3}; shipped defaults (IdentifierConfig::default): {:.3} / {:.3} / {:.3} / {:+.3}",
        mean(&|c| c.threshold),
        mean(&|c| c.mid_snr_threshold),
        mean(&|c| c.low_snr_threshold),
        mean(&|c| c.brief_offset),
        shipped.threshold,
        shipped.mid_snr_threshold,
        shipped.low_snr_threshold,
        shipped.brief_offset
    );

    let rotation_count = rotations.len();
    for (label, enrolled_all) in [
        (format!("all {n} enrolled"), true),
        ("evaluation speakers only enrolled".to_owned(), false),
    ] {
        println!("\n## Evaluation, {label} (summed over the {rotation_count} rotations)\n");
        println!(
            "| condition | est. SNR dB (median) | trials | top-1 % | accepted and right % | unenrolled falsely accepted % |"
        );
        println!("|---|---|---|---|---|---|");
        let mut groups = [Tally::default(); GROUPS.len()];
        for (c, (name, _, _, group)) in conds.iter().enumerate() {
            let mut tally = Tally::default();
            for ((_, eval), config) in rotations.iter().zip(&configs) {
                let enrolled = if enrolled_all {
                    all.clone()
                } else {
                    eval.clone()
                };
                tally.add(evaluate(&trials, config, eval, &enrolled, &|t| {
                    t.condition == c
                }));
            }
            groups[*group].add(tally);
            let mut snrs = est_snr[c].clone();
            snrs.sort_by(f64::total_cmp);
            println!(
                "| {name} | {:.1} | {} | {:.1} | {:.1} | {:.1} |",
                snrs[snrs.len() / 2],
                tally.trials,
                Tally::pct(tally.top1, tally.trials),
                Tally::pct(tally.accepted_right, tally.trials),
                Tally::pct(tally.false_accepted, tally.unenrolled)
            );
        }
        println!(
            "\n| group | trials | top-1 % | accepted and right % | unenrolled falsely accepted % | open-set EER % |"
        );
        println!("|---|---|---|---|---|---|");
        for (g, tally) in groups.iter().enumerate() {
            let (mut gen_all, mut imp_all) = (Vec::new(), Vec::new());
            for (_, eval) in &rotations {
                let enrolled = if enrolled_all {
                    all.clone()
                } else {
                    eval.clone()
                };
                let (gs, is) = open_set_scores(&trials, eval, &enrolled, &|t| t.group == g);
                gen_all.extend(gs);
                imp_all.extend(is);
            }
            let (eer, _) = equal_error_rate(&gen_all, &imp_all);
            println!(
                "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
                GROUPS[g],
                tally.trials,
                Tally::pct(tally.top1, tally.trials),
                Tally::pct(tally.accepted_right, tally.trials),
                Tally::pct(tally.false_accepted, tally.unenrolled),
                100.0 * eer
            );
        }
    }

    println!(
        "\n## Per speaker, all {n} enrolled, each rotation's thresholds where he is evaluated\n"
    );
    println!(
        "| speaker | trials | top-1 % | accepted and right % | falsely accepted when unenrolled % |"
    );
    println!("|---|---|---|---|---|");
    for (s, name) in speakers.iter().enumerate() {
        let mut tally = Tally::default();
        for ((_, eval), config) in rotations.iter().zip(&configs) {
            if eval.contains(&s) {
                tally.add(evaluate(&trials, config, &[s], &all, &|_| true));
            }
        }
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.1} |",
            name,
            tally.trials,
            Tally::pct(tally.top1, tally.trials),
            Tally::pct(tally.accepted_right, tally.trials),
            Tally::pct(tally.false_accepted, tally.unenrolled)
        );
    }

    println!("\n## Cost (CPU-s per second of audio, one thread)\n");
    println!("| step | audio s | CPU-s per audio s |");
    println!("|---|---|---|");
    println!(
        "| query embedding (2-3 s, whole) | {query_audio:.0} | {:.4} |",
        query_cpu / query_audio
    );
    println!(
        "| preprocessing (8 kHz in) | {pre_audio:.0} | {:.4} |",
        pre_cpu / pre_audio
    );
    println!(
        "| enrollment (speech + {} augmented copies, 2.5 s chunks, 0.5 s windows) | {enroll_audio:.0} | {:.4} |",
        speech::identify::ENROLLMENT_AUGMENTATIONS.len(),
        enroll_cpu / enroll_audio
    );
    println!("\ntotal wall time {:.1} s", start.elapsed().as_secs_f64());
}
