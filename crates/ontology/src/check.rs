//! Validation of an ontology file: everything missing or malformed, as errors, warnings and notes.

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::OntologyError;
use crate::language::Language;
use crate::matching::Polarity;
use crate::model::{Ontology, Structure};
use crate::rdf::{self, Format, RawDocument, RawProblem, RawSubject, TopicProperty};
use crate::text::normalize;

/// The topic count below which `check` adds a note.
pub const TARGET_TOPICS: usize = 60;
/// The number of levels below which `check` adds a note.
pub const TARGET_LEVELS: u32 = 3;

/// How bad an issue is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The ontology cannot be loaded, or the robot would lack something it needs.
    Error,
    /// Probably a mistake, but the robot can work with it.
    Warning,
    /// For information (below the size targets, few sentences).
    Info,
}

/// What an issue is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IssueKind {
    /// Not valid RDF in the given syntax.
    Syntax,
    /// No `owl:Class` declared.
    NoTopics,
    /// Two topic IRIs with the same local name.
    DuplicateTopicId,
    /// A topic with several `rdfs:subClassOf` parents.
    MultipleParents,
    /// A parent that is not a declared class.
    DanglingParent,
    /// A cycle in `rdfs:subClassOf`.
    Cycle,
    /// No `owl:Ontology` declared.
    NoOntologyDeclaration,
    /// A `cair:` annotation whose value is not a literal.
    NotALiteral,
    /// A value without an `@en`/`@it` language tag (ignored by the loader).
    BadLanguage,
    /// A property in the `cair:` namespace that the schema does not define.
    UnknownProperty,
    /// Topic annotations on an IRI not declared as `owl:Class`.
    NotAClass,
    /// No `rdfs:label` in a language.
    MissingLabel,
    /// No keywords in a language.
    MissingKeywords,
    /// No questions in a language.
    MissingQuestions,
    /// No positive replies in a language.
    MissingPositiveReplies,
    /// No negative replies in a language.
    MissingNegativeReplies,
    /// Only one sentence of a kind in a language.
    FewSentences,
    /// An empty or blank string.
    EmptyValue,
    /// Leading or trailing whitespace.
    Whitespace,
    /// Unbalanced brackets or quotes in a sentence.
    UnbalancedMarkup,
    /// A `$` placeholder in a sentence (the Dialogue Manager adds the addressing).
    Placeholder,
    /// `ə` in an English sentence (it is for Italian gender endings).
    SchwaInEnglish,
    /// A keyword with no word characters.
    KeywordWithoutWords,
    /// The same keyword twice in one topic (after normalisation).
    DuplicateKeyword,
    /// The same keyword in several topics (after normalisation).
    SharedKeyword,
    /// The same sentence twice in one topic.
    DuplicateSentence,
    /// No answer expressions of a polarity in a language.
    MissingAnswerVocabulary,
    /// Fewer topics than [`TARGET_TOPICS`].
    FewTopics,
    /// Fewer levels than [`TARGET_LEVELS`].
    FewLevels,
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Issue {
    /// How bad it is.
    pub severity: Severity,
    /// What it is about.
    pub kind: IssueKind,
    /// The topic concerned (id, or IRI when it is no topic), if any.
    pub topic: Option<String>,
    /// The language concerned, if any.
    pub language: Option<Language>,
    /// A sentence for a human.
    pub message: String,
}

/// The result of [`check`].
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckReport {
    /// Every finding, errors first.
    pub issues: Vec<Issue>,
    /// Topics found.
    pub topics: usize,
    /// Levels of the topic tree.
    pub levels: u32,
}

impl CheckReport {
    /// True when there is no error (warnings and notes allowed).
    pub fn is_ok(&self) -> bool {
        self.errors().next().is_none()
    }

    /// The errors.
    pub fn errors(&self) -> impl Iterator<Item = &Issue> {
        self.with(Severity::Error)
    }

