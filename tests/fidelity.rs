//! The paper's findings, in small: with the simulator fitted to the paper's N row alone
//! (`crates/simulator/data/fitted-n-row.json`, written by `cair experiment --fit --seed 1
//! --fit-groups 30 --policies N`; see `docs/research-fidelity.md`)
//! and the `paper` preset, on a seed neither the fit nor its evaluation used, a few short
//! sessions per policy already show what Table I shows. The bounds are loose (three
//! 8-minute sessions per policy); the full check is `cair experiment --fit` (see the
//! research notes).

use std::process::Command;

use serde_json::Value;

const FITTED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../simulator/data/fitted-n-row.json"
);

#[test]
fn the_fitted_groups_under_the_paper_preset_show_table_i_in_small() {
    let out = std::env::temp_dir().join(format!("cair-fidelity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(["experiment", "--policies", "N,BH,CH", "--groups", "3"])
        .args([
            "--seed",
            "21",
            "--minutes",
            "8",
            "--preset",
            "paper",
            "--quiet",
        ])
        .args(["--params", FITTED, "--out"])
        .arg(&out)
        .output()
        .expect("cair experiment runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    let results: Value = serde_json::from_str(&text).unwrap();
    let mean = |policy: &str, metric: &str| {
        results["policies"][policy][metric]["mean"]
            .as_f64()
            .unwrap_or_else(|| panic!("{policy} {metric}: {}", results["policies"]))
    };
    let n = mean("N", "communities");
    // Speakers mostly talking with the robot: about three communities under N...
    assert!(n >= 2.3, "N communities {n}");
    // ...fewer when the robot steers, by Balancing as by Community.
    for policy in ["BH", "CH"] {
        let c = mean(policy, "communities");
        assert!(c <= n - 0.4, "{policy} communities {c} vs N {n}");
    }
    // Balancing evens out the speaking time.
    let (n_time, bh_time) = (
        mean("N", "speaking_time_error"),
        mean("BH", "speaking_time_error"),
    );
    assert!(bh_time <= n_time / 2.0, "BH {bh_time} s vs N {n_time} s");
    // Under N the count starts at the number of speakers in most sessions.
    let mut apart = 0;
    let mut sessions = 0;
    for entry in std::fs::read_dir(out.join("sessions")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "jsonl") {
            continue; // the Hub's session key
        }
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let start: Value = serde_json::from_str(lines.next().unwrap()).unwrap();
        if start["policy"] != "N" {
            continue;
        }
        let first: Value = serde_json::from_str(lines.next().unwrap()).unwrap();
        sessions += 1;
        apart += usize::from(
            first["number_of_communities"] == start["speakers"].as_array().unwrap().len(),
        );
    }
    assert!(
        sessions == 3 && apart >= 2,
        "{apart} of {sessions} N sessions start apart"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
