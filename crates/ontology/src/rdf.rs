//! RDF parsing (Turtle, RDF/XML, N-Triples) and extraction of our schema from the triples.

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use oxrdf::{NamedOrBlankNode, Term, Triple};
use serde::{Deserialize, Serialize};

use crate::error::OntologyError;
use crate::language::Language;

/// The namespace of the CAIR topic ontology: topics and annotation properties.
pub const CAIR_NS: &str = "https://w3id.org/cair-rs/topics#";

pub(crate) const RDF_TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
pub(crate) const RDFS_SUBCLASS_OF: &str = "http://www.w3.org/2000/01/rdf-schema#subClassOf";
pub(crate) const RDFS_LABEL: &str = "http://www.w3.org/2000/01/rdf-schema#label";
pub(crate) const OWL_CLASS: &str = "http://www.w3.org/2002/07/owl#Class";
pub(crate) const OWL_THING: &str = "http://www.w3.org/2002/07/owl#Thing";
pub(crate) const OWL_ONTOLOGY: &str = "http://www.w3.org/2002/07/owl#Ontology";

/// An RDF syntax the loader reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Format {
    /// Turtle (`.ttl`).
    Turtle,
    /// RDF/XML (`.owl`, `.rdf`, `.xml`), what Protégé saves by default.
    RdfXml,
    /// N-Triples (`.nt`).
    NTriples,
}

impl Format {
    /// The syntax named by a file extension (case-insensitive, without the dot).
    pub fn from_extension(extension: &str) -> Option<Format> {
        match extension.to_ascii_lowercase().as_str() {
            "ttl" | "turtle" => Some(Format::Turtle),
            "owl" | "rdf" | "xml" | "rdfxml" => Some(Format::RdfXml),
            "nt" => Some(Format::NTriples),
            _ => None,
        }
    }

    /// The syntax named by the extension of `path`.
    pub fn from_path(path: &Path) -> Option<Format> {
        Format::from_extension(path.extension()?.to_str()?)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Turtle => "Turtle",
            Format::RdfXml => "RDF/XML",
            Format::NTriples => "N-Triples",
        })
    }
}

/// Parses the whole input; the first syntax error stops it.
pub(crate) fn parse(data: &[u8], format: Format) -> Result<Vec<Triple>, OntologyError> {
    let mut triples = Vec::new();
    let turtle_error = |e: oxttl::TurtleSyntaxError| {
        let at = e.location().start;
        OntologyError::Syntax {
            format,
            line: Some(at.line + 1),
            column: Some(at.column + 1),
            message: e.message().to_owned(),
        }
    };
    match format {
        Format::Turtle => {
            for t in oxttl::TurtleParser::new().for_slice(data) {
                triples.push(t.map_err(turtle_error)?);
            }
        }
        Format::NTriples => {
            for t in oxttl::NTriplesParser::new().for_slice(data) {
                triples.push(t.map_err(turtle_error)?);
            }
        }
        Format::RdfXml => {
            check_entity_expansion(data)?;
            let mut parser = oxrdfxml::RdfXmlParser::new().for_slice(data);
            while let Some(t) = parser.next() {
                match t {
                    Ok(t) => triples.push(t),
                    Err(e) => {
                        // The RDF/XML parser gives no location: use where it stopped reading.
                        let offset = usize::try_from(parser.buffer_position())
                            .unwrap_or(usize::MAX)
                            .min(data.len());
                        let (line, column) = line_column(&data[..offset]);
                        return Err(OntologyError::Syntax {
                            format,
                            line: Some(line),
                            column: Some(column),
                            message: e.to_string(),
                        });
                    }
                }
            }
        }
    }
    Ok(triples)
}

/// The largest ontology file read, in bytes (the shipped one is about 160 kB): a larger one,
/// or an endless one (`/dev/zero`), is refused instead of read into memory whole.
pub const MAX_ONTOLOGY_BYTES: u64 = 64 << 20;

/// Reads an ontology file of at most [`MAX_ONTOLOGY_BYTES`].
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, OntologyError> {
    use std::io::Read as _;
    let io = |source| OntologyError::Io {
        path: path.to_owned(),
        source,
    };
    let mut data = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_ONTOLOGY_BYTES + 1)
        .read_to_end(&mut data)
        .map_err(io)?;
    if data.len() as u64 > MAX_ONTOLOGY_BYTES {
        return Err(OntologyError::TooLarge {
            path: path.to_owned(),
            limit: MAX_ONTOLOGY_BYTES,
        });
    }
    Ok(data)
}

