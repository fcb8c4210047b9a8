//! `cair experiment` and `cair analyze`: the paper's study with simulated groups, and the
//! study's analysis of any session logs.
//!
//! `cair experiment` starts the whole system in this process (ports chosen by the OS,
//! `data_dir` = the output directory, so the Hub's session logs land in `OUT/sessions/`),
//! runs every policy × group as a simulated session ([`simulator::run_session`], through
//! the real Hub over HTTP, several at a time), then analyses exactly the logs of those
//! sessions with the `study` crate and writes `OUT/results.json`, `OUT/table.md`,
//! `OUT/figures/` and `OUT/experiment.json` (the configuration and, per session, its seed,
//! group and turn count).
//!
//! Session seeds come from the experiment seed, the group number and the policy's place
//! in the paper's order (N, BH, BS, CH, CS), so every session is reproducible alone and
//! `--policies BH` runs the same BH groups as the full experiment. With `--paired` every
//! policy gets the same groups (a within-group design; the paper had different children
//! for each policy, the default).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fmt::Write as _;

use policies::{PolicyConfig, PolicyKind};
use serde_json::json;
use simulator::fit::{self, Candidate, FitParameter, NeutralRow, Point};
use simulator::{SessionConfig, SessionReport, SimulationParams};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

use crate::system::{self, SystemConfig};

/// `cair experiment`'s options.
#[derive(Debug, Clone, Args)]
pub struct ExperimentArgs {
    /// The policies to run, comma-separated: N, BH, BS, CH, CS.
    #[arg(long, value_delimiter = ',', default_value = "N,BH,BS,CH,CS")]
    pub policies: Vec<PolicyKind>,
    /// Groups per policy (the paper: 15).
    #[arg(long, default_value_t = 15)]
    pub groups: usize,
    /// The experiment's seed: the same seed gives the same sessions.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where the session logs (`sessions/`), results.json, table.md and figures/ go.
    #[arg(long)]
    pub out: PathBuf,
    /// Participants per group (the paper: 4).
    #[arg(long, default_value_t = 4)]
    pub participants: usize,
    /// Conversation time of each session, in minutes (the paper: 15).
    #[arg(long, default_value_t = 15.0)]
    pub minutes: f64,
    /// Sessions run at the same time.
    #[arg(long, default_value_t = 4)]
    pub jobs: usize,
    /// A JSON file of simulator parameters (`traits`, `behaviour`, `identification`;
    /// missing fields keep their defaults), for sensitivity analyses.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Give every policy the same groups, instead of different groups per policy.
    #[arg(long)]
    pub paired: bool,
    /// The policy parameters of every session: `paper` (the paper's rules: Balancing
    /// always addresses argmin D, no give-up) or `deployment` (the server's default).
    #[arg(long, default_value = "paper")]
    pub preset: String,
    /// Also run the same sessions with the other preset and report its table (under
    /// `OUT/<preset>/`).
    #[arg(long)]
    pub compare_presets: bool,
    /// First fit the simulated groups to the paper's N row alone (see `simulator::fit`),
    /// on fitting groups disjoint from the experiment's, then run the experiment with the
    /// fitted parameters (written to OUT/fit.json and OUT/fitted-params.json).
    #[arg(long)]
    pub fit: bool,
    /// Neutral groups per fit candidate (twice the paper's 15, so that the fit follows the
    /// model rather than its groups' chance).
    #[arg(long, default_value_t = 30)]
    pub fit_groups: usize,
    /// Latin-hypercube candidates of the fit.
    #[arg(long, default_value_t = 16)]
    pub fit_candidates: usize,
    /// Compass-search rounds of the fit after the hypercube.
    #[arg(long, default_value_t = 4)]
    pub fit_rounds: usize,
    /// Delete the session logs already in OUT/sessions instead of refusing to run.
    #[arg(long)]
    pub overwrite: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `cair analyze`'s options.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// Session logs: `.jsonl` files, or directories searched recursively.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Write results.json, table.md and figures/ here (otherwise only print the table).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What an experiment did.
pub struct ExperimentOutcome {
    pub reports: Vec<SessionReport>,
    pub analysis: study::Analysis,
    pub outputs: study::Outputs,
    /// `OUT/report.md`.
    pub report: PathBuf,
    /// The fit, with `--fit`.
    pub fit: Option<FitOutcome>,
    /// Wall-clock time of the sessions and of the whole run (sessions + analysis).
    pub sessions_elapsed: Duration,
    pub elapsed: Duration,
}

/// The seed of group `group` of `policy`.
pub fn session_seed(seed: u64, policy: PolicyKind, group: usize, paired: bool) -> u64 {
    let policy_index = if paired {
        0
    } else {
        PolicyKind::ALL
            .iter()
            .position(|p| *p == policy)
            .unwrap_or(0) as u64
            + 1
    };
    simulator::mix_seed(seed, (policy_index << 32) | group as u64)
}

/// Removes (with `overwrite`) or refuses earlier session logs in `dir`, so the analysis
/// never mixes runs.
fn prepare_sessions_dir(dir: &Path, overwrite: bool) -> anyhow::Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    let old =
        hub::session_log::log_files(dir).with_context(|| format!("reading {}", dir.display()))?;
    if old.is_empty() {
        return Ok(());
    }
    if !overwrite {
        bail!(
            "{} already holds {} session log(s): choose another --out, or pass --overwrite to delete them",
            dir.display(),
            old.len()
        );
    }
    for path in old {
        std::fs::remove_file(&path).with_context(|| format!("deleting {}", path.display()))?;
    }
    Ok(())
}

