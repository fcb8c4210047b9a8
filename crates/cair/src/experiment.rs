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
use policies::PolicyKind;
use serde_json::json;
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
    let mut old = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "jsonl") {
            old.push(path);
        }
    }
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

/// Runs the experiment and writes its outputs.
pub async fn run(args: &ExperimentArgs) -> anyhow::Result<ExperimentOutcome> {
    let started = Instant::now();
    if args.policies.is_empty() || args.groups == 0 {
        bail!("nothing to run: give at least one policy and one group");
    }
    if !(args.minutes.is_finite() && args.minutes > 0.0) {
        bail!("--minutes must be positive");
    }
    let params = match &args.params {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            SimulationParams::from_json(&text).with_context(|| format!("{}", path.display()))?
        }
        None => SimulationParams::default(),
    };
    let sessions_dir = args.out.join("sessions");
    prepare_sessions_dir(&sessions_dir, args.overwrite)?;
    std::fs::create_dir_all(&sessions_dir)
        .with_context(|| format!("creating {}", sessions_dir.display()))?;

    let system = system::start(SystemConfig {
        hub_port: 0,
        dialogue_manager_port: 0,
        plan_manager_port: 0,
        registration_port: 0,
        audio_recorder_port: 0,
        data_dir: args.out.clone(),
        session_logs: true,
        ..SystemConfig::default()
    })
    .await?;
    let hub_url = system.hub_url();

    let mut plan = Vec::new();
    for &policy in &args.policies {
        for group in 0..args.groups {
            let mut config = SessionConfig::new(
                hub_url.clone(),
                policy.code(),
                session_seed(args.seed, policy, group, args.paired),
            )
            .with_params(&params);
            config.participants = args.participants;
            config.duration_s = args.minutes * 60.0;
            config.validate()?;
            plan.push((policy, group, config));
        }
    }

    let bar = if args.quiet {
        ProgressBar::with_draw_target(Some(plan.len() as u64), ProgressDrawTarget::hidden())
    } else {
        ProgressBar::new(plan.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} sessions  {msg}",
        )
        .context("the progress bar's template")?,
    );
    bar.enable_steady_tick(Duration::from_millis(200));

    let permits = Arc::new(Semaphore::new(args.jobs.max(1)));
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
    bar.finish_and_clear();
    let sessions_elapsed = started.elapsed();
    system.shutdown().await?;
    if let Some(error) = failure {
        return Err(error);
    }
    let reports: Vec<SessionReport> = reports.into_iter().flatten().collect();

    // Exactly this run's logs, even if other files share the directory.
    let mut logs = Vec::with_capacity(reports.len());
    for report in &reports {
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
    let analysis = study::analyze_paths(&logs)?;
    let outputs = analysis.write_outputs(&args.out)?;
    write_experiment_json(args, &params, &reports, sessions_elapsed)?;
    Ok(ExperimentOutcome {
        reports,
        analysis,
        outputs,
        sessions_elapsed,
        elapsed: started.elapsed(),
    })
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
    Ok(())
}

/// `cair analyze`.
pub fn analyze_command(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let analysis = study::analyze_paths(&args.paths)?;
    print!("{}", analysis.table_markdown());
    if let Some(out) = &args.out {
        println!();
        print_outputs(&analysis.write_outputs(out)?);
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
