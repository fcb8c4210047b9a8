//! Replays a trace of the 2023 client's own statistics code and compares our statistics
//! with the client's after every turn, field by field (floats to 1e-12).
//!
//! The trace is `client_statistics_trace.json` of `test_support::reference`, or the file named by `CAIR_STATISTICS_TRACE`: any file of that format (`initial_statistics`,
//! then `turns[*]` with `client_sentence`, `prev_turn_last_speaker`, `statistics_after`).

use dialogue_state::{DialogueStatistics, StatisticsConfig, Turn};
use serde_json::Value;

const TOLERANCE: f64 = 1e-12;

fn load_trace() -> (String, Value) {
    let (path, trace) =
        test_support::reference::json("client_statistics_trace.json", "CAIR_STATISTICS_TRACE");
    (path.display().to_string(), trace)
}

/// The first difference between `ours` and `theirs`, as `path: ours vs theirs`.
fn first_difference(path: &str, ours: &Value, theirs: &Value) -> Option<String> {
    match (ours, theirs) {
        (Value::Object(a), Value::Object(b)) => {
            for key in b.keys() {
                if !a.contains_key(key) {
                    return Some(format!("{path}.{key}: missing in ours"));
                }
            }
            for (key, value) in a {
                let Some(other) = b.get(key) else {
                    return Some(format!("{path}.{key}: not in the trace (ours: {value})"));
                };
                if let Some(d) = first_difference(&format!("{path}.{key}"), value, other) {
                    return Some(d);
                }
            }
            None
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                return Some(format!("{path}: length {} vs {}", a.len(), b.len()));
            }
            a.iter()
                .zip(b)
                .enumerate()
                .find_map(|(i, (x, y))| first_difference(&format!("{path}[{i}]"), x, y))
        }
        (Value::Number(a), Value::Number(b)) => {
            // An integer and a float are different wire forms, even when equal in value.
            if a.is_f64() != b.is_f64() {
                return Some(format!("{path}: {a} vs {b} (integer vs float)"));
            }
            let (x, y) = (a.as_f64()?, b.as_f64()?);
            let close = if a.is_f64() {
                (x - y).abs() <= TOLERANCE
            } else {
                a == b
            };
            (!close).then(|| format!("{path}: {a} vs {b}"))
        }
        _ => (ours != theirs).then(|| format!("{path}: {ours} vs {theirs}")),
    }
}

#[test]
fn replaying_the_client_trace_gives_the_clients_statistics_after_every_turn() {
    let (path, trace) = load_trace();
    let initial = trace
        .get("initial_statistics")
        .unwrap_or_else(|| panic!("{path} has no initial_statistics"));
    let mut statistics = DialogueStatistics::from_value(initial.clone())
        .unwrap_or_else(|e| panic!("{path}: initial_statistics rejected: {e}"));
    let turns = trace
        .get("turns")
        .and_then(Value::as_array)
        .unwrap_or_else(|| panic!("{path} has no turns array"));
    assert!(!turns.is_empty(), "{path} has no turns");
    let config = StatisticsConfig::default();
    for (n, turn) in turns.iter().enumerate() {
        let field = |name: &str| {
            turn.get(name)
                .unwrap_or_else(|| panic!("{path}: turn {n} has no {name}"))
        };
        let xml = field("client_sentence")
            .as_str()
            .unwrap_or_else(|| panic!("{path}: turn {n}: client_sentence is not a string"));
        let prev = field("prev_turn_last_speaker")
            .as_str()
            .unwrap_or_else(|| panic!("{path}: turn {n}: prev_turn_last_speaker not a string"));
        let parsed =
            Turn::from_xml(xml).unwrap_or_else(|e| panic!("turn {n}: XML rejected: {e}\n{xml}"));
        statistics
            .update(&parsed, Some(prev), &config)
            .unwrap_or_else(|e| panic!("turn {n}: update failed: {e}"));
        let ours = serde_json::to_value(&statistics).expect("statistics serialise");
        if let Some(d) = first_difference("statistics", &ours, field("statistics_after")) {
            panic!("turn {n} (0-based) of {path}: first difference at {d}\nturn XML: {xml}");
        }
    }
}

#[test]
fn the_comparison_catches_a_difference_and_names_its_path() {
    let a = serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.25], "s": [1, 2]});
    let close = serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.25 + 1e-14], "s": [1, 2]});
    assert_eq!(first_difference("x", &a, &close), None);
    let cases = [
        (
            serde_json::json!({"m": [{"t": 1.0}], "p": [0.5, 0.25], "s": [1, 2]}),
            "x.m[0].t",
        ),
        (
            serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.26], "s": [1, 2]}),
            "x.p[1]",
        ),
        (
            serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.25], "s": [1, 2.0]}),
            "x.s[1]",
        ),
        (
            serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.25], "s": [1]}),
            "x.s",
        ),
        (
            serde_json::json!({"m": [{"t": "1.0"}], "p": [0.5, 0.25]}),
            "x.s",
        ),
    ];
    for (theirs, at) in cases {
        let d = first_difference("x", &a, &theirs).expect("a difference");
        assert!(d.starts_with(&format!("{at}:")), "{d} should be at {at}");
    }
}
