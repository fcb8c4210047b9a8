//! Loading and checking small documents: good ones, bad ones, and the RDF/XML example.

use ontology::{
    CAIR_NS, Format, IssueKind, Language, Ontology, OntologyError, Polarity, SentenceKind,
    Severity, check,
};

const PREFIXES: &str = "@prefix cair: <https://w3id.org/cair-rs/topics#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
<https://w3id.org/cair-rs/topics> a owl:Ontology ;
    cair:yesExpression \"yes\"@en , \"sì\"@it ;
    cair:noExpression \"no\"@en , \"no\"@it ;
    cair:dontKnowExpression \"maybe\"@en , \"forse\"@it .
";

/// A complete topic in Turtle: every property in both languages.
fn topic(id: &str, parent: Option<&str>) -> String {
    let sub = parent
        .map(|p| format!("rdfs:subClassOf cair:{p} ;"))
        .unwrap_or_default();
    let k = id.to_lowercase();
    format!(
        "cair:{id} a owl:Class ; {sub}
    rdfs:label \"{id}\"@en , \"{id} it\"@it ;
    cair:keyword \"{k}\"@en , \"{k} word\"@en , \"{k}o\"@it ;
    cair:question \"Do you like {k}?\"@en , \"Is {k} fun?\"@en , \"Ti piace {k}?\"@it , \"Sei statə a {k}?\"@it ;
    cair:positiveReply \"Great!\"@en , \"Ottimo!\"@it ;
    cair:negativeReply \"I see.\"@en , \"Capisco.\"@it .
"
    )
}

fn doc(topics: &[String]) -> String {
    format!("{PREFIXES}{}", topics.concat())
}

fn load(text: &str) -> Result<Ontology, OntologyError> {
    Ontology::from_text(text, Format::Turtle)
}

fn tree() -> String {
    doc(&[
        topic("A", None),
        topic("B", Some("A")),
        topic("C", Some("A")),
        topic("D", Some("B")),
        topic("E", None),
    ])
}

#[test]
fn small_tree_loads() {
    let o = load(&tree()).expect("loads");
    assert_eq!(o.topics().len(), 5);
    assert_eq!(o.iri(), Some("https://w3id.org/cair-rs/topics"));
    assert_eq!(o.levels(), 3);
    let d = o.topic("D").expect("D");
    assert_eq!(d.iri, format!("{CAIR_NS}D"));
    assert_eq!(d.parent.as_deref(), Some("B"));
    assert_eq!(d.depth, 2);
    assert_eq!(d.keywords.en, ["d", "d word"]);
    assert_eq!(d.label(Language::It), "D it");
    assert_eq!(
        o.topic(&format!("{CAIR_NS}D")).map(|t| t.id.as_str()),
        Some("D")
    );
    let report = check(tree().as_bytes(), Format::Turtle);
    assert!(report.is_ok(), "{report}");
    // Five topics, three levels: only the size note.
    assert!(report.has(IssueKind::FewTopics), "{report}");
    assert!(!report.has(IssueKind::FewLevels), "{report}");
    assert_eq!(report.warnings().count(), 0, "{report}");
}

