//! Property tests: the statistics' invariants under arbitrary turns and registrations,
//! the XML round trip, and no panic on malformed input.

use dialogue_state::{
    DialogueStatistics, GENERIC_SPEAKER, MAX_PIECE_CHARS, Piece, StatisticsConfig, Turn,
};
use proptest::prelude::*;
use serde_json::{Value, json};

/// A piece as indices: speaker index (taken modulo the mapping's size), milliseconds, words.
type RawPiece = (usize, u32, u8);

fn raw_turns() -> impl Strategy<Value = Vec<Vec<RawPiece>>> {
    prop::collection::vec(
        prop::collection::vec((0usize..8, 0u32..60_000, 0u8..12), 1..5),
        1..40,
    )
}

fn to_turn(statistics: &DialogueStatistics, raw: &[RawPiece]) -> Turn {
    let n = statistics.mapping_index_speaker.len();
    Turn {
        pieces: raw
            .iter()
            .map(|&(speaker, ms, words)| {
                let id = statistics.mapping_index_speaker[speaker % n].clone();
                // Milliseconds written as the recorder does, e.g. "2.051".
                let time = format!("{}.{:03}", ms / 1000, ms % 1000);
                Piece::new(id, vec!["w"; words as usize].join(" "), time)
            })
            .collect(),
    }
}

fn ids(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("speaker-{i}")).collect()
}

fn seconds(s: &DialogueStatistics) -> Vec<f64> {
    s.moving_window
        .iter()
        .map(|e| e.speaking_time.seconds().expect("valid window time"))
        .collect()
}

#[derive(Debug, Clone)]
enum Op {
    Turn(Vec<RawPiece>),
    Register,
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    prop::collection::vec(
        prop_oneof![
            4 => prop::collection::vec((0usize..12, 0u32..20_000, 0u8..5), 1..4).prop_map(Op::Turn),
            1 => Just(Op::Register),
        ],
        0..40,
    )
}

/// Text the XML can carry: no control characters.
fn text() -> impl Strategy<Value = String> {
    "\\PC{0,80}"
}

/// An arbitrary JSON value, a few levels deep.
fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<f64>()
            .prop_map(|f| serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)),
        prop_oneof![Just(GENERIC_SPEAKER.to_owned()), "[a-z0-9.-]{0,6}"].prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::from),
            prop::collection::btree_map(
                prop_oneof![
                    Just("profile_id".to_owned()),
                    Just("speaking_time".to_owned()),
                    Just("number_of_words".to_owned()),
                    "[a-z_]{1,8}"
                ],
                inner,
                0..5
            )
            .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Valid statistics with some fields replaced by arbitrary JSON: close enough to the real
