//! Shapiro-Wilk and Mann-Whitney U against scipy 1.17.1 on `stats_scipy.json` of
//! `test_support::reference`.
//!
//! The path is `CAIR_STATS_REFERENCE` when set, else the repository's copy;
//! an unreadable reference fails the test rather than skipping it.

use serde_json::Value;
use study::stats::{MwuMethod, mann_whitney_u, shapiro_wilk};

fn reference() -> Value {
    test_support::reference::json("stats_scipy.json", "CAIR_STATS_REFERENCE").1
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array of numbers")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn num(case: &Value, key: &str) -> f64 {
    case[key]
        .as_f64()
        .unwrap_or_else(|| panic!("case without a numeric {key}: {case}"))
}

/// 1e-6 relative, or 1e-3 relative for p values below 1e-10.
fn close(got: f64, expected: f64, is_p: bool) -> bool {
    if expected != 0.0 {
        let rel = ((got - expected) / expected).abs();
        WORST.with(|w| w.set(w.get().max(rel)));
    }
    let tol = if is_p && expected.abs() < 1e-10 {
        1e-3
    } else {
        1e-6
    };
    if expected == 0.0 {
        return got.abs() < 1e-300;
    }
    ((got - expected) / expected).abs() <= tol
}

thread_local! {
    /// Largest relative deviation seen by this test thread, printed with `--nocapture`.
    static WORST: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

#[test]
fn shapiro_wilk_matches_scipy() {
    let reference = reference();
    let cases = reference["shapiro_wilk"]
        .as_array()
        .expect("shapiro_wilk cases");
    assert!(
        cases.len() >= 10,
        "too few Shapiro-Wilk cases: {}",
        cases.len()
    );
    let mut failures = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let x = floats(&case["x"]);
        let r = shapiro_wilk(&x).unwrap_or_else(|e| panic!("case {i} (n={}): {e}", x.len()));
        let (w, p) = (num(case, "W"), num(case, "p"));
        if !close(r.w, w, false) || !close(r.p, p, true) {
            failures.push(format!(
                "case {i} n={}: W {} vs {w}, p {:e} vs {p:e}",
                x.len(),
                r.w,
                r.p
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!(
        "Shapiro-Wilk: {} cases, largest relative deviation {:e}",
        cases.len(),
        WORST.with(std::cell::Cell::get)
    );
}

#[test]
fn mann_whitney_matches_scipy() {
    let reference = reference();
    let cases = reference["mann_whitney_u"]
        .as_array()
        .expect("mann_whitney_u cases");
    assert!(
        cases.len() >= 10,
        "too few Mann-Whitney cases: {}",
        cases.len()
    );
    let mut methods_seen = std::collections::BTreeSet::new();
    let mut failures = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        assert_eq!(case["alternative"], "two-sided", "case {i}");
        assert_eq!(case["use_continuity"], true, "case {i}");
        let method = match case["method"].as_str() {
            Some("exact") => MwuMethod::Exact,
            Some("asymptotic") => MwuMethod::Asymptotic,
            Some("auto") => MwuMethod::Auto,
            other => panic!("case {i}: unknown method {other:?}"),
        };
        let (x, y) = (floats(&case["x"]), floats(&case["y"]));
        let r = mann_whitney_u(&x, &y, method).unwrap_or_else(|e| panic!("case {i}: {e}"));
        methods_seen.insert(r.method.as_str());
        if method == MwuMethod::Exact {
            // scipy's "auto" chooses exact for these small samples without ties.
            let auto = mann_whitney_u(&x, &y, MwuMethod::Auto).unwrap();
            assert_eq!(
                (auto.method, auto.u, auto.p),
                (MwuMethod::Exact, r.u, r.p),
                "case {i} under auto"
            );
        }
        let (u, p) = (num(case, "U_x"), num(case, "p"));
        if !close(r.u, u, false) || !close(r.p, p, true) {
            failures.push(format!(
                "case {i} ({}x{}, {:?}): U {} vs {u}, p {:e} vs {p:e}",
                x.len(),
                y.len(),
                method,
                r.u,
                r.p
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!(
        "Mann-Whitney: {} cases, largest relative deviation {:e}",
        cases.len(),
        WORST.with(std::cell::Cell::get)
    );
    assert!(
        methods_seen.contains("exact") && methods_seen.contains("asymptotic"),
        "{methods_seen:?}"
    );
}
