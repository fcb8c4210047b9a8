//! The experiment end to end: `cair experiment` runs simulated groups through the real
//! Hub (short sessions), writes the session logs, results.json, table.md and the figures;
//! `cair analyze` reproduces the same analysis from the logs; and a simulated session is
//! reproducible from its seed, down to the Hub's log.

use std::path::{Path, PathBuf};
use std::process::Command;

use cair::system::SystemConfig;
use serde_json::Value;
use simulator::{SessionConfig, run_session};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "cair-experiment-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Equal JSON, numbers to 1e-9 relative.
fn assert_close(a: &Value, b: &Value) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1.0),
                "{x} vs {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(x, y)| assert_close(x, y));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
            x.iter().for_each(|(k, v)| assert_close(v, &y[k]));
        }
        _ => assert_eq!(a, b),
    }
}

fn jsonl_files(dir: &Path) -> Vec<PathBuf> {
    hub::session_log::log_files(dir).unwrap()
}

#[test]
fn a_small_experiment_runs_end_to_end_and_analyze_agrees() {
    let out = scratch("small");
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args([
            "experiment",
            "--policies",
            "N,BH,BS,CH,CS",
            "--groups",
            "3",
            "--seed",
            "5",
        ])
        .args(["--minutes", "2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("cair experiment runs");
    assert!(
        status.status.success(),
        "cair experiment failed: {}\n{}",
        String::from_utf8_lossy(&status.stderr),
        String::from_utf8_lossy(&status.stdout)
    );
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(stdout.contains("Table I"), "{stdout}");

    // One log per session, each with a session_start and turns.
    let logs = jsonl_files(&out.join("sessions"));
    assert_eq!(logs.len(), 15, "{logs:?}");
    for log in &logs {
        let text = std::fs::read_to_string(log).unwrap();
        let records: Vec<Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(records[0]["kind"], "session_start", "{}", log.display());
        assert_eq!(records[0]["simulated"], true);
        assert!(
            records.len() > 3,
            "{}: only {} records",
            log.display(),
            records.len()
        );
        assert!(records[1..].iter().all(|r| r["kind"] == "turn"));
    }

    let results = read_json(&out.join("results.json"));
    for key in [
        "aggregation",
        "policies",
        "tests",
        "shapiro_wilk",
        "skipped_tests",
        "sessions",
        "excluded_sessions",
    ] {
        assert!(results.get(key).is_some(), "results.json lacks {key}");
    }
    for policy in ["N", "BH", "BS", "CH", "CS"] {
        let summary = &results["policies"][policy];
        assert_eq!(summary["sessions"], 3, "{policy}: {summary}");
        for metric in [
            "speaking_time_error",
            "word_count_error",
            "communities",
            "turns",
        ] {
            assert!(
                summary[metric]["mean"].as_f64().is_some_and(f64::is_finite),
                "{policy} {metric}: {summary}"
            );
        }
    }
    // With 3 sessions per policy the Mann-Whitney tests of the paper run (a test whose
    // values are all equal, possible in 2-minute sessions, is listed as skipped).
    let run = results["tests"].as_array().unwrap().len();
    let skipped = results["skipped_tests"].as_array().unwrap().len();
    assert!(
        run > 0 && run + skipped >= 3 * 10,
        "{run} tests run, {skipped} skipped"
    );
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        table.contains("| Policy | N | BH | BS | CH | CS |"),
        "{table}"
    );
    let figures: Vec<PathBuf> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(
        figures
            .iter()
            .any(|p| p.extension().is_some_and(|e| e == "svg")),
        "{figures:?}"
    );
    assert!(
        figures
            .iter()
            .any(|p| p.extension().is_some_and(|e| e == "png")),
        "{figures:?}"
    );
    for figure in &figures {
        assert!(
            std::fs::metadata(figure).unwrap().len() > 100,
            "{} is empty",
            figure.display()
        );
    }
    let experiment = read_json(&out.join("experiment.json"));
    assert_eq!(experiment["sessions"].as_array().unwrap().len(), 15);

    // The report: Table I beside the paper's, every test, parameters, seed, version.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## Table I, beside the paper's",
        "| Average speaking time error (s) |",
        "40.0 ± 26.0",
        "| N vs BH | speaking_time_error |",
        "| CH vs CS | communities |",
        "## Shapiro-Wilk",
        "Policy parameters of the N, BH, BS, CH, CS sessions",
        "\"max_asks\": null",
        "- Seed: 5",
        concat!("cair ", env!("CARGO_PKG_VERSION")),
        "](figures/",
        "## Community graph variants on these sessions",
    ] {
        assert!(
            report.contains(needle),
            "report.md lacks {needle:?}:\n{report}"
        );
    }
    // Every session ran on the paper preset, and logged it with the Dialogue Manager's
    // communities: a partition of the registered speakers.
    for log in &logs {
        let records: Vec<Value> = std::fs::read_to_string(log)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let params = &records[0]["policy_params"];
        assert_eq!(params["max_asks"], Value::Null, "{}", log.display());
        assert_eq!(params["community_graph"]["self_transitions"], true);
        let mut speakers: Vec<&str> = records[0]["speakers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["profile_id"].as_str().unwrap())
            .collect();
        speakers.sort_unstable();
        for turn in &records[1..] {
            let communities = turn["communities"].as_array().unwrap();
            assert_eq!(turn["number_of_communities"], communities.len());
            let mut members: Vec<&str> = communities
                .iter()
                .flat_map(|c| c.as_array().unwrap().iter().map(|v| v.as_str().unwrap()))
                .collect();
            members.sort_unstable();
            assert_eq!(members, speakers, "{}", log.display());
        }
    }

    // A second run into the same directory is refused rather than mixed in.
    let again = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args([
            "experiment",
            "--groups",
            "1",
            "--minutes",
            "1",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--overwrite"));

    // `cair analyze` on the logs gives the same table.
    let analyzed = out.join("analyzed");
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .arg("analyze")
        .arg(out.join("sessions"))
        .arg("--out")
        .arg(&analyzed)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let reanalyzed = read_json(&analyzed.join("results.json"));
    // The same numbers, up to the order in which sessions are summed.
    assert_close(&reanalyzed["policies"], &results["policies"]);
    assert_close(&reanalyzed["tests"], &results["tests"]);
    assert!(analyzed.join("table.md").is_file());
    let report = std::fs::read_to_string(analyzed.join("report.md")).unwrap();
    assert!(
        report.contains("## Table I, beside the paper's"),
        "{report}"
    );
    assert!(report.contains("- Seed: none"), "{report}");

    // A path with no logs is an error, not an empty table.
    let empty = scratch("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .arg("analyze")
        .arg(&empty)
        .output()
        .unwrap();
    assert!(!status.status.success());
    std::fs::remove_dir_all(&empty).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

/// A log's records with the Hub's session id (a fresh UUID per session) removed.
fn without_session_id(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|line| {
            let mut record: Value = serde_json::from_str(line).unwrap();
            record.as_object_mut().unwrap().remove("session_id");
            record
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_simulated_session_is_reproducible_from_its_seed() {
    let data = scratch("repro");
    let system = cair::system::start(SystemConfig {
        session_logs: true,
        ..SystemConfig::on_free_ports(data.clone())
    })
    .await
    .unwrap();
    let config = |seed| SessionConfig {
        duration_s: 180.0,
        ..SessionConfig::new(system.hub_url(), "BS", seed)
    };
    let a = run_session(&config(42)).await.unwrap();
    let b = run_session(&config(42)).await.unwrap();
    let c = run_session(&config(43)).await.unwrap();
    system.shutdown().await.unwrap();

    assert!(a.turns.len() >= 5, "{} turns in 3 minutes", a.turns.len());
    assert_ne!(
        a.session_id, b.session_id,
        "the Hub gives every session its own id"
    );
    let strip = |mut r: simulator::SessionReport| {
        r.session_id = None;
        r
    };
    let (a_id, b_id) = (a.session_id.clone().unwrap(), b.session_id.clone().unwrap());
    assert_eq!(strip(a.clone()), strip(b), "same seed, same session");
    assert_ne!(strip(a.clone()), strip(c), "another seed, another session");

    // The Hub's logs agree too: same records but for the session id.
    let log = |id: &str| data.join("sessions").join(format!("{id}.jsonl"));
    let (la, lb) = (
        without_session_id(&log(&a_id)),
        without_session_id(&log(&b_id)),
    );
    assert_eq!(la.len(), a.turns.len() + 1);
    assert_eq!(la, lb);

    // The children hear whom the robot addressed (its name in the robot's words): the
    // person they think was named is the one the Hub logged as addressed.
    let mut named = 0;
    for (i, record) in la.iter().skip(1).enumerate() {
        let Some(next) = a.turns.get(i + 1) else {
            break;
        };
        let heard = next.addressed.map(|p| a.participants[p].profile_id.clone());
        let logged = record["addressed_speaker"].as_str().map(str::to_owned);
        assert_eq!(
            heard,
            logged,
            "turn {}: robot said {:?}",
            i + 1,
            a.turns[i].robot
        );
        named += usize::from(heard.is_some());
    }
    assert!(named > 0, "BS never addressed anyone");
    std::fs::remove_dir_all(&data).unwrap();
}

#[test]
fn the_fit_uses_the_n_row_alone_on_its_own_groups() {
    let out = scratch("fit");
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args([
            "experiment",
            "--policies",
            "N,BH",
            "--groups",
            "2",
            "--seed",
            "9",
        ])
        .args([
            "--fit",
            "--fit-groups",
            "2",
            "--fit-candidates",
            "2",
            "--fit-rounds",
            "1",
        ])
        .args(["--minutes", "1", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("cair experiment runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let fit = read_json(&out.join("fit.json"));
    let candidates = fit["candidates"].as_array().unwrap();
    // The prior, two hypercube points, then compass moves around the best of those.
    assert!(candidates.len() >= 3, "{fit}");
    assert_eq!(candidates[0]["stage"], "prior");
    let losses: Vec<f64> = candidates
        .iter()
        .map(|c| c["loss"].as_f64().unwrap())
        .collect();
    let best = fit["best"]["loss"].as_f64().unwrap();
    assert!(losses.iter().all(|&l| best <= l), "{losses:?} vs {best}");
    assert_eq!(fit["target"]["speaking_time_error_mean"], 40.0);
    // The fit ran Neutral sessions only, on seeds none of the experiment's sessions has.
    let fit_seed = fit["fit_seed"].as_u64().unwrap();
    let experiment = read_json(&out.join("experiment.json"));
    for session in experiment["sessions"].as_array().unwrap() {
        let seed = session["seed"].as_u64().unwrap();
        for group in 0..2 {
            let fitting = cair::experiment::session_seed(
                fit_seed,
                policies::PolicyKind::Neutral,
                group,
                false,
            );
            assert_ne!(seed, fitting);
        }
    }
    // The experiment ran on the fitted parameters, which `--params` reads back.
    let fitted = read_json(&out.join("fitted-params.json"));
    assert_eq!(experiment["params"], fitted);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## The fit"), "{report}");
    assert!(report.contains("fitted to the N row"), "{report}");

    let again = out.join("deployment");
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args([
            "experiment",
            "--policies",
            "BH",
            "--groups",
            "1",
            "--minutes",
            "1",
        ])
        .args(["--preset", "deployment", "--quiet", "--params"])
        .arg(out.join("fitted-params.json"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let log = &jsonl_files(&again.join("sessions"))[0];
    let start: Value = serde_json::from_str(
        std::fs::read_to_string(log)
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(start["policy_params"]["max_asks"], 3);
    std::fs::remove_dir_all(&out).unwrap();
}