/// The sessions of one batch: their configuration, through one running system.
struct Batch<'a> {
    policies: &'a [PolicyKind],
    groups: usize,
    seed: u64,
    paired: bool,
    params: &'a SimulationParams,
    participants: usize,
    minutes: f64,
    jobs: usize,
}

/// Starts the whole system with session logs under `data_dir/sessions` and every new
/// session on `policy_config`.
async fn start_system(
    data_dir: &Path,
    policy_config: &PolicyConfig,
    overwrite: bool,
) -> anyhow::Result<system::System> {
    let sessions_dir = data_dir.join("sessions");
    prepare_sessions_dir(&sessions_dir, overwrite)?;
    std::fs::create_dir_all(&sessions_dir)
        .with_context(|| format!("creating {}", sessions_dir.display()))?;
    system::start(SystemConfig {
        session_logs: true,
        policy_config: policy_config.clone(),
        ..SystemConfig::on_free_ports(data_dir)
    })
    .await
}

/// Runs a batch through the Hub at `hub_url`; the reports in plan order.
async fn run_batch(
    hub_url: &str,
    batch: &Batch<'_>,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<SessionReport>> {
    let mut plan = Vec::new();
    for &policy in batch.policies {
        for group in 0..batch.groups {
            let mut config = SessionConfig::new(
                hub_url.to_owned(),
                policy.code(),
                session_seed(batch.seed, policy, group, batch.paired),
            )
            .with_params(batch.params);
            config.participants = batch.participants;
            config.duration_s = batch.minutes * 60.0;
            config.validate()?;
            plan.push((policy, group, config));
        }
    }
    let permits = Arc::new(Semaphore::new(batch.jobs.max(1)));
    let mut tasks = JoinSet::new();
    for (index, (policy, group, config)) in plan.iter().cloned().enumerate() {
        let permits = permits.clone();
        tasks.spawn(async move {
            let _permit = permits.acquire_owned().await;
            let result = simulator::run_session(&config)
                .await
                .with_context(|| format!("session {policy} group {group} (seed {})", config.seed));
            (index, result)
        });
    }
    let mut reports: Vec<Option<SessionReport>> = vec![None; plan.len()];
    let mut failure = None;
    while let Some(joined) = tasks.join_next().await {
        let (index, result) = joined.context("a session task panicked")?;
        match result {
            Ok(report) => {
                bar.set_message(format!(
                    "{} #{}: {} turns",
                    report.policy,
                    plan[index].1 + 1,
                    report.turns.len()
                ));
                reports[index] = Some(report);
                bar.inc(1);
            }
            Err(error) => {
                failure.get_or_insert(error);
                tasks.abort_all();
            }
        }
    }
    if let Some(error) = failure {
        return Err(error);
    }
    Ok(reports.into_iter().flatten().collect())
}

