//! The shipped ontology (`ontology/cair-topics.ttl`): it loads, passes `check`, and the queries
//! the Dialogue Manager and the Hub run on it give the expected answers.

use std::collections::HashSet;

use ontology::{
    Language, Ontology, Polarity, SentenceKind, TARGET_LEVELS, TARGET_TOPICS, check_path, normalize,
};

const PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../ontology/cair-topics.ttl"
);

fn shipped() -> Ontology {
    Ontology::shipped().unwrap_or_else(|e| panic!("shipped ontology: {e}"))
}

#[test]
fn loads_and_passes_check() {
    let report = check_path(PATH).expect("readable");
    assert!(report.is_ok(), "{report}");
    assert_eq!(report.warnings().count(), 0, "{report}");
    assert!(report.topics >= TARGET_TOPICS, "{report}");
    assert!(report.levels >= TARGET_LEVELS, "{report}");
    let o = shipped();
    assert_eq!(o.topics().len(), report.topics);
    assert!(o.levels() >= 3);
    // The file on disk is what is embedded.
    let from_disk = Ontology::from_path(PATH).expect("loads from path");
    assert_eq!(from_disk.topics(), o.topics());
}

#[test]
fn every_topic_has_content_in_both_languages() {
    let o = shipped();
    let mut ids = HashSet::new();
    for t in o.topics() {
        for l in Language::ALL {
            assert!(t.labels.get(l).is_some(), "{} has no {l} label", t.id);
            assert!(
                t.keywords.get(l).len() >= 2,
                "{} has few {l} keywords",
                t.id
            );
            for kind in SentenceKind::ALL {
                let sentences = t.sentences(kind, l);
                assert!(
                    sentences.len() >= 2,
                    "{} has {} {kind:?} in {l}",
                    t.id,
                    sentences.len()
                );
                for s in sentences {
                    assert!(ids.insert(s.id.clone()), "duplicate id {}", s.id);
                    assert_eq!(o.sentence(&s.id), Some(s));
                    assert_eq!(
                        (s.topic.as_str(), s.kind, s.language),
                        (t.id.as_str(), kind, l)
                    );
                    assert!(!s.text.contains('$'), "{}", s.text);
                    if l == Language::En {
                        assert!(!s.text.contains('ə'), "{}", s.text);
                    }
                    if kind == SentenceKind::Question {
                        assert!(s.text.ends_with('?'), "{}", s.text);
                    }
                }
            }
        }
    }
    // Italian gender endings are used somewhere.
    assert!(
        o.topics()
            .iter()
            .flat_map(|t| &t.questions.it)
            .any(|s| s.text.contains("statə"))
    );
}

#[test]
fn every_topic_is_found_by_its_own_keywords() {
    // A keyword may lose to a longer keyword of another topic that contains it, but on its own
    // each keyword must name its topic (or a topic deliberately sharing it).
    let o = shipped();
    for t in o.topics() {
        for l in Language::ALL {
            for k in t.keywords.get(l) {
                let m = o.match_topic(&format!("well, {k}!"), l).expect(k);
                assert_eq!(m.language, l, "{k}");
                assert!(
                    m.topic
                        .keywords
                        .get(l)
                        .iter()
                        .any(|x| normalize(x) == normalize(k)),
                    "{k:?} of {} matched {}",
                    t.id,
                    m.topic.id
                );
            }
        }
    }
}

fn best(o: &Ontology, text: &str, l: Language) -> Option<String> {
    o.match_topic(text, l).map(|m| m.topic.id.clone())
}