    /// The warnings.
    pub fn warnings(&self) -> impl Iterator<Item = &Issue> {
        self.with(Severity::Warning)
    }

    /// The issues of one severity.
    pub fn with(&self, severity: Severity) -> impl Iterator<Item = &Issue> {
        self.issues.iter().filter(move |i| i.severity == severity)
    }

    /// Whether some issue is of this kind.
    pub fn has(&self, kind: IssueKind) -> bool {
        self.issues.iter().any(|i| i.kind == kind)
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in &self.issues {
            let severity = match i.severity {
                Severity::Error => "error",
                Severity::Warning => "warning",
                Severity::Info => "note",
            };
            write!(f, "{severity}:")?;
            if let Some(t) = &i.topic {
                write!(f, " [{t}]")?;
            }
            if let Some(l) = i.language {
                write!(f, " @{l}")?;
            }
            writeln!(f, " {}", i.message)?;
        }
        let count = |s| self.with(s).count();
        write!(
            f,
            "{} topics, {} levels: {} errors, {} warnings, {} notes",
            self.topics,
            self.levels,
            count(Severity::Error),
            count(Severity::Warning),
            count(Severity::Info)
        )
    }
}

/// Checks an ontology file, its syntax told by the extension. Only reading the file can fail.
pub fn check_path(path: impl AsRef<Path>) -> Result<CheckReport, OntologyError> {
    let path = path.as_ref();
    let format = Format::from_path(path).ok_or_else(|| OntologyError::UnknownFormat {
        path: path.to_owned(),
    })?;
    Ok(check(&rdf::read_file(path)?, format))
}

/// Checks an ontology: syntax, structure, and the content of every topic in both languages.
pub fn check(data: &[u8], format: Format) -> CheckReport {
    let mut report = CheckReport::default();
    let triples = match rdf::parse(data, format) {
        Ok(t) => t,
        Err(e) => {
            report.push(
                Severity::Error,
                IssueKind::Syntax,
                None,
                None,
                e.to_string(),
            );
            return report;
        }
    };
    let doc = RawDocument::from_triples(&triples);
    let structure = Structure::new(&doc);
    for problem in &structure.problems {
        let (kind, topic) = match problem {
            OntologyError::NoTopics => (IssueKind::NoTopics, None),
            OntologyError::DuplicateTopicId { id, .. } => (IssueKind::DuplicateTopicId, Some(id)),
            OntologyError::MultipleParents { topic, .. } => {
                (IssueKind::MultipleParents, Some(topic))
            }
            OntologyError::DanglingParent { topic, .. } => (IssueKind::DanglingParent, Some(topic)),
            OntologyError::Cycle { topics } => (IssueKind::Cycle, topics.first()),
            _ => (IssueKind::Syntax, None),
        };
        report.push(
            Severity::Error,
            kind,
            topic.cloned(),
            None,
            problem.to_string(),
        );
    }
    if !doc.subjects.iter().any(|s| s.is_ontology) {
        report.push(
            Severity::Warning,
            IssueKind::NoOntologyDeclaration,
            None,
            None,
            "no owl:Ontology declared".to_owned(),
        );
    }
    for p in &doc.problems {
        raw_problem(&mut report, p);
    }
    let mut shared: HashMap<(Language, String), Vec<String>> = HashMap::new();
    for class in doc.classes() {
        topic_content(&mut report, class, &mut shared);
    }
    let mut shared: Vec<_> = shared
        .into_iter()
        .filter(|(_, topics)| topics.len() > 1)
        .collect();
    shared.sort();
    for ((language, keyword), topics) in shared {
        report.push(
            Severity::Warning,
            IssueKind::SharedKeyword,
            None,
            Some(language),
            format!(
                "keyword {keyword:?} is in several topics: {}",
                topics.join(", ")
            ),
        );
    }
    let ontology = Ontology::assemble(&doc, structure);
    for polarity in [Polarity::Positive, Polarity::Negative, Polarity::Uncertain] {
        for language in Language::ALL {
            if ontology.answer_expressions(polarity, language).is_empty() {
                report.push(
                    Severity::Warning,
                    IssueKind::MissingAnswerVocabulary,
                    None,
                    Some(language),
                    format!("no {polarity:?} answer expressions (classify_answer falls back to the other language)"),
                );
            }
        }
    }
    report.topics = ontology.topics().len();
    report.levels = ontology.levels();
    if report.topics < TARGET_TOPICS {
        report.push(
            Severity::Info,
            IssueKind::FewTopics,
            None,
            None,
            format!(
                "{} topics (target: at least {TARGET_TOPICS})",
                report.topics
            ),
        );
    }
    if report.levels < TARGET_LEVELS {
        report.push(
            Severity::Info,
            IssueKind::FewLevels,
            None,
            None,
            format!(
                "{} levels (target: at least {TARGET_LEVELS})",
                report.levels
            ),
        );
    }
    report.issues.sort_by_key(|i| i.severity); // stable: document order within a severity
    report
}

