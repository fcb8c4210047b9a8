//! The analysis end to end: synthetic session logs written as JSON Lines, read back,
//! aggregated, tested, and written out (results.json, table.md, figures).

use std::path::{Path, PathBuf};

use serde_json::Value;
use study::log::{LogRecord, MAX_LINE_BYTES, SessionStart, Speaker, SpeakerAmount, TurnRecord};
use study::{Analysis, Metric, Policy, StudyError, analyze_paths};

const SPEAKERS: [&str; 4] = ["alice", "bob", "carol", "dave"];

/// A turn whose logged errors and community count are the given ones; the window totals
/// are made consistent with the speaking-time error.
fn turn(session: &str, n: u64, st_err: f64, wc_err: f64, communities: usize) -> TurnRecord {
    let window_totals: Vec<SpeakerAmount> = SPEAKERS
        .iter()
        .enumerate()
        .map(|(i, id)| SpeakerAmount {
            profile_id: (*id).to_owned(),
            speaking_time: 5.0 + st_err * i as f64 / 3.0 + n as f64,
            number_of_words: 10 + (wc_err * i as f64 / 3.0) as u64,
        })
        .collect();
    let groups: Vec<Vec<String>> = (0..communities)
        .map(|c| {
            SPEAKERS
                .iter()
                .skip(c)
                .step_by(communities)
                .map(|s| (*s).to_owned())
                .collect()
        })
        .collect();
    TurnRecord {
        session_id: session.to_owned(),
        turn: n,
        elapsed_s: Some(n as f64 * 15.0),
        pieces: vec![SpeakerAmount {
            profile_id: "bob".into(),
            speaking_time: 3.5,
            number_of_words: 9,
        }],
        window_totals,
        policy: "N".into(),
        addressed_speaker: Some("carol".into()),
        addressed_community: None,
        communities: groups,
        number_of_communities: communities,
        speaking_time_error: st_err,
        word_count_error: wc_err,
        topic: Some("sport".into()),
        robot_sentence: Some("Do you like football?".into()),
    }
}

/// Write one session: `turns` are (speaking-time error, word-count error, communities).
fn write_session(dir: &Path, id: &str, policy: Policy, turns: &[(f64, f64, usize)]) -> PathBuf {
    let start = SessionStart {
        session_id: id.to_owned(),
        policy,
        language: "en-US".into(),
        started_at: Some("2026-12-13T10:00:00Z".into()),
        speakers: SPEAKERS
            .iter()
            .map(|s| Speaker {
                profile_id: (*s).to_owned(),
                name: (*s != "dave").then(|| s.to_uppercase()),
            })
            .collect(),
        simulated: true,
        seed: Some(7),
        moving_window_s: 120.0,
        policy_params: None,
    };
    let mut text = LogRecord::SessionStart(start).to_json_line().unwrap();
    for (i, &(st, wc, c)) in turns.iter().enumerate() {
        let mut t = turn(id, i as u64 + 1, st, wc, c);
        t.policy = policy.code().to_owned();
        text.push_str(&LogRecord::Turn(t).to_json_line().unwrap());
    }
    let path = dir.join(format!("{id}.jsonl"));
    std::fs::write(&path, text).unwrap();
    path
}

