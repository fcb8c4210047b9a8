//! Why an ontology could not be loaded.

use std::path::PathBuf;

use crate::rdf::Format;

/// An ontology that cannot be loaded. Content problems that leave the model usable (a topic
/// without Italian questions, a duplicate keyword) do not fail loading: [`crate::check`] reports them.
#[derive(Debug, thiserror::Error)]
pub enum OntologyError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than an ontology may be.
    #[error("{} is larger than {limit} bytes, the most an ontology file may have", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, [`crate::MAX_ONTOLOGY_BYTES`].
        limit: u64,
    },
    /// The file extension does not name a supported RDF syntax.
    #[error("cannot tell the RDF syntax of {} from its extension (use .ttl, .owl, .rdf, .xml or .nt, or give the format)", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The input is not valid RDF in the given syntax.
    #[error("{format} syntax error{}: {message}", location(*line, *column))]
    Syntax {
        /// The syntax the input was parsed as.
        format: Format,
        /// 1-based line of the error, when the parser knows it.
        line: Option<u64>,
        /// 1-based column (in characters) of the error, when the parser knows it.
        column: Option<u64>,
        /// The parser's message.
        message: String,
    },
    /// Valid RDF, but no `owl:Class` is declared: not a topic ontology.
    #[error("no topic found: the document declares no owl:Class (is it a CAIR topic ontology?)")]
    NoTopics,
    /// Two classes with different IRIs have the same local name, which is the topic id.
    #[error("two topics have the id {id:?}: {first} and {second}")]
    DuplicateTopicId {
        /// The shared local name.
        id: String,
        /// The first IRI.
        first: String,
        /// The second IRI.
        second: String,
    },
    /// A topic is `rdfs:subClassOf` more than one topic: the hierarchy must be a tree.
    #[error("topic {topic:?} has several parents ({}): the topic hierarchy must be a tree", parents.join(", "))]
    MultipleParents {
        /// The topic id.
        topic: String,
        /// The parent IRIs.
        parents: Vec<String>,
    },
    /// A topic is `rdfs:subClassOf` an IRI that is not a declared class.
    #[error("topic {topic:?} is a subclass of {parent}, which is not a declared owl:Class")]
    DanglingParent {
        /// The topic id.
        topic: String,
        /// The parent IRI.
        parent: String,
    },
    /// Following `rdfs:subClassOf` from a topic comes back to it.
    #[error("cycle in rdfs:subClassOf: {}", topics.join(" -> "))]
    Cycle {
        /// The topic ids on the cycle, the first repeated at the end.
        topics: Vec<String>,
    },
}

fn location(line: Option<u64>, column: Option<u64>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(" at line {l}, column {c}"),
        (Some(l), None) => format!(" at line {l}"),
        _ => String::new(),
    }
}
