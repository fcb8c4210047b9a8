//! The policies turn by turn, through the public API.

mod common;

use common::{id, stats, turn};
use dialogue_state::{DialogueState, GENERIC_SPEAKER};
use policies::{
    CommunityGraph, Decision, ModerationState, Moderator, PendingQuestion, Phase, PolicyConfig,
    PolicyError, PolicyKind, QuestionChoice, TurnEvent, community_graph, participation,
    speaker_communities, turn_metrics,
};

fn moderator(code: &str) -> Moderator {
    Moderator::new(code.parse().unwrap(), PolicyConfig::default()).unwrap()
}

fn question() -> PendingQuestion {
    PendingQuestion::new("q1", "what is your favourite book?")
}

/// The state after the robot asked speaker `s` the test question.
fn awaiting(s: usize) -> ModerationState {
    ModerationState::new(9).ask(&id(s), question())
}

fn addressed(d: &Decision) -> Option<&str> {
    d.address.as_ref().map(|a| a.speaker.as_str())
}

/// What the Dialogue Manager stores after following `d` (new questions get id "q2").
fn follow(d: &Decision) -> ModerationState {
    let mut next = d.next_state.clone();
    if let Some(a) = &d.address {
        let q = match &a.question {
            QuestionChoice::New => PendingQuestion::new("q2", "and you?"),
            QuestionChoice::RepeatPending(q) => q.clone(),
        };
        next = next.ask(&a.speaker, q);
    }
    next
}

#[test]
fn policy_codes_round_trip() {
    for kind in PolicyKind::ALL {
        let code = kind.to_string();
        assert_eq!(code.parse::<PolicyKind>().unwrap(), kind);
        assert_eq!(code.to_lowercase().parse::<PolicyKind>().unwrap(), kind);
        assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{code}\""));
        assert_eq!(
            serde_json::from_str::<PolicyKind>(&format!("\"{code}\"")).unwrap(),
            kind
        );
    }
    assert_eq!(
        "BX".parse::<PolicyKind>(),
        Err(PolicyError::UnknownPolicy("BX".to_owned()))
    );
    assert!(serde_json::from_str::<PolicyKind>("\"Neutral\"").is_err());
}

#[test]
fn dominance_is_the_papers_d() {
    // Times 10, 5, 0 of 15 s; words 20, 5, 0 of 25.
    let s = stats(3, &[(0, 6.0, 12), (1, 5.0, 5), (0, 4.0, 8)], &[]);
    let p = participation(&s, &PolicyConfig::default()).unwrap();
    let d: Vec<f64> = p.iter().map(|p| p.dominance).collect();
    let want = [
        0.5 * 10.0 / 15.0 + 0.5 * 20.0 / 25.0,
        0.5 * 5.0 / 15.0 + 0.5 * 5.0 / 25.0,
        0.0,
    ];
    for (got, want) in d.iter().zip(want) {
        assert!((got - want).abs() < 1e-12, "{d:?}");
    }
    assert_eq!(p[0].speaking_time, 10.0);
    assert_eq!(p[0].words, 20);
    let words_only = PolicyConfig {
        gamma_time: 0.0,
        gamma_words: 1.0,
        ..PolicyConfig::default()
    };
    let p = participation(&s, &words_only).unwrap();
    assert!((p[1].dominance - 0.2).abs() < 1e-12);
}

#[test]
fn balancing_addresses_the_least_active() {
    let s = stats(
        3,
        &[(0, 6.0, 12), (2, 5.0, 5), (0, 4.0, 8)],
        &[Some(0), Some(2)],
    );
    let d = moderator("BH")
        .decide(&s, &turn(&[(Some(2), "hello")]), &ModerationState::new(1))
        .unwrap();
    assert_eq!(addressed(&d), Some(id(1).as_str()));
    assert_eq!(d.event, TurnEvent::Opened);
    assert!(d.reply_to_answer);
    assert_eq!(d.answered_by, Some(id(2)));
    assert_eq!(d.address.as_ref().unwrap().question, QuestionChoice::New);
    assert_eq!(d.address.as_ref().unwrap().community, None);
}