#[test]
fn keyword_matching() {
    let o = shipped();
    let en = Language::En;
    let it = Language::It;
    for (text, language, expected) in [
        // case and punctuation
        ("FOOTBALL!!!", en, Some("Football")),
        ("i like... football, really", en, Some("Football")),
        // multi-word keywords, longest wins
        ("I love ice cream", en, Some("IceCream")),
        ("i LOVE ice-cream", en, Some("IceCream")),
        ("I walk the dog every morning", en, Some("Dogs")),
        ("i go for a walk every morning", en, Some("Exercise")),
        ("we went to a summer camp", en, Some("Camping")),
        ("the sea animals at the aquarium", en, Some("SeaAnimals")),
        ("i like the sea", en, Some("Beach")),
        // whole words only
        ("what a party", en, Some("Parties")),
        ("that was a scattered thought", en, None),
        // Italian, accents and apostrophes
        ("mi piace tanto il calcio", it, Some("Football")),
        ("Adoro l'arte!", it, Some("Drawing")),
        ("adoro larte", it, Some("Drawing")),
        ("il tiramisu della nonna", it, Some("ItalianFood")),
        ("Il TIRAMISÙ", it, Some("ItalianFood")),
        ("vado in città in bicicletta", it, Some("Cycling")),
        ("vado all'acquario di genova", it, Some("SeaAnimals")),
        ("ho visto i pesci rossi", it, Some("SmallPets")),
        ("mangio la focaccia a colazione", it, Some("GenoeseFood")),
        // the other language when the given one finds nothing
        ("gioco a pallavolo", en, Some("Volleyball")),
        ("I play the guitar", it, Some("PlayingInstruments")),
        ("una partita a carte con il nonno", it, Some("BoardGames")),
        ("tifo per il Genoa", it, Some("Football")),
        // the robot's name addresses it: no talk about robots
        (
            "ciao pepper sì mi piace andare a scuola",
            it,
            Some("School"),
        ),
        ("pepper what do you think", en, None),
        // no match
        ("i live in genoa", en, None),
        ("hello how are you", en, None),
        ("ciao come stai", it, None),
        ("", en, None),
        ("?!", it, None),
    ] {
        assert_eq!(
            best(&o, text, language).as_deref(),
            expected,
            "{text:?} ({language})"
        );
    }
}

#[test]
fn scoring() {
    let o = shipped();
    // More distinct keywords win; repeating a keyword does not count twice.
    let m = o
        .match_topic("dogs and puppies and cats", Language::En)
        .expect("match");
    assert_eq!((m.topic.id.as_str(), m.score), ("Dogs", 2));
    assert_eq!(m.matched_keywords, ["dogs", "puppies"]);
    let m = o
        .match_topic("cats cats cats and dogs and puppies", Language::En)
        .expect("match");
    assert_eq!(m.topic.id, "Dogs");
    // A tie goes to the deeper topic.
    let m = o
        .match_topic("animals and dogs", Language::En)
        .expect("match");
    assert_eq!((m.topic.id.as_str(), m.score), ("Dogs", 1));
    // Longer keywords score more.
    let m = o
        .match_topic("mi piace il pesto alla genovese e il calcio", Language::It)
        .expect("match");
    assert_eq!(m.topic.id, "GenoeseFood");
    assert_eq!(m.score, 3);
    let all = o.match_topics("mi piace il pesto alla genovese e il calcio", Language::It);
    let ids: Vec<&str> = all.iter().map(|m| m.topic.id.as_str()).collect();
    assert_eq!(ids, ["GenoeseFood", "Football"]);
    // Deterministic.
    for _ in 0..3 {
        assert_eq!(
            o.match_topics("football basketball volleyball", Language::En),
            o.match_topics("football basketball volleyball", Language::En)
        );
    }
}