/// N: session means 10, 20, 30 (speaking time), 5, 10, 15 (words), 3 communities always.
/// BS: 1, 2, 3 and 2, 4, 6, communities 1, 2, 3. CH: four sessions. BH: only two. CS: none.
fn study_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_session(d, "n1", Policy::N, &[(8.0, 4.0, 3), (12.0, 6.0, 3)]);
    write_session(d, "n2", Policy::N, &[(20.0, 10.0, 3)]);
    write_session(
        d,
        "n3",
        Policy::N,
        &[(25.0, 10.0, 3), (30.0, 15.0, 3), (35.0, 20.0, 3)],
    );
    let nested = d.join("day2");
    std::fs::create_dir(&nested).unwrap();
    write_session(&nested, "bs1", Policy::BS, &[(1.0, 2.0, 1)]);
    write_session(&nested, "bs2", Policy::BS, &[(2.0, 4.0, 2), (2.0, 4.0, 2)]);
    write_session(&nested, "bs3", Policy::BS, &[(3.0, 6.0, 3)]);
    for (i, v) in [4.0, 6.0, 9.0, 11.0].iter().enumerate() {
        write_session(
            d,
            &format!("ch{i}"),
            Policy::CH,
            &[(*v, v * 2.0, 2), (*v, v * 2.0, 1)],
        );
    }
    write_session(d, "bh1", Policy::BH, &[(3.0, 3.0, 2)]);
    write_session(d, "bh2", Policy::BH, &[(5.0, 5.0, 2)]);
    write_session(d, "empty", Policy::BH, &[]);
    std::fs::write(d.join("notes.txt"), "not a log, ignored in a directory").unwrap();
    dir
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn table_numbers_are_means_and_sample_sds_of_session_means() {
    let dir = study_dir();
    let a = analyze_paths(&[dir.path().to_owned()]).unwrap();
    let n = &a.policies[&Policy::N];
    assert_eq!(n.sessions, 3);
    assert!(
        close(n.speaking_time_error.mean.unwrap(), 20.0)
            && close(n.speaking_time_error.sd.unwrap(), 10.0)
    );
    assert!(
        close(n.word_count_error.mean.unwrap(), 10.0) && close(n.word_count_error.sd.unwrap(), 5.0)
    );
    assert!(close(n.communities.mean.unwrap(), 3.0) && close(n.communities.sd.unwrap(), 0.0));
    assert!(close(n.turns.mean.unwrap(), 2.0) && close(n.turns.sd.unwrap(), 1.0));
    let bs = &a.policies[&Policy::BS];
    assert!(
        close(bs.speaking_time_error.mean.unwrap(), 2.0)
            && close(bs.speaking_time_error.sd.unwrap(), 1.0)
    );
    assert!(close(bs.communities.mean.unwrap(), 2.0) && close(bs.communities.sd.unwrap(), 1.0));
    let ch = &a.policies[&Policy::CH];
    assert_eq!(ch.sessions, 4);
    assert!(close(ch.speaking_time_error.mean.unwrap(), 7.5));
    assert!(close(ch.communities.mean.unwrap(), 1.5) && close(ch.communities.sd.unwrap(), 0.0));
    // The session without turns is excluded, not counted as a BH session.
    assert_eq!(a.policies[&Policy::BH].sessions, 2);
    assert_eq!(a.excluded_sessions.len(), 1);
    assert_eq!(a.excluded_sessions[0].session_id, "empty");
    assert!(!a.policies.contains_key(&Policy::CS));
    assert_eq!(a.sessions.len(), 3 + 3 + 4 + 2);
}

#[test]
fn tests_are_run_or_skipped_with_a_reason() {
    let dir = study_dir();
    let a = analyze_paths(&[dir.path().to_owned()]).unwrap();
    // N (10, 20, 30) against BS (1, 2, 3): complete separation, exact p = 2 / C(6, 3).
    let t = a
        .test(Metric::SpeakingTimeError, Policy::N, Policy::BS)
        .unwrap();
    assert_eq!((t.u, t.method, t.n_a, t.n_b), (9.0, "exact", 3, 3));
    assert!(close(t.p, 0.1));
    let t = a
        .test(Metric::SpeakingTimeError, Policy::BS, Policy::CH)
        .unwrap();
    assert_eq!(t.u, 0.0);
    assert!(close(t.p, 2.0 / 35.0));
    // Ties (all N sessions have 3 communities) switch to the asymptotic method.
    assert_eq!(
        a.test(Metric::Communities, Policy::N, Policy::CH)
            .unwrap()
            .method,
        "asymptotic"
    );
    // BH has 2 sessions and CS none: every test involving them is skipped, with the reason.
    for (x, y) in [
        (Policy::N, Policy::BH),
        (Policy::BH, Policy::BS),
        (Policy::CH, Policy::CS),
    ] {
        assert!(a.test(Metric::WordCountError, x, y).is_none());
    }
    let skipped = a
        .skipped_tests
        .iter()
        .find(|s| {
            s.test == "mann_whitney_u"
                && s.policies == [Policy::N, Policy::BH]
                && s.metric == Metric::SpeakingTimeError
        })
        .unwrap();
    assert_eq!(skipped.reason, "BH has 2 session(s), at least 3 are needed");
    assert!(a.skipped_tests.iter().any(|s| s.test == "shapiro_wilk"
        && s.policies == [Policy::CS]
        && s.reason.contains("0 session")));
    // 10 comparisons x 3 metrics; 7 of the pairs involve BH or CS, leaving N-BS, N-CH, BS-CH.
    assert_eq!(a.tests.len(), 3 * 3);
    assert_eq!(
        a.skipped_tests
            .iter()
            .filter(|s| s.test == "mann_whitney_u")
            .count(),
        7 * 3
    );
    // Shapiro-Wilk: N's speaking-time means are evenly spaced (W = 1), its communities constant.
    let sw = a
        .shapiro_wilk
        .iter()
        .find(|s| s.policy == Policy::N && s.metric == Metric::SpeakingTimeError)
        .unwrap();
    assert!(close(sw.w, 1.0) && close(sw.p, 1.0) && sw.n == 3);
    assert!(a.skipped_tests.iter().any(|s| s.test == "shapiro_wilk"
        && s.policies == [Policy::N]
        && s.metric == Metric::Communities
        && s.reason == "all session values are equal"));
}