#[test]
fn balancing_ties_avoid_the_last_speaker_then_the_last_addressed() {
    let s = stats(3, &[], &[]);
    let m = moderator("BS");
    // Start of the session: every D is 0, the first registered speaker is addressed.
    let d = m.decide(&s, &turn(&[]), &ModerationState::new(1)).unwrap();
    assert_eq!(addressed(&d), Some(id(0).as_str()));
    // Speaker 0 spoke last (a zero-length window keeps every D at 0): skip them.
    let d = m
        .decide(&s, &turn(&[(Some(0), "hi")]), &ModerationState::new(1))
        .unwrap();
    assert_eq!(addressed(&d), Some(id(1).as_str()));
    // Speaker 1 was addressed last, speaker 0 spoke last: speaker 2.
    let mut state = ModerationState::new(1);
    state.last_addressed = Some(id(1));
    let d = m.decide(&s, &turn(&[(Some(0), "hi")]), &state).unwrap();
    assert_eq!(addressed(&d), Some(id(2).as_str()));
}

#[test]
fn hard_ignores_others_and_gives_up_after_max_asks() {
    let s = stats(3, &[(0, 5.0, 10), (1, 5.0, 10), (2, 5.0, 10)], &[]);
    let m = moderator("BH");
    let interloper = turn(&[(Some(0), "i know")]);
    let mut state = awaiting(1);
    for asked in 2..=3 {
        let d = m.decide(&s, &interloper, &state).unwrap();
        assert_eq!(d.event, TurnEvent::Interrupted);
        assert!(!d.reply_to_answer);
        assert_eq!(d.answered_by, None);
        assert_eq!(addressed(&d), Some(id(1).as_str()));
        assert_eq!(
            d.address.as_ref().unwrap().question,
            QuestionChoice::RepeatPending(question())
        );
        state = follow(&d);
        assert!(matches!(&state.phase, Phase::Awaiting { asked: a, .. } if *a == asked));
    }
    // Asked three times: give up, address someone else with a new question.
    let d = m.decide(&s, &interloper, &state).unwrap();
    assert_eq!(d.event, TurnEvent::GaveUp);
    assert!(!d.reply_to_answer);
    let a = d.address.as_ref().unwrap();
    assert_ne!(a.speaker, id(1));
    assert_eq!(a.question, QuestionChoice::New);
    assert_eq!(d.next_state.phase, Phase::Idle);
}

#[test]
fn soft_replies_to_others_then_asks_again() {
    let s = stats(3, &[(0, 5.0, 10)], &[]);
    let d = moderator("BS")
        .decide(&s, &turn(&[(Some(0), "i know")]), &awaiting(1))
        .unwrap();
    assert_eq!(d.event, TurnEvent::Interrupted);
    assert!(d.reply_to_answer);
    assert_eq!(d.answered_by, Some(id(0)));
    assert_eq!(addressed(&d), Some(id(1).as_str()));
    assert_eq!(
        d.address.unwrap().question,
        QuestionChoice::RepeatPending(question())
    );
}

#[test]
fn the_intended_answer_is_accepted() {
    let s = stats(3, &[(1, 5.0, 10)], &[Some(1)]);
    for code in ["BH", "BS", "CH", "CS"] {
        let t = turn(&[(Some(0), "me"), (Some(1), "dune")]);
        let d = moderator(code).decide(&s, &t, &awaiting(1)).unwrap();
        assert_eq!(d.event, TurnEvent::Answered, "{code}");
        assert!(d.reply_to_answer);
        assert_eq!(d.answered_by, Some(id(1)));
        assert_eq!(d.address.as_ref().unwrap().question, QuestionChoice::New);
        assert_eq!(d.next_state.phase, Phase::Idle);
        assert_eq!(d.next_state.turns, 1);
    }
}