#[test]
fn answers() {
    let o = shipped();
    let en = Language::En;
    let it = Language::It;
    for (text, language, expected) in [
        ("yes", en, Some(Polarity::Positive)),
        ("Yes, I do!", en, Some(Polarity::Positive)),
        ("of course", en, Some(Polarity::Positive)),
        ("i love it", en, Some(Polarity::Positive)),
        ("no", en, Some(Polarity::Negative)),
        ("no, not really", en, Some(Polarity::Negative)),
        ("of course not", en, Some(Polarity::Negative)),
        ("I don't like it", en, Some(Polarity::Negative)),
        ("i dont like it", en, Some(Polarity::Negative)),
        ("I don't know", en, Some(Polarity::Uncertain)),
        ("not sure", en, Some(Polarity::Uncertain)),
        ("not bad", en, Some(Polarity::Positive)),
        ("sì", it, Some(Polarity::Positive)),
        ("si mi piace molto", it, Some(Polarity::Positive)),
        ("certo che sì", it, Some(Polarity::Positive)),
        ("non vedo l'ora", it, Some(Polarity::Positive)),
        ("no", it, Some(Polarity::Negative)),
        ("non mi piace", it, Some(Polarity::Negative)),
        ("non molto", it, Some(Polarity::Negative)),
        ("per niente", it, Some(Polarity::Negative)),
        ("non lo so", it, Some(Polarity::Uncertain)),
        ("boh", it, Some(Polarity::Uncertain)),
        // the other language
        ("certo", en, Some(Polarity::Positive)),
        ("nope", it, Some(Polarity::Negative)),
        // nothing to go by
        ("blue", en, None),
        ("", it, None),
    ] {
        assert_eq!(
            o.classify_answer(text, language),
            expected,
            "{text:?} ({language})"
        );
    }
}

#[test]
fn distances() {
    let o = shipped();
    for (a, b, expected) in [
        ("Football", "Football", 0),
        ("Football", "TeamSports", 1),
        ("TeamSports", "Football", 1),
        ("Football", "Basketball", 2),
        ("Football", "Sports", 2),
        ("Football", "Tennis", 4),
        ("Sports", "Music", 2),
        ("Football", "Pizza", 6),
        ("Football", "", 0),
        ("", "Football", 0),
        ("", "", 0),
        ("NoSuchTopic", "Football", 0),
    ] {
        assert_eq!(o.distance(a, b), expected, "{a} {b}");
    }
    assert_eq!(o.try_distance("Football", ""), None);
    // A tree metric: symmetric, zero only on the diagonal, triangle inequality, and parent edges are 1.
    let ids: Vec<&str> = o.topics().iter().map(|t| t.id.as_str()).collect();
    for a in &ids {
        if let Some(p) = o.parent(a) {
            assert_eq!(o.distance(a, &p.id), 1);
        }
        for b in &ids {
            let d = o.distance(a, b);
            assert_eq!(d, o.distance(b, a));
            assert_eq!(d == 0, a == b, "{a} {b}");
        }
    }
    for a in ids.iter().step_by(7) {
        for b in ids.iter().step_by(5) {
            for c in ids.iter().step_by(3) {
                assert!(o.distance(a, c) <= o.distance(a, b) + o.distance(b, c));
            }
        }
    }
}

#[test]
fn navigation() {
    let o = shipped();
    let ids = |v: Vec<&ontology::Topic>| v.into_iter().map(|t| t.id.clone()).collect::<Vec<_>>();
    assert_eq!(
        ids(o.children("TeamSports")),
        ["Football", "Basketball", "Volleyball"]
    );
    assert_eq!(ids(o.siblings("Football")), ["Basketball", "Volleyball"]);
    assert_eq!(ids(o.ancestors("Football")), ["TeamSports", "Sports"]);
    assert_eq!(
        o.parent("Pizza").map(|t| t.id.as_str()),
        Some("ItalianFood")
    );
    assert_eq!(o.depth("Pizza"), Some(2));
    assert!(o.roots().iter().any(|t| t.id == "School"));
    assert!(o.roots().iter().all(|t| t.parent.is_none() && t.depth == 0));
    assert_eq!(
        o.topic("Football").map(|t| t.label(Language::It)),
        Some("Calcio")
    );
    // A topic switch after every Football question: a sibling's question.
    let asked: Vec<String> = o
        .sentences("Football", SentenceKind::Question, Language::It)
        .iter()
        .map(|s| s.id.clone())
        .collect();
    let next = o
        .next_question("Football", Language::It, |id| asked.iter().any(|a| a == id))
        .expect("a question");
    assert_eq!(next.topic, "Basketball");
}