#[test]
fn distances_and_navigation() {
    let o = load(&tree()).expect("loads");
    for (a, b, expected) in [
        ("A", "A", Some(0)),
        ("A", "B", Some(1)),
        ("B", "A", Some(1)),
        ("B", "C", Some(2)),
        ("D", "A", Some(2)),
        ("D", "C", Some(3)),
        ("A", "E", Some(2)), // two roots, through owl:Thing
        ("D", "E", Some(4)),
        ("", "A", None),
        ("A", "", None),
        ("", "", None),
        ("Nope", "A", None),
    ] {
        assert_eq!(o.try_distance(a, b), expected, "{a} {b}");
        assert_eq!(o.distance(a, b), expected.unwrap_or(0), "{a} {b}");
    }
    let ids = |v: Vec<&ontology::Topic>| v.into_iter().map(|t| t.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(o.roots()), ["A", "E"]);
    assert_eq!(ids(o.children("A")), ["B", "C"]);
    assert_eq!(ids(o.siblings("B")), ["C"]);
    assert_eq!(ids(o.siblings("A")), ["E"]);
    assert_eq!(ids(o.ancestors("D")), ["B", "A"]);
    assert!(o.parent("A").is_none());
    assert_eq!(o.parent("D").map(|t| t.id.as_str()), Some("B"));
    assert_eq!(o.depth("D"), Some(2));
    assert_eq!(o.depth("zzz"), None);
    assert!(o.children("zzz").is_empty());
    let near: Vec<(String, u32)> = o
        .topics_near("B")
        .into_iter()
        .map(|(t, d)| (t.id.clone(), d))
        .collect();
    // Children, then siblings, then the rest (the parent A included) by distance.
    assert_eq!(
        near,
        [
            ("D".into(), 1),
            ("C".into(), 2),
            ("A".into(), 1),
            ("E".into(), 3)
        ]
    );
    let from_nothing: Vec<String> = o
        .topics_near("")
        .into_iter()
        .map(|(t, _)| t.id.clone())
        .collect();
    assert_eq!(from_nothing, ["A", "E", "B", "C", "D"]);
}

#[test]
fn sentences_have_stable_ids() {
    let o = load(&tree()).expect("loads");
    let qs = o.sentences("B", SentenceKind::Question, Language::En);
    assert_eq!(qs.len(), 2);
    for s in qs {
        assert!(s.id.starts_with("B/q/en/"), "{}", s.id);
        assert_eq!(s.id.len(), "B/q/en/".len() + 8);
        assert_eq!(o.sentence(&s.id), Some(s));
    }
    assert_eq!(
        o.sentences("B", SentenceKind::PositiveReply, Language::It)[0]
            .id
            .split('/')
            .nth(1),
        Some("pos")
    );
    // The same sentences in another order and another document get the same ids.
    let reordered = tree().replace(
        "cair:question \"Do you like b?\"@en , \"Is b fun?\"@en",
        "cair:question \"Is b fun?\"@en , \"Do you like b?\"@en",
    );
    assert_ne!(reordered, tree());
    let o2 = load(&reordered).expect("loads");
    let mut a: Vec<&str> = qs.iter().map(|s| s.id.as_str()).collect();
    let mut b: Vec<&str> = o2
        .sentences("B", SentenceKind::Question, Language::En)
        .iter()
        .map(|s| s.id.as_str())
        .collect();
    assert_ne!(a, b, "document order is kept");
    a.sort();
    b.sort();
    assert_eq!(a, b);
    assert!(o.sentence("B/q/en/00000000").is_none());
}

#[test]
fn question_selection() {
    let o = load(&tree()).expect("loads");
    let b = o.sentences("B", SentenceKind::Question, Language::En);
    let asked = [b[0].id.clone()];
    let unasked: Vec<&str> = o
        .unasked_questions("B", Language::En, |id| asked.iter().any(|a| a == id))
        .map(|s| s.text.as_str())
        .collect();
    assert_eq!(unasked, ["Is b fun?"]);
    // Everything of B asked: the next question comes from its child D.
    let all_b: Vec<String> = b.iter().map(|s| s.id.clone()).collect();
    let next = o
        .next_question("B", Language::En, |id| all_b.iter().any(|a| a == id))
        .expect("a question");
    assert_eq!(next.topic, "D");
    assert_eq!(next.kind, SentenceKind::Question);
    // Everything asked: nothing left.
    assert!(o.next_question("B", Language::En, |_| true).is_none());
    // From no topic: the first root's first question.
    assert_eq!(
        o.next_question("", Language::It, |_| false)
            .map(|s| s.topic.as_str()),
        Some("A")
    );
}