#[test]
fn outputs_are_written() {
    let dir = study_dir();
    let a = analyze_paths(&[dir.path().to_owned()]).unwrap();
    let out = tempfile::tempdir().unwrap();
    let target = out.path().join("analysis");
    let written = a.write_outputs(&target).unwrap();

    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(&written.results_json).unwrap()).unwrap();
    assert_eq!(results["policies"]["N"]["sessions"], 3);
    assert_eq!(
        results["policies"]["N"]["speaking_time_error"]["mean"],
        20.0
    );
    assert_eq!(
        results["policies"]["BS"]["turns"]["mean"].as_f64(),
        Some(4.0 / 3.0)
    );
    let first = &results["tests"][0];
    for key in ["metric", "a", "b", "U", "p"] {
        assert!(!first[key].is_null(), "tests entry without {key}: {first}");
    }
    assert_eq!(results["shapiro_wilk"][0]["policy"], "N");
    assert!(results["shapiro_wilk"][0]["W"].is_number());

    let table = std::fs::read_to_string(&written.table_md).unwrap();
    assert!(table.contains("| Policy | N | BH | BS | CH |"), "{table}");
    assert!(
        table.contains(
            "| Average speaking time error (s) | 20.0 ± 10.0 | 4.0 ± 1.4 | 2.0 ± 1.0 | 7.5 ± 3.1 |"
        ),
        "{table}"
    );
    assert!(table.contains("| N vs BS | 0.100 (U = 9)"), "{table}");
    assert!(table.contains("BH has 2 session(s)"), "{table}");

    #[cfg(feature = "figures")]
    {
        let names: Vec<String> = written
            .figures
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        for stem in [
            "speaking_time_N",
            "speaking_time_BS",
            "communities_N",
            "communities_CH",
            "boxplot_speaking_time_error",
            "boxplot_word_count_error",
            "boxplot_communities",
        ] {
            for ext in ["svg", "png"] {
                let name = format!("{stem}.{ext}");
                assert!(names.contains(&name), "{name} not in {names:?}");
                let bytes = std::fs::read(target.join("figures").join(&name)).unwrap();
                assert!(bytes.len() > 1000, "{name} is only {} bytes", bytes.len());
                if ext == "png" {
                    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
                } else {
                    let text = String::from_utf8(bytes).unwrap();
                    let axis = if stem.starts_with("boxplot") {
                        "Policy"
                    } else {
                        "Turn"
                    };
                    assert!(
                        text.contains("<svg") && text.contains(axis),
                        "{name} lacks <svg or {axis}"
                    );
                }
            }
        }
        // The example N session for Fig. 3 is the one closest to the policy mean (n2, 20 s).
        let svg = std::fs::read_to_string(target.join("figures/speaking_time_N.svg")).unwrap();
        assert!(svg.contains("session n2"), "Fig. 3 should show session n2");
        assert!(
            svg.contains("ALICE") && svg.contains("dave"),
            "legend names"
        );
        assert!(
            written.figures_skipped.is_empty(),
            "{:?}",
            written.figures_skipped
        );
    }
}

#[test]
fn a_log_file_can_be_named_directly_and_sessions_are_not_counted_twice() {
    let dir = study_dir();
    let file = dir.path().join("n1.jsonl");
    let a = analyze_paths(std::slice::from_ref(&file)).unwrap();
    assert_eq!(a.sessions.len(), 1);
    assert!(
        a.skipped_tests
            .iter()
            .all(|s| s.reason.contains("session(s)"))
    );
    let err = analyze_paths(&[dir.path().to_owned(), file.clone()]).unwrap_err();
    assert!(
        matches!(&err, StudyError::DuplicateSession { session_id, .. } if session_id == "n1"),
        "{err}"
    );
}

