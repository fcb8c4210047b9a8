//! Statistics a careless or hostile client sends with counts near `u64::MAX` and means near
//! `f64::MAX`: every one is refused with an error naming the field (or, for the window's
//! totals, saturates), never a panic, wrapped counts or an infinite mean (which goes out
//! as JSON `null` and breaks the next turn).

use dialogue_state::{
    DialogueError, DialogueStatistics, Piece, SpeakingTime, StatisticsConfig, Turn, WindowEntry,
};

const A: &str = "52e6b438-f2a7-4269-8651-0c5ca6a3a450";
const B: &str = "128b2f33-d23f-4892-8181-95315d9dc9f8";

fn stats() -> DialogueStatistics {
    DialogueStatistics::new(&[A, B]).unwrap()
}

fn turn(ids: &[&str]) -> Turn {
    Turn {
        pieces: ids
            .iter()
            .map(|id| Piece::new(*id, "ciao a tutti", "1.5"))
            .collect(),
    }
}

/// The update refuses, naming `field`, and leaves the statistics as they were.
fn refused(mut s: DialogueStatistics, turn: &Turn, prev: Option<&str>, field: &str) {
    let before = s.clone();
    match s.update(turn, prev, &StatisticsConfig::default()) {
        Err(DialogueError::Invalid { field: f, .. }) => assert_eq!(f, field),
        other => panic!("expected a refusal naming {field}, got {other:?}"),
    }
    assert_eq!(s, before, "a refused update changes nothing");
}

#[test]
fn counts_at_u64_max_are_refused_not_overflowed() {
    let mut s = stats();
    s.same_turn[1][2] = u64::MAX;
    refused(s, &turn(&[A, B]), None, "same_turn[1][2]");

    let mut s = stats();
    s.successive_turn[2][1] = u64::MAX;
    refused(s, &turn(&[A]), Some(B), "successive_turn[2][1]");

    let mut s = stats();
    s.speakers_turns[1] = u64::MAX;
    refused(s, &turn(&[A]), None, "speakers_turns[1]");

    // One below the maximum takes one more, not two.
    let mut s = stats();
    s.speakers_turns[1] = u64::MAX - 1;
    refused(s.clone(), &turn(&[A, A]), None, "speakers_turns[1]");
    s.update(&turn(&[A]), None, &StatisticsConfig::default())
        .unwrap();
    assert_eq!(s.speakers_turns[1], u64::MAX);
}

#[test]
fn counts_that_overflow_only_together_still_give_probabilities() {
    let mut s = stats();
    s.speakers_turns = vec![0, u64::MAX - 1, u64::MAX - 1];
    s.update(&turn(&[A]), None, &StatisticsConfig::default())
        .unwrap();
    let sum: f64 = s.a_priori_prob.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "{:?}", s.a_priori_prob);
}

#[test]
fn window_word_totals_saturate() {
    let mut s = stats();
    let entry = WindowEntry {
        profile_id: A.into(),
        speaking_time: SpeakingTime::Integer(1),
        number_of_words: u64::MAX,
        extra: Default::default(),
    };
    s.moving_window = vec![entry.clone(), entry];
    s.validate().unwrap();
    let totals = s.window_totals();
    assert_eq!(totals[0].number_of_words, u64::MAX);
    assert_eq!(totals[1].number_of_words, 0);
}

#[test]
fn a_topic_distance_mean_that_overflows_is_refused() {
    let mut s = stats();
    s.successive_turn[2][1] = 5;
    s.average_topic_distance[2][1] = 1.7e308;
    let before = s.clone();
    match s.update_average_topic_distance(B, A, 3.0) {
        Err(DialogueError::Invalid { field, .. }) => {
            assert_eq!(field, "average_topic_distance[2][1]")
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert_eq!(s, before);
    // A large but representable mean is still averaged.
    s.average_topic_distance[2][1] = 1e300;
    assert!(s.update_average_topic_distance(B, A, 3.0).unwrap());
    assert!(s.average_topic_distance[2][1].is_finite());
    // The statistics always serialise to numbers, never `null`.
    let json = serde_json::to_string(&s).unwrap();
    assert!(!json.contains("null"), "{json}");
}