/// The log files of exactly these sessions.
fn session_logs(sessions_dir: &Path, reports: &[SessionReport]) -> anyhow::Result<Vec<PathBuf>> {
    let mut logs = Vec::with_capacity(reports.len());
    for report in reports {
        let id = report.session_id.as_deref().with_context(|| {
            format!(
                "the Hub gave session {} (seed {}) no id",
                report.policy, report.seed
            )
        })?;
        let path = sessions_dir.join(format!("{id}.jsonl"));
        if !path.is_file() {
            bail!(
                "the Hub wrote no log {} for session {} (seed {})",
                path.display(),
                report.policy,
                report.seed
            );
        }
        logs.push(path);
    }
    Ok(logs)
}

fn progress_bar(quiet: bool, len: u64) -> anyhow::Result<ProgressBar> {
    let bar = if quiet {
        ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden())
    } else {
        ProgressBar::new(len)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} sessions  {msg}",
        )
        .context("the progress bar's template")?,
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    Ok(bar)
}

/// The stream of the fitting groups' seeds: disjoint from the experiment's sessions.
const FIT_STREAM: u64 = 0xF17;

/// The N row of Table I from an analysis.
fn neutral_row(analysis: &study::Analysis) -> anyhow::Result<NeutralRow> {
    let n = analysis
        .policies
        .get(&study::Policy::N)
        .context("the fit's sessions have no N row")?;
    let get = |m: study::Metric| {
        let v = n.metric(m);
        (v.mean.unwrap_or(f64::NAN), v.sd.unwrap_or(0.0))
    };
    let (st, st_sd) = get(study::Metric::SpeakingTimeError);
    let (wc, wc_sd) = get(study::Metric::WordCountError);
    let (c, c_sd) = get(study::Metric::Communities);
    Ok(NeutralRow {
        sessions: n.sessions,
        speaking_time_error_mean: st,
        speaking_time_error_sd: st_sd,
        word_count_error_mean: wc,
        word_count_error_sd: wc_sd,
        communities_mean: c,
        communities_sd: c_sd,
    })
}

/// What the fit did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FitOutcome {
    pub target: NeutralRow,
    pub fit_seed: u64,
    pub groups: usize,
    pub parameters: Vec<&'static str>,
    pub bounds: Vec<(f64, f64)>,
    pub candidates: Vec<Candidate>,
    pub best: Candidate,
    pub params: SimulationParams,
}