#[test]
fn answers_use_the_ontology_vocabulary() {
    let o = load(&tree()).expect("loads");
    assert_eq!(
        o.classify_answer("Yes!", Language::En),
        Some(Polarity::Positive)
    );
    assert_eq!(
        o.classify_answer("si", Language::It),
        Some(Polarity::Positive)
    );
    assert_eq!(
        o.classify_answer("no", Language::It),
        Some(Polarity::Negative)
    );
    assert_eq!(
        o.classify_answer("forse", Language::En),
        Some(Polarity::Uncertain)
    );
    assert_eq!(o.classify_answer("blue", Language::En), None);
    assert_eq!(
        o.answer_expressions(Polarity::Positive, Language::It),
        ["sì"]
    );
    assert_eq!(
        SentenceKind::reply_for(Polarity::Negative),
        Some(SentenceKind::NegativeReply)
    );
}

#[test]
fn rdf_xml_example_loads() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../ontology/examples/mini.owl"
    );
    let o = Ontology::from_path(path).expect("mini.owl loads");
    let ids: Vec<&str> = o.topics().iter().map(|t| t.id.as_str()).collect();
    assert_eq!(ids, ["Animals", "Pets", "Dogs", "Cats", "Music"]);
    assert_eq!(o.levels(), 3);
    assert_eq!(o.parent("Dogs").map(|t| t.id.as_str()), Some("Pets"));
    assert!(
        o.parent("Music").is_none(),
        "subClassOf owl:Thing is a root"
    );
    // en-GB and it-IT tags count as en and it.
    let cats = o.topic("Cats").expect("Cats");
    assert_eq!(cats.keywords.en, ["cat"]);
    assert_eq!(cats.label(Language::It), "Gatti");
    assert_eq!(o.distance("Dogs", "Cats"), 2);
    assert_eq!(o.distance("Dogs", "Music"), 4);
    let m = o
        .match_topic("I walk the dog every day", Language::En)
        .expect("match");
    assert_eq!((m.topic.id.as_str(), m.score), ("Dogs", 3));
    assert_eq!(
        o.classify_answer("I don't know", Language::En),
        Some(Polarity::Uncertain)
    );
    assert_eq!(
        o.classify_answer("Sì!", Language::It),
        Some(Polarity::Positive)
    );
    let report = ontology::check_path(path).expect("readable");
    assert!(report.is_ok(), "{report}");
    // The same content read as RDF/XML from bytes with an explicit format.
    let bytes = std::fs::read(path).expect("read");
    assert_eq!(
        Ontology::from_bytes(&bytes, Format::RdfXml)
            .expect("loads")
            .topics()
            .len(),
        5
    );
}

#[test]
fn garbage_is_a_syntax_error_with_a_location() {
    let err = load("this is not turtle at all").expect_err("garbage");
    match err {
        OntologyError::Syntax {
            format,
            line,
            column,
            ..
        } => {
            assert_eq!(format, Format::Turtle);
            assert_eq!(line, Some(1));
            assert!(column.is_some());
        }
        other => panic!("unexpected {other}"),
    }
    // An error on line 3.
    let text = format!("{PREFIXES}\ncair:A a owl:Class ;\n  rdfs:label \"unterminated .\n");
    match load(&text).expect_err("bad") {
        OntologyError::Syntax {
            line: Some(line), ..
        } => assert!(line >= 8, "line {line}"),
        other => panic!("unexpected {other}"),
    }
    let err =
        Ontology::from_bytes(b"<rdf:RDF><oops></rdf:RDF>", Format::RdfXml).expect_err("bad xml");
    assert!(
        matches!(
            err,
            OntologyError::Syntax {
                format: Format::RdfXml,
                line: Some(1),
                ..
            }
        ),
        "{err}"
    );
    let err = Ontology::from_bytes(&[0xff, 0xfe, 0x00], Format::Turtle).expect_err("binary");
    assert!(matches!(err, OntologyError::Syntax { .. }), "{err}");
    let report = check(b"garbage", Format::Turtle);
    assert!(!report.is_ok());
    assert!(report.has(IssueKind::Syntax));
    assert!(err.to_string().contains("Turtle syntax error"), "{err}");
}