/// The most bytes the entities of an RDF/XML document may expand to, declarations and
/// references together. Protégé declares one entity per namespace (a few dozen bytes, used
/// thousands of times); nested entities (the "billion laughs") make a kilobyte expand to
/// gigabytes, which the RDF/XML parser builds in memory.
pub const MAX_ENTITY_EXPANSION: u64 = 16 << 20;

/// Refuses an RDF/XML document whose `<!ENTITY` declarations would expand beyond
/// [`MAX_ENTITY_EXPANSION`], before the parser expands them. Declarations are read as the
/// parser reads them (`<!ENTITY name "value">`, each value's references to earlier entities
/// expanded); every `&name;` of the document counts, so the sum is an upper bound.
fn check_entity_expansion(data: &[u8]) -> Result<(), OntologyError> {
    let too_large = |offset: usize, what: String| {
        let (line, column) = line_column(&data[..offset]);
        OntologyError::Syntax {
            format: Format::RdfXml,
            line: Some(line),
            column: Some(column),
            message: format!("{what}: entities may expand to at most {MAX_ENTITY_EXPANSION} bytes"),
        }
    };
    const DECLARATION: &[u8] = b"<!ENTITY";
    let mut sizes: HashMap<&[u8], u64> = HashMap::new();
    let mut total: u64 = 0;
    let mut at = 0;
    while let Some(found) = find(&data[at..], DECLARATION) {
        let start = at + found;
        at = start + DECLARATION.len();
        let Some((name, value)) = entity_declaration(&data[at..]) else {
            continue; // the parser says what is wrong with it
        };
        let size = expanded_size(value, &sizes);
        total = total.saturating_add(size);
        if size > MAX_ENTITY_EXPANSION || total > MAX_ENTITY_EXPANSION {
            let name = String::from_utf8_lossy(name);
            return Err(too_large(
                start,
                format!("entity {name:?} expands too much"),
            ));
        }
        sizes.insert(name, size);
    }
    if sizes.is_empty() {
        return Ok(());
    }
    let mut at = 0;
    while let Some(found) = data[at..].iter().position(|&b| b == b'&') {
        let start = at + found;
        at = start + 1;
        let Some((name, _)) = reference(&data[at..]) else {
            continue;
        };
        total = total.saturating_add(sizes.get(name).copied().unwrap_or(0));
        if total > MAX_ENTITY_EXPANSION {
            let name = String::from_utf8_lossy(name);
            return Err(too_large(
                start,
                format!("the references to entities up to this &{name}; expand too much"),
            ));
        }
    }
    Ok(())
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// The name and quoted value of a declaration, from after `<!ENTITY` (`None` for an
/// external one, `SYSTEM "..."`, which the parser refuses).
fn entity_declaration(rest: &[u8]) -> Option<(&[u8], &[u8])> {
    let trim = |s: &[u8]| -> usize { s.iter().take_while(|b| b.is_ascii_whitespace()).count() };
    let mut rest = &rest[trim(rest)..];
    if let Some(after) = rest.strip_prefix(b"%") {
        rest = &after[trim(after)..];
    }
    let name_len = rest.iter().take_while(|b| !b.is_ascii_whitespace()).count();
    let (name, rest) = rest.split_at(name_len);
    // XML quotes a value with either quote character.
    let rest = &rest[trim(rest)..];
    let quote = *rest.first().filter(|&&b| b == b'"' || b == b'\'')?;
    let rest = &rest[1..];
    let end = rest.iter().position(|&b| b == quote)?;
    Some((name, &rest[..end]))
}

/// The name of a reference `&name;`, from after the `&`, and the bytes the reference takes.
fn reference(rest: &[u8]) -> Option<(&[u8], usize)> {
    let name_len = rest
        .iter()
        .take_while(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b':'))
        .count();
    (name_len > 0 && rest.get(name_len) == Some(&b';')).then(|| (&rest[..name_len], name_len + 2))
}

/// The length of an entity's value with its references to known entities expanded.
fn expanded_size(value: &[u8], sizes: &HashMap<&[u8], u64>) -> u64 {
    let mut size = value.len() as u64;
    let mut at = 0;
    while let Some(found) = value[at..].iter().position(|&b| b == b'&') {
        at += found + 1;
        if let Some((name, taken)) = reference(&value[at..])
            && let Some(&inner) = sizes.get(name)
        {
            size = size.saturating_add(inner).saturating_sub(taken as u64);
        }
    }
    size
}

