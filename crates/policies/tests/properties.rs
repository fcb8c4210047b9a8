//! Properties of Louvain and of the policies on arbitrary inputs.

mod common;

use common::{id, stats};
use dialogue_state::{DialogueStatistics, GENERIC_SPEAKER, Piece, Turn};
use policies::{
    Addressing, CommunityGraph, Graph, ModerationState, Moderator, PendingQuestion, Phase,
    PolicyConfig, PolicyKind, QuestionChoice, TurnEvent, louvain, modularity, speaker_communities,
};
use proptest::prelude::*;

/// Weighted graphs of up to 60 nodes, with repeated edges and self-loops.
fn graphs() -> impl Strategy<Value = Graph> {
    (1usize..60).prop_flat_map(|n| {
        proptest::collection::vec((0..n, 0..n, prop_oneof![0.01..5.0f64, Just(1.0)]), 0..n * 4)
            .prop_map(move |edges| Graph::from_edges(n, edges).expect("valid edges"))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn louvain_partitions_and_never_loses_modularity(g in graphs(), seed in any::<u64>(), resolution in 0.1..3.0f64) {
        let r = louvain(&g, resolution, seed).unwrap();
        let n = g.nodes();
        // Every node in exactly one community; communities 0..k all used.
        prop_assert_eq!(r.membership.len(), n);
        let mut sizes = vec![0usize; r.communities];
        for &c in &r.membership {
            prop_assert!(c < r.communities);
            sizes[c] += 1;
        }
        prop_assert!(sizes.iter().all(|&s| s > 0));
        prop_assert_eq!(sizes.iter().sum::<usize>(), n);
        // Numbered in order of their lowest node.
        let mut next = 0;
        for &c in &r.membership {
            prop_assert!(c <= next);
            if c == next { next += 1; }
        }
        // Each level's modularity is what it reports, and never drops.
        let mut previous = r.initial_modularity;
        let singletons: Vec<usize> = (0..n).collect();
        prop_assert!((modularity(&g, &singletons, resolution).unwrap() - previous).abs() < 1e-9);
        for level in &r.levels {
            let q = modularity(&g, &level.membership, resolution).unwrap();
            prop_assert!((q - level.modularity).abs() < 1e-9, "{} vs {}", q, level.modularity);
            prop_assert!(level.modularity >= previous, "{} after {}", level.modularity, previous);
            previous = level.modularity;
        }
        prop_assert!((modularity(&g, &r.membership, resolution).unwrap() - r.modularity).abs() < 1e-9);
        // Same seed, same partition.
        prop_assert_eq!(louvain(&g, resolution, seed).unwrap(), r);
    }
}

/// Who a piece, window entry or latest turn belongs to: a registered speaker index below
/// `n`, the generic speaker, or someone unknown.
#[derive(Debug, Clone, Copy)]
enum Who {
    Registered(usize),
    Generic,
    Unknown,
}

fn who(n: usize) -> impl Strategy<Value = Who> {
    prop_oneof![
        6 => (0..n).prop_map(Who::Registered),
        1 => Just(Who::Generic),
        1 => Just(Who::Unknown),
    ]
}

fn profile(w: Who) -> String {
    match w {
        Who::Registered(i) => id(i),
        Who::Generic => GENERIC_SPEAKER.to_owned(),
        Who::Unknown => id(999),
    }
}

#[derive(Debug, Clone)]
struct Situation {
    stats: DialogueStatistics,
    turn: Turn,
    state: ModerationState,
}

fn situations() -> impl Strategy<Value = Situation> {
    (2usize..9).prop_flat_map(|n| {
        (
            proptest::collection::vec((who(n), 0.0..20.0f64, 0u64..40), 0..60),
            proptest::collection::vec(who(n), 0..22),
            proptest::collection::vec((who(n), prop_oneof![Just(""), Just("yes i do")]), 0..4),
            any::<u64>(),
            proptest::option::of((who(n), 1u32..6, 0u32..3)),
        )
            .prop_map(move |(window, latest, pieces, seed, pending)| {
                let mut s = stats(n, &[], &[]);
                s.moving_window = window
                    .iter()
                    .map(|&(w, t, words)| dialogue_state::WindowEntry {
                        profile_id: profile(w),
                        speaking_time: dialogue_state::SpeakingTime::Number(t),
                        number_of_words: words,
                        extra: serde_json::Map::new(),
                    })
                    .collect();
                s.latest_turns = latest.into_iter().map(profile).collect();
                let turn = Turn {
                    pieces: pieces
                        .into_iter()
                        .map(|(w, text)| Piece::new(profile(w), text, "1.2"))
                        .collect(),
                };
                let mut state = ModerationState::new(seed);
                if let Some((w, asked, silences)) = pending {
                    state.phase = Phase::Awaiting {
                        speaker: profile(w),
                        question: PendingQuestion::new("q", "?"),
                        asked,
                        silences,
                    };
                }
                Situation {
                    stats: s,
                    turn,
                    state,
                }
            })
    })
}

/// The last registered speaker of the turn (non-blank text), else of `latest_turns`.
fn last_registered(s: &Situation) -> Option<String> {
    let of_turn = s
        .turn
        .pieces
        .iter()
        .rev()
        .find(|p| !p.text.trim().is_empty() && registered(&s.stats, &p.profile_id));
    of_turn.map(|p| p.profile_id.clone()).or_else(|| {
        s.stats
            .latest_turns
            .iter()
            .rev()
            .find(|id| registered(&s.stats, id))
            .cloned()
    })
}

fn registered(stats: &DialogueStatistics, speaker: &str) -> bool {
    speaker != GENERIC_SPEAKER && stats.mapping_index_speaker.iter().any(|s| s == speaker)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn addressing_policies_always_address_a_registered_speaker(s in situations()) {
        for kind in [PolicyKind::BalancingHard, PolicyKind::BalancingSoft, PolicyKind::CommunityHard, PolicyKind::CommunitySoft] {
            let m = Moderator::new(kind, PolicyConfig::default()).unwrap();
            let d = m.decide(&s.stats, &s.turn, &s.state).unwrap();
            let a = d.address.as_ref();
            prop_assert!(a.is_some(), "{} addressed nobody", kind);
            let a = a.unwrap();
            prop_assert!(registered(&s.stats, &a.speaker), "{} addressed {}", kind, a.speaker);
            if let Some(community) = &a.community {
                prop_assert!(community.contains(&a.speaker));
                prop_assert!(community.iter().all(|c| registered(&s.stats, c)));
            }
            // A fresh Community choice leaves the last speaker's community when it can.
            let fresh = matches!(d.event, TurnEvent::Opened | TurnEvent::Answered | TurnEvent::AddresseeLeft);
            if kind.addressing() == Some(Addressing::Community) && fresh {
                let communities = speaker_communities(&s.stats, &CommunityGraph::default(), 1.0, s.state.turn_seed()).unwrap();
                if let Some(last) = last_registered(&s) && communities.len() > 1 {
                    let theirs = communities.iter().find(|c| c.contains(&last)).unwrap();
                    prop_assert!(!theirs.contains(&a.speaker), "{} addressed {} in the community of {}", kind, a.speaker, last);
                    prop_assert_eq!(a.community.as_ref(), communities.iter().find(|c| c.contains(&a.speaker)));
                }
            }
        }
    }

    /// Whole sessions: speakers join and leave, the Dialogue Manager follows every
    /// decision. Nobody unregistered is ever addressed, and no question is put to one
    /// person more than `max_asks` times.
    #[test]
    fn sessions_never_address_unregistered_speakers(
        kind in proptest::sample::select(PolicyKind::ALL.to_vec()),
        seed in any::<u64>(),
        steps in proptest::collection::vec((0usize..6, proptest::collection::vec((0usize..7, any::<bool>()), 0..3), any::<bool>()), 1..40),
    ) {
        let config = PolicyConfig::default();
        let m = Moderator::new(kind, config.clone()).unwrap();
        let mut state = ModerationState::new(seed);
        let mut streak: Option<(String, String, u32)> = None;
        for (step, (present, pieces, blank)) in steps.into_iter().enumerate() {
            // Speakers 0..present are registered this turn (so speakers leave and return).
            let mut s = stats(present, &[], &[]);
            let turn = Turn {
                pieces: pieces
                    .iter()
                    .map(|&(w, generic)| {
                        let speaker = if generic { GENERIC_SPEAKER.to_owned() } else { id(w) };
                        Piece::new(speaker, if blank { "" } else { "some words" }, "2.0")
                    })
                    .collect(),
            };
            for p in &turn.pieces {
                if registered(&s, &p.profile_id) {
                    s.moving_window.push(dialogue_state::WindowEntry {
                        profile_id: p.profile_id.clone(),
                        speaking_time: dialogue_state::SpeakingTime::Text("2.0".to_owned()),
                        number_of_words: 2,
                        extra: serde_json::Map::new(),
                    });
                }
                s.latest_turns.push(p.profile_id.clone());
            }
            let d = m.decide(&s, &turn, &state).unwrap();
            let mut next = d.next_state.clone();
            match &d.address {
                None => streak = None,
                Some(a) => {
                    prop_assert!(registered(&s, &a.speaker), "step {}: {} addressed {}", step, kind, a.speaker);
                    let q = match &a.question {
                        QuestionChoice::New => PendingQuestion::new(format!("q{step}"), "?"),
                        QuestionChoice::RepeatPending(q) => q.clone(),
                    };
                    let count = match &streak {
                        Some((who, qid, c)) if *who == a.speaker && *qid == q.id => c + 1,
                        _ => 1,
                    };
                    prop_assert!(config.max_asks.is_none_or(|max| count <= max), "step {}: asked {} times", step, count);
                    streak = Some((a.speaker.clone(), q.id.clone(), count));
                    next = next.ask(&a.speaker, q);
                }
            }
            if kind == PolicyKind::Neutral {
                prop_assert!(d.address.is_none());
            } else if present >= 2 {
                prop_assert!(d.address.is_some(), "step {}: {} addressed nobody", step, kind);
            }
            // The state survives the JSON round trip the Dialogue Manager makes.
            let json = serde_json::to_string(&next).unwrap();
            state = serde_json::from_str(&json).unwrap();
            prop_assert_eq!(&state, &next);
        }
    }
}