#[test]
fn rdf_that_is_not_our_schema() {
    let foaf = "@prefix foaf: <http://xmlns.com/foaf/0.1/> .
<http://example.org/alice> a foaf:Person ; foaf:name \"Alice\" .";
    assert!(matches!(load(foaf), Err(OntologyError::NoTopics)));
    assert!(matches!(load(""), Err(OntologyError::NoTopics)));
    let report = check(foaf.as_bytes(), Format::Turtle);
    assert!(report.has(IssueKind::NoTopics));
    assert!(report.has(IssueKind::NoOntologyDeclaration));
}

#[test]
fn cycles_are_found() {
    let text = doc(&[
        topic("A", Some("C")),
        topic("B", Some("A")),
        topic("C", Some("B")),
        topic("X", None),
    ]);
    match load(&text).expect_err("cycle") {
        OntologyError::Cycle { topics } => {
            assert_eq!(topics.len(), 4, "{topics:?}");
            assert_eq!(topics.first(), topics.last());
        }
        other => panic!("unexpected {other}"),
    }
    let self_loop = doc(&[topic("A", Some("A"))]);
    assert!(matches!(load(&self_loop), Err(OntologyError::Cycle { .. })));
    let report = check(text.as_bytes(), Format::Turtle);
    assert!(report.has(IssueKind::Cycle), "{report}");
    assert_eq!(report.topics, 4);
}

#[test]
fn multiple_and_dangling_parents() {
    let two = doc(&[
        topic("A", None),
        topic("B", None),
        topic("C", Some("A")).replace(" ;\n    rdfs:label", " , cair:B ;\n    rdfs:label"),
    ]);
    assert!(
        matches!(load(&two), Err(OntologyError::MultipleParents { ref topic, ref parents }) if topic == "C" && parents.len() == 2),
        "{:?}",
        load(&two).err()
    );
    let dangling = doc(&[topic("A", Some("Missing"))]);
    match load(&dangling).expect_err("dangling") {
        OntologyError::DanglingParent { topic, parent } => {
            assert_eq!(topic, "A");
            assert_eq!(parent, format!("{CAIR_NS}Missing"));
        }
        other => panic!("unexpected {other}"),
    }
    assert!(check(two.as_bytes(), Format::Turtle).has(IssueKind::MultipleParents));
    assert!(check(dangling.as_bytes(), Format::Turtle).has(IssueKind::DanglingParent));
    // A restriction (blank node) as superclass is not a parent.
    let restriction = doc(&[topic("A", None).replace(
        "a owl:Class ;",
        "a owl:Class ; rdfs:subClassOf [ a owl:Restriction ] ;",
    )]);
    assert!(
        load(&restriction)
            .expect("loads")
            .topic("A")
            .expect("A")
            .parent
            .is_none()
    );
}

#[test]
fn duplicate_ids_across_namespaces() {
    let text = format!(
        "{}<http://example.org/other#A> a owl:Class .\n",
        doc(&[topic("A", None)])
    );
    assert!(
        matches!(load(&text), Err(OntologyError::DuplicateTopicId { ref id, .. }) if id == "A")
    );
}