#[test]
fn analysis_from_logs_in_memory() {
    let dir = study_dir();
    let logs = study::log::read_log_file(&dir.path().join("n3.jsonl")).unwrap();
    assert_eq!(logs.len(), 1);
    assert_eq!(logs[0].turns.len(), 3);
    assert_eq!(logs[0].display_name("alice"), "ALICE");
    assert_eq!(logs[0].display_name("dave"), "dave");
    let a = Analysis::from_logs(logs).unwrap();
    assert!(close(a.sessions[0].speaking_time_error, 30.0));
    assert!(matches!(
        Analysis::from_logs(Vec::new()),
        Err(StudyError::NoSessions { .. })
    ));
}

mod malformed {
    use super::*;

    const START: &str = r#"{"kind":"session_start","session_id":"s","policy":"BS","language":"en-US","started_at":null,"speakers":[{"profile_id":"a","name":null},{"profile_id":"b","name":"Bea"}],"simulated":false,"seed":null,"moving_window_s":60.0}"#;

    fn turn_line(n: u64) -> String {
        format!(
            r#"{{"kind":"turn","session_id":"s","turn":{n},"elapsed_s":null,"pieces":[{{"profile_id":"a","speaking_time":2.0,"number_of_words":4}}],"window_totals":[{{"profile_id":"a","speaking_time":2.0,"number_of_words":4}},{{"profile_id":"b","speaking_time":0.0,"number_of_words":0}}],"policy":"BS","addressed_speaker":"b","addressed_community":null,"communities":[["a"],["b"]],"number_of_communities":2,"speaking_time_error":2.0,"word_count_error":4.0,"topic":null,"robot_sentence":null}}"#
        )
    }