#[test]
fn silence_is_repeated_once_then_someone_else_is_asked() {
    let s = stats(3, &[(0, 5.0, 10)], &[]);
    for code in ["BH", "BS", "CH", "CS"] {
        let m = moderator(code);
        let d = m.decide(&s, &turn(&[]), &awaiting(2)).unwrap();
        assert_eq!(d.event, TurnEvent::Silence, "{code}");
        assert!(!d.reply_to_answer);
        assert_eq!(addressed(&d), Some(id(2).as_str()));
        let d = m.decide(&s, &turn(&[]), &follow(&d)).unwrap();
        assert_eq!(d.event, TurnEvent::GaveUp, "{code}");
        assert_ne!(addressed(&d).unwrap(), id(2));
    }
}

#[test]
fn the_generic_speaker_counts_as_nobody() {
    let s = stats(3, &[], &[]);
    let generic_only = turn(&[(None, "who knows")]);
    let d = moderator("CH")
        .decide(&s, &generic_only, &awaiting(2))
        .unwrap();
    assert_eq!(d.event, TurnEvent::Silence);
    assert!(!d.reply_to_answer);
    let d = moderator("CS")
        .decide(&s, &generic_only, &awaiting(2))
        .unwrap();
    assert_eq!(d.event, TurnEvent::Silence);
    assert!(d.reply_to_answer);
    assert_eq!(d.answered_by.as_deref(), Some(GENERIC_SPEAKER));
    // Blank text is no speech at all.
    let d = moderator("CS")
        .decide(&s, &turn(&[(Some(0), "  ")]), &awaiting(2))
        .unwrap();
    assert_eq!(d.event, TurnEvent::Silence);
    assert!(!d.reply_to_answer);
}

#[test]
fn an_addressee_who_left_is_replaced() {
    // Speaker 3 was asked, then left: only 0..3 are registered now.
    let s = stats(3, &[], &[]);
    let d = moderator("BH")
        .decide(&s, &turn(&[(Some(0), "hi")]), &awaiting(3))
        .unwrap();
    assert_eq!(d.event, TurnEvent::AddresseeLeft);
    assert!(d.reply_to_answer);
    let who = addressed(&d).unwrap();
    assert!((0..3).any(|i| id(i) == who));
}

#[test]
fn neutral_addresses_nobody_and_answers_whoever_spoke() {
    let s = stats(3, &[], &[]);
    let d = moderator("N")
        .decide(
            &s,
            &turn(&[(Some(2), "hello"), (None, "hey")]),
            &awaiting(1),
        )
        .unwrap();
    assert_eq!(d.event, TurnEvent::Neutral);
    assert!(d.address.is_none());
    assert!(d.reply_to_answer);
    assert_eq!(d.answered_by, Some(id(2)));
    assert_eq!(d.next_state.phase, Phase::Idle);
    let d = moderator("N")
        .decide(&s, &turn(&[]), &ModerationState::new(0))
        .unwrap();
    assert!(!d.reply_to_answer);
    assert_eq!(d.answered_by, None);
}

#[test]
fn no_registered_speaker_means_no_address() {
    let s = stats(0, &[], &[]);
    for code in ["BH", "CS"] {
        let d = moderator(code)
            .decide(&s, &turn(&[(None, "hi")]), &ModerationState::new(0))
            .unwrap();
        assert!(d.address.is_none(), "{code}");
    }
}

/// Two pairs who talk among themselves: {0, 1} and {2, 3}.
fn two_pairs() -> dialogue_state::DialogueStatistics {
    let latest = [0, 1, 0, 1, 0, 1, 2, 3, 2, 3, 2, 3].map(Some);
    stats(
        4,
        &[(0, 3.0, 5), (1, 3.0, 5), (2, 3.0, 5), (3, 3.0, 5)],
        &latest,
    )
}