/// shape that deserialisation often succeeds and validation has work to do.
fn statistics_like() -> impl Strategy<Value = Value> {
    let fields = [
        "mapping_index_speaker",
        "same_turn",
        "successive_turn",
        "average_topic_distance",
        "speakers_turns",
        "a_priori_prob",
        "moving_window",
        "latest_turns",
    ];
    (
        0usize..5,
        prop::collection::vec((0usize..fields.len(), json_value()), 0..3),
        prop::collection::vec((0usize..fields.len(), 0usize..4), 0..3),
    )
        .prop_map(move |(n, replaced, resized)| {
            let mut s = serde_json::to_value(DialogueStatistics::new(&ids(n)).expect("ids"))
                .expect("serialises");
            s["moving_window"] =
                json!([{"profile_id": "speaker-1", "speaking_time": "1.5", "number_of_words": 2}]);
            s["latest_turns"] = json!(["speaker-1", GENERIC_SPEAKER]);
            for (field, len) in resized {
                if let Some(list) = s[fields[field]].as_array_mut() {
                    let fill = list.first().cloned().unwrap_or(Value::from(0));
                    list.resize(len, fill);
                }
            }
            for (field, value) in replaced {
                s[fields[field]] = value;
            }
            s
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The client's rule bounds the window without its oldest entry by M, and the window
    /// is always the latest registered speakers' pieces, in order.
    #[test]
    fn the_window_holds_what_the_eviction_rule_allows(
        turns in raw_turns(),
        speakers in 1usize..6,
        bound_ms in 0u32..120_000,
    ) {
        let mut s = DialogueStatistics::new(&ids(speakers)).expect("ids");
        let config = StatisticsConfig { moving_window_s: f64::from(bound_ms) / 1000.0, ..Default::default() };
        let mut registered_pieces: Vec<(String, String)> = Vec::new();
        for raw in &turns {
            let turn = to_turn(&s, raw);
            s.update(&turn, None, &config).expect("valid turn");
            registered_pieces.extend(
                turn.pieces.iter()
                    .filter(|p| p.profile_id != GENERIC_SPEAKER)
                    .map(|p| (p.profile_id.clone(), p.speaking_time.clone())),
            );
            let window = seconds(&s);
            let total: f64 = window.iter().sum();
            if window.len() > 1 {
                prop_assert!(total - window[0] <= config.moving_window_s + 1e-9,
                    "window {window:?} exceeds M = {} beyond its oldest entry", config.moving_window_s);
            }
            // The oldest entry stays only when dropping it was not required.
            let entries: Vec<(String, String)> = s.moving_window.iter()
                .map(|e| (e.profile_id.clone(), serde_json::to_value(&e.speaking_time)
                    .ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()))
                .collect();
            prop_assert_eq!(&entries[..], &registered_pieces[registered_pieces.len() - entries.len()..]);
            prop_assert!(s.moving_window.iter().all(|e| e.profile_id != GENERIC_SPEAKER));
        }
    }

    /// Sizes follow the mapping after any mix of updates and registrations, and
    /// `a_priori_prob` is a distribution once anyone spoke.
    #[test]
    fn sizes_follow_the_mapping_and_a_priori_prob_sums_to_one(ops in ops(), speakers in 0usize..4) {
        let mut s = DialogueStatistics::new(&ids(speakers)).expect("ids");
        let mut next_id = speakers + 1;
        let config = StatisticsConfig::default();
        let mut prev: Option<String> = None;
        for op in &ops {
            match op {
                Op::Turn(raw) => {
                    let turn = to_turn(&s, raw);
                    s.update(&turn, prev.as_deref(), &config).expect("valid turn");
                    prev = turn.last_speaker().map(str::to_owned);
                }
                Op::Register => {
                    s.add_speaker(&format!("speaker-{next_id}")).expect("new id");
                    next_id += 1;
                }
            }
            prop_assert_eq!(s.validate(), Ok(()));
            let n = s.mapping_index_speaker.len();
            for m in [&s.same_turn, &s.successive_turn] {
                prop_assert_eq!(m.len(), n);
                prop_assert!(m.iter().all(|row| row.len() == n));
            }
            prop_assert_eq!(s.average_topic_distance.len(), n);
            prop_assert!(s.average_topic_distance.iter().all(|row| row.len() == n));
            prop_assert_eq!(s.speakers_turns.len(), n);
            prop_assert_eq!(s.a_priori_prob.len(), n);
            prop_assert!(s.latest_turns.len() <= config.community_turns + 1);
            let spoken: u64 = s.speakers_turns.iter().sum();
            let sum: f64 = s.a_priori_prob.iter().sum();
            if spoken > 0 {
                prop_assert!((sum - 1.0).abs() < 1e-9, "a_priori_prob sums to {sum}");
            } else {
                prop_assert_eq!(sum, 0.0);
            }
        }
    }

    /// Whatever Unicode text and ids a turn carries, writing and parsing it gives it back
    /// (the parser trims the text, so surrounding whitespace is the one thing not kept).
    #[test]
    fn xml_write_then_parse_gives_the_turn_back(
        pieces in prop::collection::vec(("\\PC{0,12}", text(), 0u32..1_000_000), 1..6),
    ) {
        let turn = Turn {
            pieces: pieces.iter().map(|(id, text, ms)| {
                let id = if id.trim().is_empty() { format!("x{id}") } else { id.clone() };
                Piece::new(id, text.trim(), format!("{}.{:03}", ms / 1000, ms % 1000))
            }).collect(),
        };
        let xml = turn.to_xml();
        prop_assert_eq!(Turn::from_xml(&xml), Ok(turn), "{}", xml);
    }

    /// Merging leaves no two consecutive pieces of one speaker and keeps the words and
    /// the total time (exactly, as decimals of milliseconds).
    #[test]
    fn merging_keeps_words_and_time(raw in prop::collection::vec((0usize..3, 0u32..20_000, 0u8..6), 0..10)) {
        let s = DialogueStatistics::new(&ids(2)).expect("ids");
        let turn = to_turn(&s, &raw);
        let merged = turn.merge_consecutive().expect("valid times");
        prop_assert!(merged.pieces.windows(2).all(|w| w[0].profile_id != w[1].profile_id));
        let words = |t: &Turn| t.pieces.iter().map(Piece::number_of_words).sum::<u64>();
        prop_assert_eq!(words(&merged), words(&turn));
        let ms: u32 = raw.iter().map(|r| r.1).sum();
        let total_ms: u64 = merged.pieces.iter().map(|p| {
            let (int, frac) = p.speaking_time.split_once('.').expect("decimal");
            int.parse::<u64>().expect("int") * 1000 + frac.parse::<u64>().expect("frac")
        }).sum();
        prop_assert_eq!(total_ms, u64::from(ms));
        prop_assert!(merged.pieces.iter().all(|p| p.text.chars().count() <= MAX_PIECE_CHARS));
    }

    /// Arbitrary strings, and strings made of the turn's own markup, never panic the parser.
    #[test]
    fn from_xml_never_panics(
        junk in ".{0,200}",
        parts in prop::collection::vec(prop_oneof![
            Just("<response>"), Just("</response>"), Just("<profile_id value=\"a\">"),
            Just("<profile_id>"), Just("</profile_id>"), Just("<speaking_time>"),
            Just("</speaking_time>"), Just("1.5"), Just("-2"), Just("hi &amp; &bad;"),
            Just("<![CDATA[x]]>"), Just("<!-- c -->"), Just("<x/>"), Just("\u{0}"), Just("é"),
        ], 0..16),
    ) {
        let _ = Turn::from_xml(&junk);
        let xml: String = parts.concat();
        if let Ok(turn) = Turn::from_xml(&xml) {
            prop_assert!(!turn.pieces.is_empty());
            prop_assert!(turn.pieces.iter().all(|p| p.seconds().is_ok()));
        }
    }

    /// Arbitrary JSON, and near-valid statistics, never panic deserialisation, validation
    /// or an update; whatever validates can be updated and stays valid.
    #[test]
    fn malformed_statistics_never_panic(value in json_value(), like in statistics_like(), raw in prop::collection::vec((0usize..6, 0u32..9_000, 0u8..4), 1..4)) {
        let _ = DialogueStatistics::from_value(value);
        if let Ok(mut s) = serde_json::from_value::<DialogueStatistics>(like) {
            let valid = s.validate().is_ok();
            let before = s.clone();
            let turn = to_turn(&DialogueStatistics::new(&ids(5)).expect("ids"), &raw);
            let result = s.update(&turn, Some("speaker-1"), &StatisticsConfig::default());
            if result.is_err() {
                prop_assert_eq!(&s, &before);
            } else {
                prop_assert!(valid);
                prop_assert_eq!(s.validate(), Ok(()));
            }
            let _ = s.add_speaker("speaker-new");
            let _ = s.window_totals();
            let _ = s.update_average_topic_distance("speaker-1", GENERIC_SPEAKER, 1.0);
        }
    }
}