impl CheckReport {
    fn push(
        &mut self,
        severity: Severity,
        kind: IssueKind,
        topic: Option<String>,
        language: Option<Language>,
        message: String,
    ) {
        self.issues.push(Issue {
            severity,
            kind,
            topic,
            language,
            message,
        });
    }
}

fn raw_problem(report: &mut CheckReport, p: &RawProblem) {
    let topic = |iri: &str| Some(rdf::local_name(iri).to_owned());
    match p {
        RawProblem::NotALiteral { subject, property } => report.push(
            Severity::Error,
            IssueKind::NotALiteral,
            topic(subject),
            None,
            format!("{property} must be a literal, not an IRI or blank node"),
        ),
        RawProblem::BadLanguage {
            subject,
            property,
            text,
            tag,
        } => report.push(
            Severity::Warning,
            IssueKind::BadLanguage,
            topic(subject),
            None,
            match tag {
                None => format!("{text:?} ({property}) has no language tag: ignored"),
                Some(tag) => format!("{text:?} ({property}) is @{tag}, neither en nor it: ignored"),
            },
        ),
        RawProblem::UnknownProperty { subject, property } => report.push(
            Severity::Warning,
            IssueKind::UnknownProperty,
            topic(subject),
            None,
            format!("{property} is not a property of the CAIR schema (typo?)"),
        ),
        RawProblem::NotAClass { subject } => report.push(
            Severity::Error,
            IssueKind::NotAClass,
            Some(subject.clone()),
            None,
            "has topic annotations but is not declared owl:Class: ignored".to_owned(),
        ),
    }
}