/// Fits the simulated groups to the paper's N row: see `simulator::fit`.
async fn fit(
    args: &ExperimentArgs,
    base: &SimulationParams,
    policy_config: &PolicyConfig,
) -> anyhow::Result<FitOutcome> {
    let dir = args.out.join("fit");
    let system = start_system(&dir, policy_config, true).await?;
    let hub_url = system.hub_url();
    let sessions_dir = dir.join("sessions");
    let fit_seed = simulator::mix_seed(args.seed, FIT_STREAM);
    let target = NeutralRow::PAPER;
    let total =
        (args.fit_candidates + 1 + args.fit_rounds * 2 * FitParameter::ALL.len()) * args.fit_groups;
    let bar = progress_bar(args.quiet, total as u64)?;
    let mut candidates: Vec<Candidate> = Vec::new();

    let evaluate = async |point: Point, stage: String| -> anyhow::Result<Candidate> {
        let params = fit::apply(base, &point);
        params.traits.validate()?;
        params.behaviour.validate()?;
        let batch = Batch {
            policies: &[PolicyKind::Neutral],
            groups: args.fit_groups,
            seed: fit_seed,
            paired: false,
            params: &params,
            participants: args.participants,
            minutes: args.minutes,
            jobs: args.jobs,
        };
        let reports = run_batch(&hub_url, &batch, &bar).await?;
        let logs = session_logs(&sessions_dir, &reports)?;
        let analysis = study::analyze_paths(&logs)?;
        for log in &logs {
            // Reproducible from fit.json; only the candidates' rows are kept.
            let _ = std::fs::remove_file(log);
        }
        let row = neutral_row(&analysis)?;
        Ok(Candidate {
            stage,
            point,
            z: fit::z_scores(&row, &target),
            loss: fit::loss(&row, &target),
            row,
        })
    };

    // The prior first, then the hypercube.
    let mut points = vec![(fit::point_of(base), "prior".to_owned())];
    points.extend(
        fit::latin_hypercube(fit_seed, args.fit_candidates)
            .into_iter()
            .map(|p| (p, "latin_hypercube".to_owned())),
    );
    for (point, stage) in points {
        candidates.push(evaluate(point, stage).await?);
    }
    let best_of = |c: &[Candidate]| {
        c.iter()
            .min_by(|a, b| a.loss.total_cmp(&b.loss))
            .cloned()
            .expect("at least the prior")
    };
    let mut best = best_of(&candidates);
    let mut step = 0.125;
    for round in 1..=args.fit_rounds {
        for point in fit::compass(&best.point, step) {
            let c = evaluate(point, format!("compass round {round}")).await?;
            candidates.push(c);
        }
        best = best_of(&candidates);
        step /= 2.0;
    }
    bar.finish_and_clear();
    system.shutdown().await?;
    let outcome = FitOutcome {
        target,
        fit_seed,
        groups: args.fit_groups,
        parameters: FitParameter::ALL.iter().map(|p| p.path()).collect(),
        bounds: FitParameter::ALL.iter().map(|p| p.bounds()).collect(),
        params: fit::apply(base, &best.point),
        best,
        candidates,
    };
    write_json(&args.out.join("fit.json"), &outcome)?;
    write_json(&args.out.join("fitted-params.json"), &outcome.params)?;
    Ok(outcome)
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Upper bounds of `cair experiment`'s counts, far above any study (the paper: 15 groups of
/// 15 minutes): the whole plan is built in memory, a group number must stay below the policy's
/// bits of its seed (`session_seed`), and the semaphore of `--jobs` panics past its maximum.
const MAX_GROUPS: usize = 10_000;
const MAX_JOBS: usize = 256;
const MAX_MINUTES: f64 = 24.0 * 60.0;
const MAX_FIT_CANDIDATES: usize = 10_000;
const MAX_FIT_ROUNDS: usize = 64;
/// The largest `--params` file (the defaults are about 2 kB of JSON).
const MAX_PARAMS_BYTES: u64 = 1 << 20;

/// Refuses what cannot make an experiment, naming the flag.
fn check_args(args: &ExperimentArgs) -> anyhow::Result<()> {
    if args.policies.is_empty() || args.groups == 0 {
        bail!("nothing to run: give at least one policy and one group");
    }
    // A policy named twice would run its groups twice, with the same seeds, and count them
    // twice in the tests.
    for (i, policy) in args.policies.iter().enumerate() {
        if args.policies[..i].contains(policy) {
            bail!("--policies names {} twice", policy.code());
        }
    }
    if !(args.minutes.is_finite() && args.minutes > 0.0 && args.minutes <= MAX_MINUTES) {
        bail!("--minutes must be positive and at most {MAX_MINUTES}");
    }
    for (flag, value, max) in [
        ("--groups", args.groups, MAX_GROUPS),
        ("--jobs", args.jobs, MAX_JOBS),
        ("--fit-groups", args.fit_groups, MAX_GROUPS),
        ("--fit-candidates", args.fit_candidates, MAX_FIT_CANDIDATES),
        ("--fit-rounds", args.fit_rounds, MAX_FIT_ROUNDS),
    ] {
        if value > max {
            bail!("{flag} is {value}, more than the {max} an experiment may have");
        }
    }
    if args.fit && (args.fit_groups < 2 || args.fit_candidates == 0) {
        bail!("--fit needs --fit-groups ≥ 2 and --fit-candidates ≥ 1");
    }
    Ok(())
}

/// The `--params` file's text, at most [`MAX_PARAMS_BYTES`].
fn read_params(path: &Path) -> anyhow::Result<String> {
    use service_kit::files::{CappedReadError, read_text_capped};
    read_text_capped(path, MAX_PARAMS_BYTES).map_err(|e| match e {
        CappedReadError::TooLarge { .. } => anyhow::anyhow!(
            "{}: more than the {MAX_PARAMS_BYTES} bytes a parameters file may have",
            path.display()
        ),
        other => anyhow::Error::new(other).context(format!("reading {}", path.display())),
    })
}

/// Runs the experiment and writes its outputs.
pub async fn run(args: &ExperimentArgs) -> anyhow::Result<ExperimentOutcome> {
    let started = Instant::now();
    check_args(args)?;
    let policy_config = PolicyConfig::preset(&args.preset)?;
    let prior = match &args.params {
        Some(path) => SimulationParams::from_json(&read_params(path)?)
            .with_context(|| format!("{}", path.display()))?,
        None => SimulationParams::default(),
    };
    // Refuse before fitting, not after.
    prepare_sessions_dir(&args.out.join("sessions"), args.overwrite)?;
    let fitted = if args.fit {
        Some(fit(args, &prior, &policy_config).await?)
    } else {
        None
    };
    let params = fitted.as_ref().map_or(prior.clone(), |f| f.params.clone());

    let batch = Batch {
        policies: &args.policies,
        groups: args.groups,
        seed: args.seed,
        paired: args.paired,
        params: &params,
        participants: args.participants,
        minutes: args.minutes,
        jobs: args.jobs,
    };
    let sessions_started = Instant::now();
    let system = start_system(&args.out, &policy_config, args.overwrite).await?;
    let bar = progress_bar(args.quiet, (args.policies.len() * args.groups) as u64)?;
    let result = run_batch(&system.hub_url(), &batch, &bar).await;
    bar.finish_and_clear();
    let sessions_elapsed = sessions_started.elapsed();
    system.shutdown().await?;
    let reports = result?;
    let logs = session_logs(&args.out.join("sessions"), &reports)?;
    let analysis = study::analyze_paths(&logs)?;
    let outputs = analysis.write_outputs(&args.out)?;
    write_experiment_json(args, &params, &reports, sessions_elapsed)?;

    // The other preset on the same sessions' seeds, for its own table.
    let mut sections = Vec::new();
    if args.compare_presets {
        let other = if args.preset.trim() == "paper" {
            "deployment"
        } else {
            "paper"
        };
        let dir = args.out.join(other);
        let system = start_system(&dir, &PolicyConfig::preset(other)?, true).await?;
        let bar = progress_bar(args.quiet, (args.policies.len() * args.groups) as u64)?;
        let result = run_batch(&system.hub_url(), &batch, &bar).await;
        bar.finish_and_clear();
        system.shutdown().await?;
        let other_logs = session_logs(&dir.join("sessions"), &result?)?;
        let other_analysis = study::analyze_paths(&other_logs)?;
        other_analysis.write_outputs(&dir)?;
        sections.push((
            format!("The `{other}` preset on the same groups"),
            format!(
                "Written to `{other}/` (results.json, table.md, figures). Its table:\n\n{}",
                demote_headings(&other_analysis.table_markdown())
            ),
        ));
    }
    let variants = crate::variants::compare(&analysis.logs)?;
    sections.push((
        "Community graph variants on these sessions".to_owned(),
        crate::variants::markdown(&variants),
    ));
    if let Some(f) = &fitted {
        sections.push(("The fit".to_owned(), fit_markdown(f)));
    }
    let mut parameters = vec![(
        if fitted.is_some() {
            "Simulator parameters (fitted to the N row, see The fit)".to_owned()
        } else {
            "Simulator parameters".to_owned()
        },
        serde_json::to_value(&params)?,
    )];
    parameters.push((
        "Experiment".to_owned(),
        json!({"policies": args.policies.iter().map(|p| p.code()).collect::<Vec<_>>(),
               "groups": args.groups, "participants": args.participants,
               "minutes": args.minutes, "paired": args.paired, "preset": args.preset}),
    ));
    let ctx = study::ReportContext {
        title: "CAIR-rs: the paper's experiment with simulated groups".to_owned(),
        software: software_version(),
        command: command_line(),
        seed: Some(args.seed),
        parameters,
        sections,
    };
    let report = analysis.write_report(&args.out, &ctx, &outputs.figures)?;
    Ok(ExperimentOutcome {
        reports,
        analysis,
        outputs,
        report,
        fit: fitted,
        sessions_elapsed,
        elapsed: started.elapsed(),
    })
}

/// Headings one level down, to nest a table's Markdown in a report section.
fn demote_headings(md: &str) -> String {
    md.lines()
        .map(|l| {
            if l.starts_with('#') {
                format!("###{l}")
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The fit as a Markdown section.
fn fit_markdown(f: &FitOutcome) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Fitted to the paper's N row **alone** (speaking-time error {} ± {} s, words error {} ± {}, \
         communities {} ± {}), on {} Neutral groups whose seeds (fit seed {}) are disjoint from the \
         experiment's. The loss is the sum of the squared z-scores of the three means (in units \
         of the paper's standard error sd/√15; the sds are shown, not fitted); \
         a seeded Latin hypercube, then compass search (see `simulator::fit`). Everything in \
         Table I except the N row is a **prediction** of the fitted model; the N row is fitted.\n",
        f.target.speaking_time_error_mean,
        f.target.speaking_time_error_sd,
        f.target.word_count_error_mean,
        f.target.word_count_error_sd,
        f.target.communities_mean,
        f.target.communities_sd,
        f.groups,
        f.fit_seed
    );
    let _ = writeln!(
        md,
        "| stage | {} | N speaking time | N words | N communities | loss |\n|---|{}---|---|---|---|",
        f.parameters.join(" | "),
        "---|".repeat(f.parameters.len())
    );
    for c in &f.candidates {
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} ± {:.1} | {:.1} ± {:.1} | {:.2} ± {:.2} | {:.2} |",
            c.stage,
            c.point
                .iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
                .join(" | "),
            c.row.speaking_time_error_mean,
            c.row.speaking_time_error_sd,
            c.row.word_count_error_mean,
            c.row.word_count_error_sd,
            c.row.communities_mean,
            c.row.communities_sd,
            c.loss
        );
    }
    let _ = writeln!(
        md,
        "\nChosen: {} (loss {:.2}).",
        f.parameters
            .iter()
            .zip(&f.best.point)
            .map(|(p, v)| format!("{p} = {v:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        f.best.loss
    );
    md
}

/// `cair <version>` and, when built from a git checkout, the commit.
pub fn software_version() -> String {
    let mut v = format!("cair {}", env!("CARGO_PKG_VERSION"));
    if let Ok(out) = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        && out.status.success()
    {
        let _ = write!(v, " (git {})", String::from_utf8_lossy(&out.stdout).trim());
    }
    v
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn write_experiment_json(
    args: &ExperimentArgs,
    params: &SimulationParams,
    reports: &[SessionReport],
    elapsed: Duration,
) -> anyhow::Result<()> {
    let sessions: Vec<_> = reports
        .iter()
        .map(|r| {
            json!({
                "session_id": r.session_id,
                "policy": r.policy,
                "seed": r.seed,
                "turns": r.turns.len(),
                "simulated_s": r.simulated_s,
                "participants": r.participants,
            })
        })
        .collect();
    let value = json!({
        "policies": args.policies.iter().map(|p| p.code()).collect::<Vec<_>>(),
        "groups": args.groups,
        "seed": args.seed,
        "participants": args.participants,
        "minutes": args.minutes,
        "paired": args.paired,
        "params": params,
        "sessions_wall_clock_s": elapsed.as_secs_f64(),
        "sessions": sessions,
    });
    let path = args.out.join("experiment.json");
    let mut text = serde_json::to_string_pretty(&value)?;
    text.push('\n');
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Prints what an experiment or an analysis wrote.
fn print_outputs(outputs: &study::Outputs) {
    println!("wrote {}", outputs.results_json.display());
    println!("wrote {}", outputs.table_md.display());
    for figure in &outputs.figures {
        println!("wrote {}", figure.display());
    }
    for skipped in &outputs.figures_skipped {
        println!("figure skipped: {skipped}");
    }
}

/// `cair experiment`.
pub fn experiment_command(args: &ExperimentArgs) -> anyhow::Result<()> {
    let runtime = tokio::runtime::Runtime::new()?;
    let outcome = runtime.block_on(run(args))?;
    print!("{}", outcome.analysis.table_markdown());
    println!();
    let turns: Vec<usize> = outcome.reports.iter().map(|r| r.turns.len()).collect();
    println!(
        "{} sessions, {}-{} turns each, simulated in {:.1} s ({:.1} s with the analysis)",
        turns.len(),
        turns.iter().min().unwrap_or(&0),
        turns.iter().max().unwrap_or(&0),
        outcome.sessions_elapsed.as_secs_f64(),
        outcome.elapsed.as_secs_f64()
    );
    println!("wrote {}", args.out.join("sessions").display());
    println!("wrote {}", args.out.join("experiment.json").display());
    print_outputs(&outcome.outputs);
    println!("wrote {}", outcome.report.display());
    if let Some(f) = &outcome.fit {
        println!(
            "fitted on {} N groups (fit seed {}): {} (loss {:.2}); wrote {}",
            f.groups,
            f.fit_seed,
            f.parameters
                .iter()
                .zip(&f.best.point)
                .map(|(p, v)| format!("{p} = {v:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            f.best.loss,
            args.out.join("fitted-params.json").display()
        );
    }
    Ok(())
}

/// `cair analyze`.
pub fn analyze_command(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let analysis = study::analyze_paths(&args.paths)?;
    print!("{}", analysis.table_markdown());
    if let Some(out) = &args.out {
        println!();
        let outputs = analysis.write_outputs(out)?;
        print_outputs(&outputs);
        let variants = crate::variants::compare(&analysis.logs)?;
        let ctx = study::ReportContext {
            title: "CAIR-rs: analysis of session logs".to_owned(),
            software: software_version(),
            command: command_line(),
            seed: None,
            parameters: vec![(
                "Inputs".to_owned(),
                json!(
                    args.paths
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                ),
            )],
            sections: vec![(
                "Community graph variants on these sessions".to_owned(),
                crate::variants::markdown(&variants),
            )],
        };
        let report = analysis.write_report(out, &ctx, &outputs.figures)?;
        println!("wrote {}", report.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_per_policy_unless_paired() {
        let a = session_seed(1, PolicyKind::Neutral, 0, false);
        let b = session_seed(1, PolicyKind::BalancingHard, 0, false);
        assert_ne!(a, b);
        assert_ne!(a, session_seed(1, PolicyKind::Neutral, 1, false));
        assert_eq!(
            session_seed(1, PolicyKind::Neutral, 3, true),
            session_seed(1, PolicyKind::CommunitySoft, 3, true)
        );
    }

    fn args(extra: &[&str]) -> ExperimentArgs {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            args: ExperimentArgs,
        }
        let argv = ["experiment", "--out", "unused"].iter().chain(extra);
        <Cli as clap::Parser>::try_parse_from(argv).unwrap().args
    }

    /// Absurd counts are refused naming the flag, before anything is built or started: they
    /// overflowed, exhausted memory or panicked in tokio's semaphore.
    #[test]
    fn absurd_counts_and_repeated_policies_are_refused() {
        check_args(&args(&[])).unwrap();
        let huge = u64::MAX.to_string();
        for (flag, value) in [
            ("--groups", huge.as_str()),
            ("--groups", "3000000000"),
            ("--jobs", huge.as_str()),
            ("--fit-candidates", huge.as_str()),
            ("--fit-rounds", huge.as_str()),
            ("--fit-groups", huge.as_str()),
            ("--minutes", "1e300"),
        ] {
            let e = check_args(&args(&[flag, value])).unwrap_err().to_string();
            assert!(e.contains(flag), "{flag} {value}: {e}");
        }
        let e = check_args(&args(&["--policies", "N,BH,N"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("N twice"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_params_file_is_refused_at_the_bound() {
        let e = read_params(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("more than"), "{e}");
    }

    #[test]
    fn earlier_logs_are_refused_or_removed() {
        let dir = std::env::temp_dir().join(format!("cair-experiment-prep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("old.jsonl"), "{}\n").unwrap();
        std::fs::write(dir.join("notes.txt"), "kept").unwrap();
        assert!(prepare_sessions_dir(&dir, false).is_err());
        prepare_sessions_dir(&dir, true).unwrap();
        assert!(!dir.join("old.jsonl").exists());
        assert!(dir.join("notes.txt").exists());
        prepare_sessions_dir(&dir, false).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