#[test]
fn content_problems_are_reported() {
    let broken = topic("B", None)
        .replace("\"bo\"@it", "\"  \"@it") // the only Italian keyword is blank
        .replace("\"Is b fun?\"@en", "\"Is b (fun?\"@en")
        .replace(
            "\"Great!\"@en",
            "\"Great $name!\"@en , \"Great ə\"@en , \"Great ə\"@en",
        )
        .replace("cair:negativeReply \"I see.\"@en ,", "cair:negativeReply")
        .replace("rdfs:label \"B\"@en ,", "rdfs:label \"B\" ,")
        .replace("\"b word\"@en", "\"?!\"@en , \"a\"@en , \" B \"@en");
    let text = doc(&[
        topic("A", None),
        broken,
        "cair:B cair:keywrd \"typo\"@en .\n".into(),
    ]);
    // The model still loads: these are content problems.
    let o = load(&text).expect("loads");
    assert!(o.topic("B").expect("B").keywords.it.is_empty());
    let report = check(text.as_bytes(), Format::Turtle);
    let has = |kind, severity| {
        report
            .issues
            .iter()
            .any(|i| i.kind == kind && i.severity == severity && i.topic.as_deref() == Some("B"))
    };
    assert!(has(IssueKind::MissingKeywords, Severity::Error), "{report}");
    assert!(has(IssueKind::EmptyValue, Severity::Error), "{report}");
    assert!(
        has(IssueKind::UnbalancedMarkup, Severity::Error),
        "{report}"
    );
    assert!(
        has(IssueKind::MissingNegativeReplies, Severity::Error),
        "{report}"
    );
    assert!(
        has(IssueKind::KeywordWithoutWords, Severity::Error),
        "{report}"
    );
    assert!(has(IssueKind::Placeholder, Severity::Warning), "{report}");
    assert!(
        has(IssueKind::SchwaInEnglish, Severity::Warning),
        "{report}"
    );
    assert!(
        has(IssueKind::DuplicateSentence, Severity::Warning),
        "{report}"
    );
    assert!(
        has(IssueKind::DuplicateKeyword, Severity::Warning),
        "{report}"
    );
    assert!(has(IssueKind::Whitespace, Severity::Warning), "{report}");
    assert!(has(IssueKind::BadLanguage, Severity::Warning), "{report}");
    assert!(has(IssueKind::MissingLabel, Severity::Warning), "{report}");
    assert!(
        has(IssueKind::UnknownProperty, Severity::Warning),
        "{report}"
    );
    // "a" is a keyword of A ("a") and now of B: a shared keyword, a warning without a topic.
    assert!(
        report
            .issues
            .iter()
            .any(|i| i.kind == IssueKind::SharedKeyword
                && i.severity == Severity::Warning
                && i.message.contains("A, B")),
        "{report}"
    );
    assert!(!report.is_ok());
    assert!(
        report
            .issues
            .windows(2)
            .all(|w| w[0].severity <= w[1].severity),
        "errors first"
    );
    let topic_a_ok = !report
        .issues
        .iter()
        .any(|i| i.topic.as_deref() == Some("A") && i.severity == Severity::Error);
    assert!(topic_a_ok, "{report}");
}

#[test]
fn annotations_on_a_non_class_and_missing_vocabulary() {
    let text = format!(
        "@prefix cair: <{CAIR_NS}> .\n@prefix owl: <http://www.w3.org/2002/07/owl#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n{}cair:Ghost cair:keyword \"ghost\"@en .\n",
        topic("A", None)
    );
    let report = check(text.as_bytes(), Format::Turtle);
    assert!(report.has(IssueKind::NotAClass), "{report}");
    assert!(report.has(IssueKind::MissingAnswerVocabulary), "{report}");
    assert!(report.has(IssueKind::NoOntologyDeclaration), "{report}");
    let o = load(&text).expect("loads");
    assert!(o.topic("Ghost").is_none());
    assert_eq!(o.classify_answer("yes", Language::En), None);
}

#[test]
fn paths_and_formats() {
    assert!(matches!(
        Ontology::from_path("/nonexistent/file.ttl"),
        Err(OntologyError::Io { .. })
    ));
    assert!(matches!(
        Ontology::from_path("ontology.json"),
        Err(OntologyError::UnknownFormat { .. })
    ));
    let nt = format!(
        "<{CAIR_NS}A> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <http://www.w3.org/2002/07/owl#Class> .\n"
    );
    let o = Ontology::from_text(&nt, Format::NTriples).expect("N-Triples");
    assert_eq!(o.topics().len(), 1);
    assert!(
        Ontology::from_text(&tree(), Format::NTriples).is_err(),
        "Turtle is not N-Triples"
    );
}