fn topic_content(
    report: &mut CheckReport,
    class: &RawSubject,
    shared: &mut HashMap<(Language, String), Vec<String>>,
) {
    let id = rdf::local_name(&class.iri).to_owned();
    for language in Language::ALL {
        let mut push = |severity, kind, message: String| {
            report.push(severity, kind, Some(id.clone()), Some(language), message);
        };
        if !class
            .labels
            .iter()
            .any(|v| v.language == Some(language) && !v.text.trim().is_empty())
        {
            push(
                Severity::Warning,
                IssueKind::MissingLabel,
                "no rdfs:label".to_owned(),
            );
        }
        for property in TopicProperty::ALL {
            let values: Vec<&str> = class
                .values(property)
                .iter()
                .filter(|v| v.language == Some(language))
                .map(|v| v.text.as_str())
                .collect();
            let usable = values.iter().filter(|v| !v.trim().is_empty()).count();
            let (missing, what) = match property {
                TopicProperty::Keyword => (IssueKind::MissingKeywords, "keywords"),
                TopicProperty::Question => (IssueKind::MissingQuestions, "questions"),
                TopicProperty::PositiveReply => {
                    (IssueKind::MissingPositiveReplies, "positive replies")
                }
                TopicProperty::NegativeReply => {
                    (IssueKind::MissingNegativeReplies, "negative replies")
                }
            };
            if usable == 0 {
                push(Severity::Error, missing, format!("no {what}"));
            } else if usable == 1 && property != TopicProperty::Keyword {
                push(
                    Severity::Info,
                    IssueKind::FewSentences,
                    format!("only one of the {what}"),
                );
            }
            let mut seen: Vec<String> = Vec::new();
            for value in values {
                let trimmed = value.trim();
                if trimmed.is_empty() {
                    push(
                        Severity::Error,
                        IssueKind::EmptyValue,
                        format!("empty string in {what}"),
                    );
                    continue;
                }
                if trimmed.len() != value.len() {
                    push(
                        Severity::Warning,
                        IssueKind::Whitespace,
                        format!("{value:?} has leading or trailing whitespace"),
                    );
                }
                if property == TopicProperty::Keyword {
                    let normal = normalize(trimmed);
                    if normal.is_empty() {
                        push(
                            Severity::Error,
                            IssueKind::KeywordWithoutWords,
                            format!("keyword {value:?} has no letters or digits"),
                        );
                        continue;
                    }
                    if seen.contains(&normal) {
                        push(
                            Severity::Warning,
                            IssueKind::DuplicateKeyword,
                            format!("keyword {value:?} repeated"),
                        );
                        continue;
                    }
                    let topics = shared.entry((language, normal.clone())).or_default();
                    if !topics.contains(&id) {
                        topics.push(id.clone());
                    }
                    seen.push(normal);
                } else {
                    if seen.iter().any(|s| s == trimmed) {
                        push(
                            Severity::Warning,
                            IssueKind::DuplicateSentence,
                            format!("{trimmed:?} repeated"),
                        );
                        continue;
                    }
                    seen.push(trimmed.to_owned());
                    if let Some(problem) = unbalanced(trimmed) {
                        push(
                            Severity::Error,
                            IssueKind::UnbalancedMarkup,
                            format!("{trimmed:?}: {problem}"),
                        );
                    }
                    if trimmed.contains('$') {
                        push(
                            Severity::Warning,
                            IssueKind::Placeholder,
                            format!(
                                "{trimmed:?} contains '$': the Dialogue Manager adds the addressing"
                            ),
                        );
                    }
                    if language == Language::En && trimmed.contains('ə') {
                        push(
                            Severity::Warning,
                            IssueKind::SchwaInEnglish,
                            format!("{trimmed:?} contains 'ə', which is for Italian endings"),
                        );
                    }
                }
            }
        }
    }
}

/// What is unbalanced in a sentence: brackets must nest, straight double quotes pair up.
fn unbalanced(text: &str) -> Option<String> {
    let mut stack = Vec::new();
    for c in text.chars() {
        match c {
            '(' | '[' | '{' | '<' | '«' | '“' => stack.push(c),
            ')' | ']' | '}' | '>' | '»' | '”' => {
                let open = match c {
                    ')' => '(',
                    ']' => '[',
                    '}' => '{',
                    '>' => '<',
                    '»' => '«',
                    _ => '“',
                };
                if stack.pop() != Some(open) {
                    return Some(format!("'{c}' without a matching '{open}'"));
                }
            }
            _ => {}
        }
    }
    if let Some(open) = stack.pop() {
        return Some(format!("'{open}' is never closed"));
    }
    if text.matches('"').count() % 2 == 1 {
        return Some("odd number of '\"'".to_owned());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markup() {
        assert_eq!(unbalanced("Do you like (pizza)?"), None);
        assert_eq!(unbalanced("He said \"hi\" «ciao»"), None);
        assert!(unbalanced("Do you like (pizza?").is_some());
        assert!(unbalanced("Do you like pizza)?").is_some());
        assert!(unbalanced("([)]").is_some());
        assert!(unbalanced("say \"hi").is_some());
        assert!(unbalanced("<b bold").is_some());
    }
}