#[test]
fn community_graph_without_self_transitions_follows_the_documented_rule() {
    // 0→1, 1→0, 0→1 | G breaks | 2→3, 3→2, 2→3, then 3→3 ignored, 3→1.
    let latest = [
        Some(0),
        Some(1),
        Some(0),
        Some(1),
        None,
        Some(2),
        Some(3),
        Some(2),
        Some(3),
        Some(3),
        Some(1),
    ];
    let s = stats(5, &[], &latest);
    let (speakers, g) =
        community_graph(&s, &CommunityGraph::LATEST_TURNS_WITHOUT_SELF_TRANSITIONS).unwrap();
    assert_eq!(speakers, (0..5).map(id).collect::<Vec<_>>());
    let w = |a: usize, b: usize| {
        g.neighbors(a)
            .find(|&(t, _)| t == b)
            .map_or(0.0, |(_, w)| w)
    };
    // P(1|0) = 1, P(0|1) = 1/1 (1→G does not count).
    assert!((w(0, 1) - 2.0).abs() < 1e-12);
    // P(3|2) = 1, P(2|3) = 1/2 (3 went to 2 once and to 1 once).
    assert!((w(2, 3) - 1.5).abs() < 1e-12);
    // P(1|3) = 1/2, P(3|1) = 0.
    assert!((w(1, 3) - 0.5).abs() < 1e-12);
    assert_eq!(g.neighbors(4).count(), 0, "speaker 4 never spoke");
    assert_eq!(g.edges(), 3);
    let communities = speaker_communities(
        &s,
        &CommunityGraph::LATEST_TURNS_WITHOUT_SELF_TRANSITIONS,
        1.0,
        0,
    )
    .unwrap();
    assert!(communities.contains(&vec![id(4)]), "{communities:?}");
}

