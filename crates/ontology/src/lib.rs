//! The OWL2 topic ontology: loading (RDF/XML, Turtle), validation, keyword matching and topic
//! distance. No network, no HTTP.
//!
//! **Owns:** the in-memory model of the ontology (`ontology/cair-topics.ttl` at the repository
//! root), its checks, and every query the Dialogue Manager and the Hub run on it.
//! **Does not own:** choosing what the robot says (the Dialogue Manager), addressing
//! (`$<profile_id>`), the `ə` → a/o replacement (the robot client), the statistics (the Hub).
//! **Architecture Invariant:** pure: reads bytes, text or a path; no network, no async, no logging.
//!
//! # Schema
//!
//! Namespace `cair:` = [`CAIR_NS`]. A *topic* is every `owl:Class` IRI of the document (but
//! `owl:Thing`); its id is the IRI's local name (`cair:Football` → `Football`). The hierarchy is
//! `rdfs:subClassOf`, which must form a tree: one parent per topic, no cycles; direct subclasses of
//! `owl:Thing` (or classes without a parent) are roots. Per topic, annotation literals tagged `@en`
//! or `@it` (any `en-*`/`it-*` tag): `rdfs:label`, `cair:keyword` (one or more words),
//! `cair:question`, `cair:positiveReply`, `cair:negativeReply`. The yes/no vocabulary that
//! classifies answers lives in the ontology too, as annotations of the `owl:Ontology`:
//! `cair:yesExpression`, `cair:noExpression`, `cair:dontKnowExpression`.
//!
//! # Loading and checking
//!
//! [`Ontology::from_path`] (syntax by extension: `.ttl`; `.owl`, `.rdf`, `.xml` = RDF/XML; `.nt`),
//! [`Ontology::from_bytes`] / [`Ontology::from_text`] with an explicit [`Format`]. Loading fails
//! with an [`OntologyError`] only when the input is unusable: a syntax error (with line and column),
//! no `owl:Class` at all, duplicate ids, several parents, a dangling parent, a cycle. [`check`]
//! lists everything else as well, as errors, warnings and notes ([`CheckReport`]); the shipped
//! ontology has no errors.
//!
//! # What the Dialogue Manager and the Hub call
//!
//! - Find the topic: [`Ontology::match_topic`]`(text, language) -> Option<TopicMatch>` (rules and
//!   scoring in [`matching`]); [`Ontology::match_topics`] for every candidate, best first.
//! - Ask a question not yet asked: every [`Sentence`] has a stable id
//!   `<topic>/<q|pos|neg>/<en|it>/<fnv1a32 of the text>`; keep the ids asked in the dialogue state
//!   and call [`Ontology::unasked_questions`]`(topic, language, |id| asked.contains(id))` or
//!   [`Ontology::next_question`], which moves on to the nearest topic with an unasked question
//!   (children, then siblings, ... see [`Ontology::topics_near`]). [`Ontology::sentence`] finds a
//!   sentence by id.
//! - Reply: [`Ontology::classify_answer`]`(text, language) -> Option<Polarity>`, then
//!   [`Ontology::replies`]`(topic, polarity, language)` (or [`SentenceKind::reply_for`] and
//!   [`Ontology::sentences`]`(topic, kind, language)`).
//! - Switch topic: [`Ontology::children`], [`Ontology::siblings`], [`Ontology::parent`],
//!   [`Ontology::ancestors`], [`Ontology::roots`], [`Ontology::depth`], [`Ontology::topic`].
//! - Statistics (Hub): [`Ontology::distance`]`(prev_topic, topic)`: tree path length in
//!   `rdfs:subClassOf` edges through the lowest common ancestor (different trees meet at
//!   `owl:Thing`), 0 when either topic is `""` or unknown; [`Ontology::try_distance`] says `None`
//!   instead.
//!
//! ```
//! use ontology::{Language, Ontology, Polarity};
//!
//! let o = Ontology::shipped()?;
//! let it = Language::from_tag("it-IT").expect("a language");
//! // The user talks about something: find the topic.
//! let found = o.match_topic("Ieri ho giocato a calcio con i miei amici!", it).expect("a topic");
//! assert_eq!(found.topic.id, "Football");
//! // Ask a question of that topic not asked yet in this conversation.
//! let mut asked: Vec<String> = Vec::new();
//! let q = o.next_question(&found.topic.id, it, |id| asked.iter().any(|a| a == id)).expect("a question");
//! asked.push(q.id.clone());
//! // Reply to the answer.
//! let polarity = o.classify_answer("sì, tantissimo", it);
//! assert_eq!(polarity, Some(Polarity::Positive));
//! let reply = &o.replies(&q.topic, Polarity::Positive, it)[0];
//! assert!(!reply.text.is_empty());
//! // The Hub's statistic.
//! assert_eq!(o.distance("Football", "Basketball"), 2);
//! # Ok::<(), ontology::OntologyError>(())
//! ```
//!
//! Languages: [`Language`] (`en`, `it`), parsed from `en-US`, `it-IT`, `en`, `it`.
//! Everything is computed at load time; queries only read, so an `Ontology` can be shared
//! (`Arc<Ontology>`) between request handlers.

mod check;
mod error;
mod language;
pub mod matching;
mod model;
mod rdf;
mod text;

pub use check::{
    CheckReport, Issue, IssueKind, Severity, TARGET_LEVELS, TARGET_TOPICS, check, check_path,
};
pub use error::OntologyError;
pub use language::{Language, PerLanguage, UnknownLanguage};
pub use matching::{Polarity, TopicMatch};
pub use model::{Ontology, Sentence, SentenceKind, Topic};
pub use rdf::{CAIR_NS, Format, MAX_ENTITY_EXPANSION, MAX_ONTOLOGY_BYTES};
pub use text::normalize;

/// The ontology shipped with the project (`ontology/cair-topics.ttl`), embedded at build time so a
/// service needs no data file; load it with [`Ontology::shipped`].
pub const SHIPPED_TURTLE: &str = include_str!("../../../ontology/cair-topics.ttl");

impl Ontology {
    /// Loads the embedded [`SHIPPED_TURTLE`].
    pub fn shipped() -> Result<Ontology, OntologyError> {
        Ontology::from_text(SHIPPED_TURTLE, Format::Turtle)
    }
}