/// 1-based line and column (in characters) of the end of `before`.
fn line_column(before: &[u8]) -> (u64, u64) {
    let text = String::from_utf8_lossy(before);
    let line = text.matches('\n').count() as u64 + 1;
    let last = text.rsplit('\n').next().unwrap_or_default();
    (line, last.chars().count() as u64 + 1)
}

/// The local name of an IRI: after the last `#`, else after the last `/`; the whole IRI when that
/// is empty.
pub(crate) fn local_name(iri: &str) -> &str {
    let local = match iri.rfind('#') {
        Some(i) => &iri[i + 1..],
        None => iri.rsplit('/').next().unwrap_or(iri),
    };
    if local.is_empty() { iri } else { local }
}

/// The topic annotation properties: `cair:<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum TopicProperty {
    Keyword,
    Question,
    PositiveReply,
    NegativeReply,
}

impl TopicProperty {
    pub(crate) const ALL: [TopicProperty; 4] = [
        TopicProperty::Keyword,
        TopicProperty::Question,
        TopicProperty::PositiveReply,
        TopicProperty::NegativeReply,
    ];

    pub(crate) fn local(self) -> &'static str {
        match self {
            TopicProperty::Keyword => "keyword",
            TopicProperty::Question => "question",
            TopicProperty::PositiveReply => "positiveReply",
            TopicProperty::NegativeReply => "negativeReply",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The answer vocabulary properties, annotations of the `owl:Ontology`.
pub(crate) const ANSWER_PROPERTIES: [(&str, crate::Polarity); 3] = [
    ("yesExpression", crate::Polarity::Positive),
    ("noExpression", crate::Polarity::Negative),
    ("dontKnowExpression", crate::Polarity::Uncertain),
];

/// A literal value of an annotation, with its language when it is en or it.
#[derive(Debug, Clone)]
pub(crate) struct Value {
    pub(crate) text: String,
    pub(crate) language: Option<Language>,
    /// The tag as written, for messages (`None`: untagged).
    pub(crate) tag: Option<String>,
}

/// What the triples say about one IRI subject.
#[derive(Debug, Clone, Default)]
pub(crate) struct RawSubject {
    pub(crate) iri: String,
    pub(crate) is_class: bool,
    pub(crate) is_ontology: bool,
    /// `rdfs:subClassOf` IRIs other than `owl:Thing`, in order, without repeats.
    pub(crate) parents: Vec<String>,
    pub(crate) labels: Vec<Value>,
    /// Indexed by `TopicProperty as usize`.
    pub(crate) properties: [Vec<Value>; 4],
    /// `(polarity, value)` of the answer vocabulary.
    pub(crate) answers: Vec<(crate::Polarity, Value)>,
}

impl RawSubject {
    pub(crate) fn values(&self, property: TopicProperty) -> &[Value] {
        &self.properties[property.index()]
    }

    fn has_topic_annotations(&self) -> bool {
        self.properties.iter().any(|v| !v.is_empty())
    }
}

/// A problem found while reading the triples; `check` reports these, loading ignores the value.
#[derive(Debug, Clone)]
pub(crate) enum RawProblem {
    /// A cair: annotation whose value is an IRI or blank node instead of a literal.
    NotALiteral { subject: String, property: String },
    /// A literal without a language tag, or with one that is neither en nor it.
    BadLanguage {
        subject: String,
        property: String,
        text: String,
        tag: Option<String>,
    },
    /// A property in our namespace that we do not know (a typo?).
    UnknownProperty { subject: String, property: String },
    /// Topic annotations on an IRI that is not declared `owl:Class`.
    NotAClass { subject: String },
}

/// All subjects of the document, in first-appearance order.
#[derive(Debug, Default)]
pub(crate) struct RawDocument {
    pub(crate) subjects: Vec<RawSubject>,
    pub(crate) problems: Vec<RawProblem>,
}

impl RawDocument {
    pub(crate) fn from_triples(triples: &[Triple]) -> RawDocument {
        let mut doc = RawDocument::default();
        let mut index: HashMap<String, usize> = HashMap::new();
        for t in triples {
            // Blank-node subjects are OWL axioms and restrictions: nothing of ours lives there.
            let NamedOrBlankNode::NamedNode(subject) = &t.subject else {
                continue;
            };
            let i = *index.entry(subject.as_str().to_owned()).or_insert_with(|| {
                doc.subjects.push(RawSubject {
                    iri: subject.as_str().to_owned(),
                    ..RawSubject::default()
                });
                doc.subjects.len() - 1
            });
            let predicate = t.predicate.as_str();
            let s = &mut doc.subjects[i];
            match predicate {
                RDF_TYPE => match &t.object {
                    Term::NamedNode(n) if n.as_str() == OWL_CLASS => s.is_class = true,
                    Term::NamedNode(n) if n.as_str() == OWL_ONTOLOGY => s.is_ontology = true,
                    _ => {}
                },
                RDFS_SUBCLASS_OF => {
                    // Blank-node superclasses are restrictions, not topics.
                    if let Term::NamedNode(n) = &t.object
                        && n.as_str() != OWL_THING
                        && !s.parents.iter().any(|p| p == n.as_str())
                    {
                        s.parents.push(n.as_str().to_owned());
                    }
                }
                RDFS_LABEL => {
                    if let Some(v) = literal(&t.object) {
                        s.labels.push(v);
                    }
                }
                _ => {
                    let Some(local) = predicate.strip_prefix(CAIR_NS) else {
                        continue;
                    };
                    let topic_property =
                        TopicProperty::ALL.into_iter().find(|p| p.local() == local);
                    let answer = ANSWER_PROPERTIES.iter().find(|(name, _)| *name == local);
                    if topic_property.is_none() && answer.is_none() {
                        doc.problems.push(RawProblem::UnknownProperty {
                            subject: s.iri.clone(),
                            property: predicate.to_owned(),
                        });
                        continue;
                    }
                    let Some(value) = literal(&t.object) else {
                        doc.problems.push(RawProblem::NotALiteral {
                            subject: s.iri.clone(),
                            property: predicate.to_owned(),
                        });
                        continue;
                    };
                    if value.language.is_none() {
                        doc.problems.push(RawProblem::BadLanguage {
                            subject: s.iri.clone(),
                            property: predicate.to_owned(),
                            text: value.text,
                            tag: value.tag,
                        });
                        continue;
                    }
                    if let Some(p) = topic_property {
                        s.properties[p.index()].push(value);
                    } else if let Some((_, polarity)) = answer {
                        s.answers.push((*polarity, value));
                    }
                }
            }
        }
        for s in &doc.subjects {
            // Only topic labels matter: the ontology and its properties may be labelled anyhow.
            for v in s
                .labels
                .iter()
                .filter(|v| s.is_class && v.language.is_none())
            {
                doc.problems.push(RawProblem::BadLanguage {
                    subject: s.iri.clone(),
                    property: RDFS_LABEL.to_owned(),
                    text: v.text.clone(),
                    tag: v.tag.clone(),
                });
            }
            if !s.is_class && s.has_topic_annotations() {
                doc.problems.push(RawProblem::NotAClass {
                    subject: s.iri.clone(),
                });
            }
        }
        doc
    }

    /// The declared topic classes (every `owl:Class` IRI but `owl:Thing`), in document order.
    pub(crate) fn classes(&self) -> impl Iterator<Item = &RawSubject> {
        self.subjects
            .iter()
            .filter(|s| s.is_class && s.iri != OWL_THING)
    }
}

fn literal(term: &Term) -> Option<Value> {
    let Term::Literal(l) = term else {
        return None;
    };
    let tag = l.language().map(str::to_owned);
    Some(Value {
        text: l.value().to_owned(),
        language: tag.as_deref().and_then(Language::from_tag),
        tag,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_names() {
        assert_eq!(
            local_name("https://w3id.org/cair-rs/topics#Football"),
            "Football"
        );
        assert_eq!(local_name("http://example.org/a/Music"), "Music");
        assert_eq!(local_name("http://example.org/a#"), "http://example.org/a#");
    }

    #[test]
    fn formats() {
        assert_eq!(
            Format::from_path(Path::new("a/b.TTL")),
            Some(Format::Turtle)
        );
        assert_eq!(Format::from_path(Path::new("x.owl")), Some(Format::RdfXml));
        assert_eq!(Format::from_path(Path::new("x.nt")), Some(Format::NTriples));
        assert_eq!(Format::from_path(Path::new("x.json")), None);
        assert_eq!(Format::from_path(Path::new("noext")), None);
    }

    #[test]
    fn line_columns() {
        assert_eq!(line_column(b""), (1, 1));
        assert_eq!(line_column(b"ab\ncd"), (2, 3));
    }
}