#[test]
fn the_paper_graph_keeps_the_diagonal_as_self_loops() {
    // The same sequence: 3→3 now counts, in 3's row and as a self-loop.
    let latest = [
        Some(0),
        Some(1),
        Some(0),
        Some(1),
        None,
        Some(2),
        Some(3),
        Some(2),
        Some(3),
        Some(3),
        Some(1),
    ];
    let s = stats(5, &[], &latest);
    let (_, g) = community_graph(&s, &CommunityGraph::PAPER).unwrap();
    let w = |a: usize, b: usize| {
        g.neighbors(a)
            .find(|&(t, _)| t == b)
            .map_or(0.0, |(_, w)| w)
    };
    // 3 went to 2, 3 and 1 once each: P(2|3) = P(3|3) = P(1|3) = 1/3; P(3|2) = 1.
    assert!((w(2, 3) - 4.0 / 3.0).abs() < 1e-12);
    assert!((w(1, 3) - 1.0 / 3.0).abs() < 1e-12);
    assert!((g.self_loop(3) - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(g.self_loop(0), 0.0);
    // Node strength is the row sum of P + Pᵀ.
    let strength: f64 = g.neighbors(3).map(|(_, w)| w).sum::<f64>() + 2.0 * g.self_loop(3);
    assert!((g.strength(3) - strength).abs() < 1e-12);
}

#[test]
fn before_anyone_speaks_every_speaker_is_a_community() {
    for (name, graph) in CommunityGraph::NAMED {
        let s = stats(4, &[], &[]);
        let c = speaker_communities(&s, &graph, 1.0, 0).unwrap();
        assert_eq!(c.len(), 4, "{name}: {c:?}");
    }
}

#[test]
fn a_speaker_who_mostly_follows_themselves_stays_apart_only_with_the_diagonal() {
    // 0 talks on and on; 1, 2 and 3 talk among themselves in between.
    let latest = [
        0, 0, 0, 0, 0, 1, 2, 3, 1, 2, 3, 0, 0, 0, 0, 2, 1, 3, 2, 0, 0,
    ]
    .map(Some);
    let s = stats(4, &[], &latest);
    let with = speaker_communities(&s, &CommunityGraph::PAPER, 1.0, 0).unwrap();
    let without = speaker_communities(
        &s,
        &CommunityGraph::LATEST_TURNS_WITHOUT_SELF_TRANSITIONS,
        1.0,
        0,
    )
    .unwrap();
    assert!(with.contains(&vec![id(0)]), "{with:?}");
    assert!(!without.contains(&vec![id(0)]), "{without:?}");
}

#[test]
fn only_the_latest_turns_count() {
    // Early on 0 and 1 alternate; lately 0 and 2 do.
    let latest = [0, 1, 0, 1, 0, 1, 0, 2, 0, 2, 0, 2, 0].map(Some);
    let s = stats(3, &[], &latest);
    let recent = CommunityGraph {
        turns: 6,
        ..CommunityGraph::PAPER
    };
    let (_, g) = community_graph(&s, &recent).unwrap();
    assert_eq!(
        g.neighbors(1).count(),
        0,
        "1 is outside the latest 6 entries"
    );
    let (_, all) = community_graph(&s, &CommunityGraph::PAPER).unwrap();
    assert_eq!(all.neighbors(1).count(), 1);
    assert!(
        CommunityGraph {
            turns: 1,
            ..CommunityGraph::PAPER
        }
        .validate()
        .is_err()
    );
}

#[test]
fn community_addresses_another_community() {
    let s = two_pairs();
    assert_eq!(
        speaker_communities(&s, &CommunityGraph::default(), 1.0, 0).unwrap(),
        vec![vec![id(0), id(1)], vec![id(2), id(3)]]
    );
    let mut picked = std::collections::BTreeSet::new();
    for seed in 0..40 {
        let state = ModerationState::new(seed).ask(&id(3), question());
        let d = moderator("CH")
            .decide(&s, &turn(&[(Some(3), "yes")]), &state)
            .unwrap();
        let a = d.address.unwrap();
        assert!(a.speaker == id(0) || a.speaker == id(1), "{}", a.speaker);
        assert_eq!(a.community, Some(vec![id(0), id(1)]));
        picked.insert(a.speaker);
    }
    assert_eq!(
        picked.len(),
        2,
        "the seed chooses among the other community"
    );
}

#[test]
fn community_repeats_carry_the_addressee_community() {
    let s = two_pairs();
    let d = moderator("CS")
        .decide(&s, &turn(&[(Some(0), "me")]), &awaiting(2))
        .unwrap();
    let a = d.address.unwrap();
    assert_eq!(a.speaker, id(2));
    assert_eq!(a.community, Some(vec![id(2), id(3)]));
}

#[test]
fn one_community_falls_back_to_the_least_active_other_speaker() {
    // Every ordered pair once: a uniform K4, which Louvain keeps whole.
    let latest = [0, 1, 0, 2, 0, 3, 1, 2, 1, 3, 2, 3, 0].map(Some);
    let s = stats(
        4,
        &[(0, 9.0, 9), (1, 1.0, 1), (2, 4.0, 4), (3, 0.5, 1)],
        &latest,
    );
    assert_eq!(
        speaker_communities(&s, &CommunityGraph::default(), 1.0, 0)
            .unwrap()
            .len(),
        1
    );
    // Speaker 3 is the least active but spoke last: speaker 1.
    let d = moderator("CH")
        .decide(&s, &turn(&[(Some(3), "ok")]), &ModerationState::new(0))
        .unwrap();
    assert_eq!(addressed(&d), Some(id(1).as_str()));
    assert_eq!(d.address.unwrap().community.map(|c| c.len()), Some(4));
}

#[test]
fn decisions_are_deterministic() {
    let s = two_pairs();
    let t = turn(&[(Some(1), "yes")]);
    let state = ModerationState::new(5);
    for kind in PolicyKind::ALL {
        let m = Moderator::new(kind, PolicyConfig::default()).unwrap();
        assert_eq!(
            m.decide(&s, &t, &state).unwrap(),
            m.decide(&s, &t, &state).unwrap()
        );
    }
}

#[test]
fn state_round_trips_through_the_dialogue_state_json() {
    let mut ds = DialogueState::default();
    assert_eq!(ModerationState::load(&ds).unwrap(), None);
    let mut state = awaiting(2);
    state.turns = 12;
    state.seed = u64::MAX;
    state.store(&mut ds).unwrap();
    let json = serde_json::to_string(&ds).unwrap();
    let back: DialogueState = serde_json::from_str(&json).unwrap();
    assert_eq!(ModerationState::load(&back).unwrap(), Some(state.clone()));
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["moderation"]["phase"]["state"], "awaiting");
    assert_eq!(value["moderation"]["phase"]["question"]["id"], "q1");

    ds.extra
        .insert("moderation".to_owned(), serde_json::json!({"seed": "x"}));
    assert!(matches!(
        ModerationState::load(&ds),
        Err(PolicyError::InvalidState(_))
    ));
}

#[test]
fn asking_the_pending_question_again_keeps_the_count() {
    let state = awaiting(1);
    let d = moderator("BH")
        .decide(&stats(2, &[], &[]), &turn(&[(Some(0), "x")]), &state)
        .unwrap();
    let next = follow(&d);
    assert!(matches!(
        next.phase,
        Phase::Awaiting {
            asked: 2,
            silences: 0,
            ..
        }
    ));
    assert_eq!(next.clone().ask(&id(1), question()), next);
    assert!(matches!(
        next.ask(&id(1), PendingQuestion::new("q9", "?")).phase,
        Phase::Awaiting { asked: 1, .. }
    ));
}

#[test]
fn turn_metrics_are_the_papers_errors() {
    let s = stats(
        3,
        &[(0, 6.0, 12), (1, 5.0, 5), (0, 4.0, 8)],
        &[Some(0), Some(1), Some(0)],
    );
    let m = turn_metrics(&s, &PolicyConfig::default()).unwrap();
    assert_eq!(m.speaking_time_error, 10.0);
    assert_eq!(m.word_count_error, 20);
    assert_eq!(m.number_of_communities, m.communities.len());
    assert_eq!(m.communities, vec![vec![id(0), id(1)], vec![id(2)]]);
    let empty = turn_metrics(&stats(0, &[], &[]), &PolicyConfig::default()).unwrap();
    assert_eq!(
        (
            empty.speaking_time_error,
            empty.word_count_error,
            empty.number_of_communities
        ),
        (0.0, 0, 0)
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut s = stats(2, &[(0, 1.0, 1)], &[]);
    s.moving_window[0].speaking_time = dialogue_state::SpeakingTime::Text("soon".to_owned());
    assert!(matches!(
        moderator("BH").decide(&s, &turn(&[]), &ModerationState::new(0)),
        Err(PolicyError::InvalidSpeakingTime { .. })
    ));
    assert!(turn_metrics(&s, &PolicyConfig::default()).is_err());
    let mut s = stats(2, &[], &[]);
    s.mapping_index_speaker.push(id(0));
    assert_eq!(
        moderator("CS").decide(&s, &turn(&[]), &ModerationState::new(0)),
        Err(PolicyError::DuplicateSpeaker(id(0)))
    );
    let bad = PolicyConfig {
        gamma_time: -1.0,
        ..PolicyConfig::default()
    };
    assert!(matches!(
        Moderator::new(PolicyKind::BalancingHard, bad),
        Err(PolicyError::InvalidConfig {
            field: "gamma_time",
            ..
        })
    ));
    let bad = PolicyConfig {
        max_asks: Some(0),
        ..PolicyConfig::default()
    };
    assert!(Moderator::new(PolicyKind::BalancingHard, bad).is_err());
    let config: PolicyConfig = serde_json::from_str(r#"{"gamma_time": 0.7}"#).unwrap();
    assert_eq!(config.gamma_time, 0.7);
    assert_eq!(config.gamma_words, 0.5);
    assert!(serde_json::from_str::<PolicyConfig>(r#"{"gama": 1}"#).is_err());
}

#[test]
fn the_paper_preset_never_gives_up() {
    let s = stats(3, &[(0, 5.0, 10), (1, 5.0, 10), (2, 5.0, 10)], &[]);
    let m = Moderator::new(PolicyKind::BalancingHard, PolicyConfig::paper()).unwrap();
    let interloper = turn(&[(Some(0), "i know")]);
    let silence = turn(&[(None, "")]);
    let mut state = awaiting(1);
    for round in 0..12 {
        let t = if round % 3 == 0 {
            &silence
        } else {
            &interloper
        };
        let d = m.decide(&s, t, &state).unwrap();
        assert_ne!(d.event, TurnEvent::GaveUp, "round {round}");
        assert_eq!(addressed(&d), Some(id(1).as_str()), "round {round}");
        state = follow(&d);
    }
    // The deployment default gives up within three asks.
    let m = moderator("BH");
    let mut state = awaiting(1);
    let events: Vec<TurnEvent> = (0..3)
        .map(|_| {
            let d = m.decide(&s, &interloper, &state).unwrap();
            state = follow(&d);
            d.event
        })
        .collect();
    assert!(events.contains(&TurnEvent::GaveUp), "{events:?}");
}

#[test]
fn presets_and_parameters_round_trip_through_json() {
    for name in PolicyConfig::PRESETS {
        let config = PolicyConfig::preset(name).unwrap();
        let value = serde_json::to_value(&config).unwrap();
        assert_eq!(PolicyConfig::from_value(value).unwrap(), config, "{name}");
    }
    assert!(PolicyConfig::preset("lab").is_err());
    let paper = serde_json::to_value(PolicyConfig::paper()).unwrap();
    assert_eq!(paper["max_asks"], serde_json::Value::Null);
    assert_eq!(paper["community_graph"]["source"], "latest_turns");
    assert_eq!(paper["community_graph"]["self_transitions"], true);
    let bad = serde_json::json!({"window_s": -3.0});
    assert!(PolicyConfig::from_value(bad).is_err());
    let bad = serde_json::json!({"community_graph": {"turns": 0}});
    assert!(PolicyConfig::from_value(bad).is_err());
}

#[test]
fn a_session_sets_fields_over_a_preset() {
    let paper = PolicyConfig::paper();
    let mine = paper
        .with_overrides(&serde_json::json!({"max_asks": 5, "window_s": 120.0}))
        .unwrap();
    assert_eq!(mine.max_asks, Some(5));
    assert_eq!(mine.window_s, Some(120.0));
    assert_eq!(mine.silence_repeats, None, "the preset's value stays");
    assert_eq!(mine.community_graph, paper.community_graph);
    assert_eq!(paper.with_overrides(&serde_json::json!({})).unwrap(), paper);
    // Checked like any configuration: ranges, unknown fields, not an object.
    for bad in [
        serde_json::json!({"max_asks": 0}),
        serde_json::json!({"gamma_time": -1.0}),
        serde_json::json!({"gama_time": 1.0}),
        serde_json::json!("paper"),
    ] {
        assert!(
            matches!(
                paper.with_overrides(&bad),
                Err(policies::PolicyError::InvalidConfig { .. })
            ),
            "{bad}"
        );
    }
}

#[test]
fn the_window_m_keeps_the_newest_entries() {
    // Oldest first: 0 spoke 100 s, then 1 spoke 20 s, then 2 spoke 10 s.
    let s = stats(3, &[(0, 100.0, 100), (1, 20.0, 20), (2, 10.0, 10)], &[]);
    let all = participation(&s, &PolicyConfig::default()).unwrap();
    assert_eq!(all[0].speaking_time, 100.0);
    // M = 25 s: entries newer than 1's total 10 ≤ 25, newer than 0's total 30 > 25.
    let short = PolicyConfig {
        window_s: Some(25.0),
        ..PolicyConfig::default()
    };
    let p = participation(&s, &short).unwrap();
    assert_eq!(p[0].speaking_time, 0.0);
    assert_eq!(p[1].speaking_time, 20.0);
    assert_eq!(p[2].speaking_time, 10.0);
}

#[test]
fn session_matrices_use_the_whole_session_without_the_generic_speaker() {
    let mut s = stats(3, &[], &[]);
    // Indices: 0 generic, 1..=3 the speakers. 1→2 often, 2→1 once, G→3 (ignored), 3→3.
    s.same_turn[1][2] = 4;
    s.successive_turn[2][1] = 1;
    s.successive_turn[0][3] = 7;
    s.same_turn[3][3] = 2;
    let (_, g) = community_graph(&s, &CommunityGraph::SESSION_MATRICES).unwrap();
    let w01 = g.neighbors(0).find(|&(t, _)| t == 1).map(|(_, w)| w);
    assert_eq!(w01, Some(2.0), "P(2|1) = 1, P(1|2) = 1");
    assert_eq!(g.self_loop(2), 1.0);
    assert_eq!(g.neighbors(2).count(), 0);
    let (_, g) = community_graph(
        &s,
        &CommunityGraph::SESSION_MATRICES_WITHOUT_SELF_TRANSITIONS,
    )
    .unwrap();
    assert_eq!(g.self_loop(2), 0.0);
}