/// RDF/XML entities: Protégé's namespace entities load; nested ones that would expand to
/// gigabytes (the "billion laughs") are refused before the parser expands them, naming the
/// line; an external entity is a syntax error, never a file read.
#[test]
fn rdf_xml_entities_are_bounded_and_never_read_files() {
    let document = |dtd: &str, label: &str| {
        format!(
            r#"<?xml version="1.0"?>
<!DOCTYPE rdf:RDF [
<!ENTITY cair "{CAIR_NS}" >
{dtd}
]>
<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:owl="http://www.w3.org/2002/07/owl#" xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#">
<owl:Class rdf:about="&cair;A"><rdfs:label xml:lang="en">{label}</rdfs:label></owl:Class>
</rdf:RDF>
"#
        )
    };
    let o = Ontology::from_text(&document("", "a"), Format::RdfXml).expect("entities");
    assert_eq!(o.topics()[0].id, "A");

    let mut dtd = format!("<!ENTITY l0 \"{}\">\n", "x".repeat(100));
    for level in 1..=8 {
        let refs = format!("&l{};", level - 1).repeat(10);
        dtd.push_str(&format!("<!ENTITY l{level} \"{refs}\">\n"));
    }
    let error = Ontology::from_text(&document(&dtd, "&l8;"), Format::RdfXml).unwrap_err();
    assert!(
        matches!(error, OntologyError::Syntax { line: Some(l), .. } if l > 4)
            && error.to_string().contains("expand"),
        "{error}"
    );
    // Each entity small, but referenced a million times.
    let many = format!("<!ENTITY big \"{}\">", "y".repeat(1000));
    let error =
        Ontology::from_text(&document(&many, &"&big;".repeat(20_000)), Format::RdfXml).unwrap_err();
    assert!(error.to_string().contains("expand"), "{error}");
    // The same with values in single quotes, which XML allows as well.
    let single = dtd.replace('"', "'");
    let error = Ontology::from_text(&document(&single, "&l8;"), Format::RdfXml).unwrap_err();
    assert!(error.to_string().contains("expand"), "{error}");
    let report = check(document(&dtd, "&l8;").as_bytes(), Format::RdfXml);
    assert!(!report.is_ok(), "{report}");

    let secret = std::env::temp_dir().join(format!("cair-ontology-secret-{}", std::process::id()));
    std::fs::write(&secret, "secret-content").unwrap();
    let external = format!("<!ENTITY x SYSTEM \"file://{}\">", secret.display());
    let loaded = Ontology::from_text(&document(&external, "&x;"), Format::RdfXml);
    let _ = std::fs::remove_file(&secret);
    match loaded {
        Err(OntologyError::Syntax { .. }) => {}
        Err(other) => panic!("{other}"),
        Ok(o) => panic!(
            "loaded an external entity: {:?}",
            o.topics()[0].label(Language::En)
        ),
    }
}

/// A file larger than an ontology may be (here one without an end) is refused, not read
/// into memory whole.
#[cfg(unix)]
#[test]
fn an_endless_file_is_refused() {
    let error = Ontology::from_path_with_format("/dev/zero", Format::Turtle).unwrap_err();
    assert!(
        matches!(error, OntologyError::TooLarge { limit, .. } if limit == ontology::MAX_ONTOLOGY_BYTES),
        "{error}"
    );
    assert!(error.to_string().contains("/dev/zero"), "{error}");
    let link = std::env::temp_dir().join(format!("cair-ontology-zero-{}.ttl", std::process::id()));
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let checked = ontology::check_path(&link);
    let _ = std::fs::remove_file(&link);
    assert!(
        matches!(checked, Err(OntologyError::TooLarge { .. })),
        "{checked:?}"
    );
}

#[test]
fn ontology_can_be_shared_between_threads() {
    fn shareable<T: Send + Sync + 'static>() {}
    shareable::<Ontology>();
    let o = std::sync::Arc::new(load(&tree()).expect("loads"));
    let o2 = std::sync::Arc::clone(&o);
    let found = std::thread::spawn(move || {
        o2.match_topic("d word", Language::En)
            .map(|m| m.topic.id.clone())
    })
    .join()
    .expect("thread");
    assert_eq!(found.as_deref(), Some("D"));
}