    /// Analyse a one-file log made of `lines`; returns the error's text.
    fn error_of(lines: &[String]) -> (String, StudyError) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.jsonl");
        std::fs::write(&path, lines.join("\n")).unwrap();
        let err = analyze_paths(std::slice::from_ref(&path)).unwrap_err();
        (path.display().to_string(), err)
    }

    fn assert_line(lines: &[String], line: usize, needle: &str) {
        let (path, err) = error_of(lines);
        let text = err.to_string();
        assert!(
            matches!(err, StudyError::Malformed { line: l, .. } if l == line),
            "{text}"
        );
        assert!(text.starts_with(&format!("{path}:{line}: ")), "{text}");
        assert!(text.contains(needle), "{text} does not mention {needle:?}");
    }

    /// One bad file among good ones is skipped (reported on stderr); the rest is analysed.
    #[test]
    fn a_bad_file_is_skipped_and_the_rest_analysed() {
        let dir = tempfile::tempdir().unwrap();
        let good = [START.to_owned(), turn_line(1), turn_line(2)].join("\n");
        std::fs::write(dir.path().join("a-good.jsonl"), good).unwrap();
        std::fs::write(dir.path().join("b-bad.jsonl"), "{not json\n").unwrap();
        let analysis = analyze_paths(&[dir.path().to_owned()]);
        assert!(analysis.is_ok(), "{:?}", analysis.err());
    }

    /// The Hub stopped while writing its last record: the turns before it are kept. The same
    /// cut line with more after it is damage, and the file is refused naming it.
    #[test]
    fn a_cut_off_last_line_loses_only_itself() {
        let cut: String = turn_line(3).chars().take(120).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cut.jsonl");
        let text = [START.to_owned(), turn_line(1), turn_line(2), cut.clone()].join("\n");
        std::fs::write(&path, text).unwrap();
        let logs = study::log::read_log_file(&path).unwrap();
        assert_eq!(logs[0].turns.len(), 2);
        assert_line(
            &[START.to_owned(), turn_line(1), cut, turn_line(2)],
            3,
            "not JSON",
        );
    }

    #[test]
    fn unknown_kinds_and_fields_are_ignored() {
        let extra = turn_line(2).replace(r#""topic":null"#, r#""topic":null,"new_field":[1,2]"#);
        let lines = [
            START.to_owned(),
            r#"{"kind":"heartbeat","t":3}"#.to_owned(),
            turn_line(1),
            extra,
            String::new(),
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ok.jsonl");
        std::fs::write(&path, lines.join("\n")).unwrap();
        let logs = study::log::read_log_file(&path).unwrap();
        assert_eq!(logs[0].turns.len(), 2);
        assert_eq!(logs[0].start.policy, Policy::BS);
        assert_eq!(logs[0].display_name("b"), "Bea");
    }

    #[test]
    fn bad_lines_name_file_and_line() {
        assert_line(
            &[START.to_owned(), turn_line(1), "{not json".to_owned()],
            3,
            "not JSON",
        );
        assert_line(
            &[START.to_owned(), turn_line(1).replace(r#""turn":1,"#, "")],
            2,
            "missing field `turn`",
        );
        assert_line(&[turn_line(1)], 1, "before any session_start");
        assert_line(
            &[START.to_owned(), r#"{"turn":1}"#.to_owned()],
            2,
            "without a \"kind\"",
        );
        assert_line(
            &[START.to_owned(), turn_line(1), turn_line(1)],
            3,
            "does not follow turn 1",
        );
        assert_line(
            &[
                START.to_owned(),
                turn_line(1).replace(
                    r#""number_of_communities":2"#,
                    r#""number_of_communities":3"#,
                ),
            ],
            2,
            "3 but 2",
        );
        assert_line(
            &[START.replace(r#""policy":"BS""#, r#""policy":"XX""#)],
            1,
            "unknown variant `XX`",
        );
        assert_line(
            &[START.replace(r#""started_at":null"#, r#""started_at":"yesterday""#)],
            1,
            "RFC 3339",
        );
        assert_line(&[START.replace("60.0", "0.0")], 1, "moving_window_s");
        assert_line(
            &[
                START.to_owned(),
                turn_line(1).replace(r#""session_id":"s""#, r#""session_id":"t""#),
            ],
            2,
            "inside the log of session",
        );
        assert_line(
            &[
                START.to_owned(),
                turn_line(1).replace(
                    r#""speaking_time_error":2.0"#,
                    r#""speaking_time_error":-1"#,
                ),
            ],
            2,
            "negative",
        );
        assert_line(
            &[
                START.to_owned(),
                turn_line(1).replace(
                    r#""number_of_words":4}],"window"#,
                    r#""number_of_words":-4}],"window"#,
                ),
            ],
            2,
            "invalid turn record",
        );
        assert_line(&["[1, 2]".to_owned()], 1, "without a \"kind\"");
        assert_line(&[String::new()], 0, "no session_start");
    }

    /// A directory with a symbolic link back up the tree, a FIFO and a dangling link named
    /// `.jsonl`: searched once, without blocking on the FIFO, the good session analysed.
    #[cfg(unix)]
    #[test]
    fn links_loops_and_fifos_in_a_directory_are_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let good = [START.to_owned(), turn_line(1)].join("\n");
        std::fs::write(dir.path().join("a-good.jsonl"), good).unwrap();
        std::os::unix::fs::symlink(dir.path(), dir.path().join("loop")).unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        std::os::unix::fs::symlink("..", dir.path().join("sub/up")).unwrap();
        std::os::unix::fs::symlink("/nonexistent/x", dir.path().join("dangling.jsonl")).unwrap();
        let fifo = dir.path().join("pipe.jsonl");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo");
        let root = dir.path().to_owned();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(analyze_paths(&[root]).map(|a| a.sessions.len()));
        });
        let analysed = rx
            .recv_timeout(std::time::Duration::from_secs(20))
            .expect("the analysis did not end");
        // `loop` and `sub/up` lead back to the directory, which is not searched again (its
        // session would be a duplicate, and the walk would not end).
        assert_eq!(analysed.unwrap(), 1);
    }

    #[test]
    fn an_overlong_line_or_bad_utf8_names_its_line() {
        let long = format!(
            "{{\"kind\":\"x\",\"pad\":\"{}\"}}",
            "a".repeat(MAX_LINE_BYTES)
        );
        assert_line(&[START.to_owned(), long], 2, "longer than");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.jsonl");
        let mut bytes = format!("{START}\n").into_bytes();
        bytes.extend(b"{\"kind\":\"turn\xff\"}\n");
        std::fs::write(&path, bytes).unwrap();
        let err = analyze_paths(std::slice::from_ref(&path)).unwrap_err();
        assert!(
            matches!(err, StudyError::Malformed { line: 2, .. })
                && err.to_string().contains("UTF-8"),
            "{err}"
        );
    }

    #[test]
    fn missing_paths_and_empty_directories() {
        let err = analyze_paths(&[PathBuf::from("/nonexistent/study/logs")]).unwrap_err();
        assert!(
            matches!(err, StudyError::Io { .. })
                && err.to_string().contains("/nonexistent/study/logs"),
            "{err}"
        );
        let dir = tempfile::tempdir().unwrap();
        let err = analyze_paths(&[dir.path().to_owned()]).unwrap_err();
        assert!(matches!(err, StudyError::NoSessions { .. }), "{err}");
    }
}

/// Six sessions per policy (so that a Mann-Whitney test of complete separation reaches
/// p = 2 / C(12, 6) = 0.002): N about 3.3 communities from four, 30-35 s; the steering
/// policies about 2 communities; Balancing 5 s; hard and soft interleaved.
fn findings_dir(bh_communities: usize, with_cs: bool) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for i in 0..6 {
        let x = i as f64;
        let n = 30.0 + x;
        write_session(
            d,
            &format!("n{i}"),
            Policy::N,
            &[(n, 50.0 + x, 4), (n, 50.0 + x, 3), (n, 50.0 + x, 3)],
        );
        let bh = 5.0 + 0.2 * x;
        write_session(
            d,
            &format!("bh{i}"),
            Policy::BH,
            &[(bh, 9.0 + x, bh_communities), (bh, 9.0 + x, 2)],
        );
        let bs = 5.1 + 0.2 * x;
        write_session(
            d,
            &format!("bs{i}"),
            Policy::BS,
            &[(bs, 9.5 + x, 2), (bs, 9.5 + x, 2 + i % 2)],
        );
        let ch = 15.0 + x;
        write_session(
            d,
            &format!("ch{i}"),
            Policy::CH,
            &[(ch, 30.0 + x, 2), (ch, 30.0 + x, 1 + i % 2)],
        );
        if with_cs {
            let cs = 15.5 + x;
            write_session(
                d,
                &format!("cs{i}"),
                Policy::CS,
                &[(cs, 30.5 + x, 2), (cs, 30.5 + x, 2 - i % 2)],
            );
        }
    }
    dir
}

#[test]
fn the_papers_findings_are_checked_with_their_margins() {
    let met = |dir: &tempfile::TempDir| {
        let a = analyze_paths(&[dir.path().to_owned()]).unwrap();
        study::check_findings(&a)
    };
    let all = met(&findings_dir(2, true));
    assert_eq!(all.len(), 11);
    for c in &all {
        assert_eq!(c.met, Some(true), "{c:?}");
    }
    let starts = &all[1];
    assert_eq!(starts.ours, "6 of 6", "{starts:?}");
    assert!(
        all[2].ours.starts_with("1.333 below (N 3.33, BH 2.00)"),
        "{:?}",
        all[2]
    );

    // BH staying at four communities in its first turns: a drop of 0.33, not 0.7, and
    // now BH differs from BS.
    let weak = met(&findings_dir(4, true));
    let unmet: Vec<&str> = weak
        .iter()
        .filter(|c| c.met == Some(false))
        .map(|c| c.finding.as_str())
        .collect();
    assert_eq!(unmet.len(), 2, "{unmet:?}");
    assert!(
        unmet[0].starts_with("BH communities at least 0.7 below N"),
        "{unmet:?}"
    );
    assert!(unmet[1].starts_with("BH and BS do not differ"), "{unmet:?}");

    // No CS sessions: its checks cannot be made, the others still are.
    let partial = met(&findings_dir(2, false));
    let open: Vec<&str> = partial
        .iter()
        .filter(|c| c.met.is_none())
        .map(|c| c.finding.as_str())
        .collect();
    assert_eq!(open.len(), 2, "{open:?}");
    assert!(open.iter().all(|f| f.contains("CS")), "{open:?}");
    assert_eq!(partial.iter().filter(|c| c.met == Some(true)).count(), 9);

    // results.json and the report carry them.
    let a = analyze_paths(&[findings_dir(4, true).path().to_owned()]).unwrap();
    let results: Value = serde_json::from_str(&a.results_json().unwrap()).unwrap();
    let listed = results["findings"].as_array().unwrap();
    assert_eq!(listed.len(), 11);
    assert_eq!(listed.iter().filter(|c| c["met"] == false).count(), 2);
    assert!(
        listed[2]["ours"]
            .as_str()
            .unwrap()
            .contains("below (N 3.33")
    );
    let md = a.report_markdown(&study::ReportContext::default(), &[], Path::new("."));
    assert!(md.contains("## The paper's findings, checked"), "{md}");
    assert!(md.contains("9 of 11 checks met, 2 not met"), "{md}");
}
