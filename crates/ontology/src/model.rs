//! The in-memory ontology: topics, their sentences, the tree, navigation and distance.

use std::collections::HashMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::OntologyError;
use crate::language::{Language, PerLanguage};
use crate::matching::{Matcher, Polarity, TopicMatch};
use crate::rdf::{self, Format, RawDocument, TopicProperty};

/// What a sentence is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SentenceKind {
    /// A question the robot asks about the topic (`cair:question`).
    Question,
    /// What the robot says after a positive answer (`cair:positiveReply`).
    PositiveReply,
    /// What the robot says after a negative answer (`cair:negativeReply`).
    NegativeReply,
}

impl SentenceKind {
    /// The three kinds.
    pub const ALL: [SentenceKind; 3] = [
        SentenceKind::Question,
        SentenceKind::PositiveReply,
        SentenceKind::NegativeReply,
    ];

    /// The code used in sentence ids: `q`, `pos`, `neg`.
    pub fn code(self) -> &'static str {
        match self {
            SentenceKind::Question => "q",
            SentenceKind::PositiveReply => "pos",
            SentenceKind::NegativeReply => "neg",
        }
    }

    fn property(self) -> TopicProperty {
        match self {
            SentenceKind::Question => TopicProperty::Question,
            SentenceKind::PositiveReply => TopicProperty::PositiveReply,
            SentenceKind::NegativeReply => TopicProperty::NegativeReply,
        }
    }

    /// The reply kind for an answer of this polarity (`None` for an uncertain answer).
    pub fn reply_for(polarity: Polarity) -> Option<SentenceKind> {
        match polarity {
            Polarity::Positive => Some(SentenceKind::PositiveReply),
            Polarity::Negative => Some(SentenceKind::NegativeReply),
            Polarity::Uncertain => None,
        }
    }
}

/// A sentence of a topic, with its stable id.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sentence {
    /// `<topic>/<q|pos|neg>/<en|it>/<8 hex digits>`: the digits are the FNV-1a 32-bit hash of the
    /// text, so the id survives reordering and re-saving the file and changes only with the text.
    pub id: String,
    /// The id of the topic it belongs to.
    pub topic: String,
    /// Question or reply.
    pub kind: SentenceKind,
    /// Its language.
    pub language: Language,
    /// The text as written in the ontology (trimmed); Italian may contain `ə`.
    pub text: String,
}

/// A conversation topic: one `owl:Class` of the ontology.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Topic {
    /// The IRI's local name (`Football`): what the dialogue state stores as `topic`.
    pub id: String,
    /// The class IRI.
    pub iri: String,
    /// `rdfs:label` per language (the first one given), if any.
    pub labels: PerLanguage<Option<String>>,
    /// The parent topic's id (`None` for a root, i.e. a direct subclass of `owl:Thing`).
    pub parent: Option<String>,
    /// The children's ids, in document order.
    pub children: Vec<String>,
    /// Edges from the root of its tree: 0 for a root.
    pub depth: u32,
    /// Keywords as written (trimmed, without repeats), per language.
    pub keywords: PerLanguage<Vec<String>>,
    /// Questions the robot can ask, per language.
    pub questions: PerLanguage<Vec<Sentence>>,
    /// Replies to a positive answer, per language.
    pub positive_replies: PerLanguage<Vec<Sentence>>,
    /// Replies to a negative answer, per language.
    pub negative_replies: PerLanguage<Vec<Sentence>>,
}

impl Topic {
    /// The label in `language`, else in the other language, else the id.
    pub fn label(&self, language: Language) -> &str {
        self.labels
            .get(language)
            .as_deref()
            .or(self.labels.get(language.other()).as_deref())
            .unwrap_or(&self.id)
    }

    /// The sentences of one kind in one language, in document order.
    pub fn sentences(&self, kind: SentenceKind, language: Language) -> &[Sentence] {
        match kind {
            SentenceKind::Question => self.questions.get(language),
            SentenceKind::PositiveReply => self.positive_replies.get(language),
            SentenceKind::NegativeReply => self.negative_replies.get(language),
        }
    }

    fn sentences_mut(&mut self, kind: SentenceKind, language: Language) -> &mut Vec<Sentence> {
        match kind {
            SentenceKind::Question => self.questions.get_mut(language),
            SentenceKind::PositiveReply => self.positive_replies.get_mut(language),
            SentenceKind::NegativeReply => self.negative_replies.get_mut(language),
        }
    }
}

/// The loaded ontology, immutable, with its lookup tables built once at load time.
#[derive(Debug, Clone)]
pub struct Ontology {
    iri: Option<String>,
    topics: Vec<Topic>,
    by_id: HashMap<String, usize>,
    parent: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
    roots: Vec<usize>,
    /// Sentence id -> (topic index, kind, language, position).
    sentences: HashMap<String, (usize, SentenceKind, Language, usize)>,
    /// Answer vocabulary per polarity (Positive, Negative, Uncertain) and language.
    answers: [PerLanguage<Vec<String>>; 3],
    matcher: Matcher,
}

/// The tree as read, with the structural problems found. Problems are repaired so the rest can
/// still be checked: the first declared parent is kept, a dangling parent or the edge closing a
/// cycle is dropped.
pub(crate) struct Structure {
    /// Indices into `RawDocument::subjects` of the topic classes, in document order.
    pub(crate) subjects: Vec<usize>,
    pub(crate) ids: Vec<String>,
    pub(crate) parent: Vec<Option<usize>>,
    pub(crate) problems: Vec<OntologyError>,
}

impl Structure {
    pub(crate) fn new(doc: &RawDocument) -> Structure {
        let subjects: Vec<usize> = doc
            .subjects
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_class && s.iri != rdf::OWL_THING)
            .map(|(i, _)| i)
            .collect();
        let mut problems = Vec::new();
        if subjects.is_empty() {
            problems.push(OntologyError::NoTopics);
        }
        let ids: Vec<String> = subjects
            .iter()
            .map(|&s| rdf::local_name(&doc.subjects[s].iri).to_owned())
            .collect();
        let mut by_id: HashMap<&str, usize> = HashMap::new();
        for (i, id) in ids.iter().enumerate() {
            if let Some(&first) = by_id.get(id.as_str()) {
                problems.push(OntologyError::DuplicateTopicId {
                    id: id.clone(),
                    first: doc.subjects[subjects[first]].iri.clone(),
                    second: doc.subjects[subjects[i]].iri.clone(),
                });
            } else {
                by_id.insert(id, i);
            }
        }
        let by_iri: HashMap<&str, usize> = subjects
            .iter()
            .enumerate()
            .map(|(i, &s)| (doc.subjects[s].iri.as_str(), i))
            .collect();
        let mut parent = vec![None; subjects.len()];
        for (i, &s) in subjects.iter().enumerate() {
            let raw = &doc.subjects[s];
            if raw.parents.len() > 1 {
                problems.push(OntologyError::MultipleParents {
                    topic: ids[i].clone(),
                    parents: raw.parents.clone(),
                });
            }
            if let Some(p) = raw.parents.first() {
                match by_iri.get(p.as_str()) {
                    Some(&pi) => parent[i] = Some(pi),
                    None => problems.push(OntologyError::DanglingParent {
                        topic: ids[i].clone(),
                        parent: p.clone(),
                    }),
                }
            }
        }
        // Cycle search: walk up from each topic; meeting the current walk again closes a cycle.
        let mut state = vec![0u8; subjects.len()]; // 0 unseen, 1 on the current walk, 2 done
        for start in 0..subjects.len() {
            let mut path = Vec::new();
            let mut at = Some(start);
            while let Some(i) = at {
                match state[i] {
                    2 => break,
                    1 => {
                        let from = path.iter().position(|&p| p == i).unwrap_or(0);
                        let mut cycle: Vec<String> = path[from..]
                            .iter()
                            .map(|&p: &usize| ids[p].clone())
                            .collect();
                        cycle.push(ids[i].clone());
                        problems.push(OntologyError::Cycle { topics: cycle });
                        if let Some(&last) = path.last() {
                            parent[last] = None;
                        }
                        break;
                    }
                    _ => {
                        state[i] = 1;
                        path.push(i);
                        at = parent[i];
                    }
                }
            }
            for p in path {
                state[p] = 2;
            }
        }
        Structure {
            subjects,
            ids,
            parent,
            problems,
        }
    }
}

impl Ontology {
    /// Loads an ontology from bytes in the given syntax.
    pub fn from_bytes(data: &[u8], format: Format) -> Result<Ontology, OntologyError> {
        let triples = rdf::parse(data, format)?;
        let doc = RawDocument::from_triples(&triples);
        let mut structure = Structure::new(&doc);
        if !structure.problems.is_empty() {
            return Err(structure.problems.swap_remove(0));
        }
        Ok(Ontology::assemble(&doc, structure))
    }

    /// Loads an ontology from text in the given syntax.
    pub fn from_text(text: &str, format: Format) -> Result<Ontology, OntologyError> {
        Ontology::from_bytes(text.as_bytes(), format)
    }

    /// Loads an ontology file, its syntax told by the extension (`.ttl`, `.owl`/`.rdf`/`.xml`, `.nt`).
    pub fn from_path(path: impl AsRef<Path>) -> Result<Ontology, OntologyError> {
        let path = path.as_ref();
        let format = Format::from_path(path).ok_or_else(|| OntologyError::UnknownFormat {
            path: path.to_owned(),
        })?;
        Ontology::from_path_with_format(path, format)
    }

    /// Loads an ontology file in the given syntax, whatever its extension.
    pub fn from_path_with_format(
        path: impl AsRef<Path>,
        format: Format,
    ) -> Result<Ontology, OntologyError> {
        let path = path.as_ref();
        Ontology::from_bytes(&rdf::read_file(path)?, format)
    }

    /// Builds the model from a (possibly repaired) structure. Never fails: empty values are left
    /// out, repeated keywords and sentences kept once.
    pub(crate) fn assemble(doc: &RawDocument, structure: Structure) -> Ontology {
        let Structure {
            subjects,
            ids,
            parent,
            problems: _,
        } = structure;
        let n = subjects.len();
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (i, p) in parent.iter().enumerate() {
            match p {
                Some(p) => children[*p].push(i),
                None => roots.push(i),
            }
        }
        let mut depth = vec![0u32; n];
        let mut stack: Vec<usize> = roots.clone();
        while let Some(i) = stack.pop() {
            for &c in &children[i] {
                depth[c] = depth[i] + 1;
                stack.push(c);
            }
        }
        let mut topics = Vec::with_capacity(n);
        let mut sentences = HashMap::new();
        for (i, &s) in subjects.iter().enumerate() {
            let raw = &doc.subjects[s];
            let mut labels = PerLanguage::<Option<String>>::default();
            for v in &raw.labels {
                if let Some(l) = v.language
                    && labels.get(l).is_none()
                    && !v.text.trim().is_empty()
                {
                    *labels.get_mut(l) = Some(v.text.trim().to_owned());
                }
            }
            let mut keywords = PerLanguage::<Vec<String>>::default();
            for v in raw.values(TopicProperty::Keyword) {
                let text = v.text.trim();
                if let Some(l) = v.language
                    && !text.is_empty()
                    && !keywords.get(l).iter().any(|k| k == text)
                {
                    keywords.get_mut(l).push(text.to_owned());
                }
            }
            let mut topic = Topic {
                id: ids[i].clone(),
                iri: raw.iri.clone(),
                labels,
                parent: parent[i].map(|p| ids[p].clone()),
                children: children[i].iter().map(|&c| ids[c].clone()).collect(),
                depth: depth[i],
                keywords,
                questions: PerLanguage::default(),
                positive_replies: PerLanguage::default(),
                negative_replies: PerLanguage::default(),
            };
            let topic_id = topic.id.clone();
            for kind in SentenceKind::ALL {
                for v in raw.values(kind.property()) {
                    let text = v.text.trim();
                    let Some(language) = v.language else { continue };
                    let list = topic.sentences_mut(kind, language);
                    if text.is_empty() || list.iter().any(|s| s.text == text) {
                        continue;
                    }
                    let base = format!(
                        "{}/{}/{}/{:08x}",
                        topic_id,
                        kind.code(),
                        language.code(),
                        fnv1a(text)
                    );
                    // A hash collision inside one topic gets a suffix, in document order.
                    let mut id = base.clone();
                    let mut k = 2;
                    while sentences.contains_key(&id) {
                        id = format!("{base}-{k}");
                        k += 1;
                    }
                    sentences.insert(id.clone(), (i, kind, language, list.len()));
                    list.push(Sentence {
                        id,
                        topic: topic_id.clone(),
                        kind,
                        language,
                        text: text.to_owned(),
                    });
                }
            }
            topics.push(topic);
        }
        let mut answers: [PerLanguage<Vec<String>>; 3] = Default::default();
        let ontology_first = doc
            .subjects
            .iter()
            .filter(|s| s.is_ontology)
            .chain(doc.subjects.iter().filter(|s| !s.is_ontology));
        for s in ontology_first {
            for (polarity, v) in &s.answers {
                let text = v.text.trim();
                if let Some(l) = v.language
                    && !text.is_empty()
                {
                    let list = answers[*polarity as usize].get_mut(l);
                    if !list.iter().any(|a| a == text) {
                        list.push(text.to_owned());
                    }
                }
            }
        }
        let by_id = ids
            .iter()
            .enumerate()
            .rev() // so the first of duplicate ids wins
            .map(|(i, id)| (id.clone(), i))
            .collect();
        let matcher = Matcher::new(&topics, &answers);
        let iri = doc
            .subjects
            .iter()
            .find(|s| s.is_ontology)
            .map(|s| s.iri.clone());
        Ontology {
            iri,
            topics,
            by_id,
            parent,
            children,
            roots,
            sentences,
            answers,
            matcher,
        }
    }

    /// The `owl:Ontology` IRI, if declared.
    pub fn iri(&self) -> Option<&str> {
        self.iri.as_deref()
    }

    /// All topics, in document order.
    pub fn topics(&self) -> &[Topic] {
        &self.topics
    }

    fn index(&self, id: &str) -> Option<usize> {
        self.by_id
            .get(id)
            .or_else(|| self.by_id.get(rdf::local_name(id)))
            .copied()
    }

    /// The topic with this id (or full IRI).
    pub fn topic(&self, id: &str) -> Option<&Topic> {
        self.index(id).map(|i| &self.topics[i])
    }

    /// The topics without a parent (direct subclasses of `owl:Thing`), in document order.
    pub fn roots(&self) -> Vec<&Topic> {
        self.roots.iter().map(|&i| &self.topics[i]).collect()
    }

    /// The parent of a topic (`None` for a root or an unknown id).
    pub fn parent(&self, id: &str) -> Option<&Topic> {
        let i = self.index(id)?;
        self.parent[i].map(|p| &self.topics[p])
    }

    /// The children of a topic, in document order (empty for a leaf or an unknown id).
    pub fn children(&self, id: &str) -> Vec<&Topic> {
        self.index(id)
            .map(|i| self.children[i].iter().map(|&c| &self.topics[c]).collect())
            .unwrap_or_default()
    }

    /// The other topics with the same parent (the other roots, for a root), in document order.
    pub fn siblings(&self, id: &str) -> Vec<&Topic> {
        let Some(i) = self.index(id) else {
            return Vec::new();
        };
        let family = match self.parent[i] {
            Some(p) => &self.children[p],
            None => &self.roots,
        };
        family
            .iter()
            .filter(|&&s| s != i)
            .map(|&s| &self.topics[s])
            .collect()
    }

    /// The ancestors of a topic, parent first, root last.
    pub fn ancestors(&self, id: &str) -> Vec<&Topic> {
        let mut out = Vec::new();
        let mut at = self.index(id).and_then(|i| self.parent[i]);
        while let Some(p) = at {
            out.push(&self.topics[p]);
            at = self.parent[p];
        }
        out
    }

    /// The depth of a topic: 0 for a root.
    pub fn depth(&self, id: &str) -> Option<u32> {
        self.topic(id).map(|t| t.depth)
    }

    /// The number of levels of the tree: the largest depth plus one (0 when there are no topics).
    pub fn levels(&self) -> u32 {
        self.topics.iter().map(|t| t.depth + 1).max().unwrap_or(0)
    }

    /// Topic distance for the statistics: see [`Ontology::try_distance`]; 0 when either topic is
    /// empty or unknown, since no topic shift can be measured (so the Hub can always update its
    /// running mean, whose count the client has already incremented).
    pub fn distance(&self, a: &str, b: &str) -> u32 {
        self.try_distance(a, b).unwrap_or(0)
    }

    /// The number of `rdfs:subClassOf` edges on the tree path between two topics through their
    /// lowest common ancestor: 0 for the same topic, 1 parent-child, 2 siblings or
    /// grandparent-grandchild. Topics of different root trees are joined through `owl:Thing`, so
    /// two roots are at distance 2. `None` when either id is empty or unknown.
    pub fn try_distance(&self, a: &str, b: &str) -> Option<u32> {
        let a = self.index(a)?;
        let b = self.index(b)?;
        Some(self.distance_idx(a, b))
    }

    fn distance_idx(&self, a: usize, b: usize) -> u32 {
        let depth = |i: usize| self.topics[i].depth;
        let (mut x, mut y, mut d) = (a, b, 0);
        while depth(x) > depth(y) {
            let Some(p) = self.parent[x] else { break };
            x = p;
            d += 1;
        }
        while depth(y) > depth(x) {
            let Some(p) = self.parent[y] else { break };
            y = p;
            d += 1;
        }
        while x != y {
            match (self.parent[x], self.parent[y]) {
                (Some(px), Some(py)) => {
                    x = px;
                    y = py;
                    d += 2;
                }
                // Two different roots: one edge each up to owl:Thing.
                _ => return d + 2,
            }
        }
        d
    }

    /// The other topics, with their distance, in the order for a topic switch that stays on
    /// subject: children, then siblings, then deeper descendants, then everything else (parent
    /// and ancestors included); within each group by distance, then document order. When `from`
    /// is empty or unknown, every topic by depth (roots first), distance counted from `owl:Thing`.
    pub fn topics_near(&self, from: &str) -> Vec<(&Topic, u32)> {
        let Some(f) = self.index(from) else {
            let mut all: Vec<(usize, u32)> = (0..self.topics.len())
                .map(|i| (i, self.topics[i].depth + 1))
                .collect();
            all.sort_by_key(|&(i, d)| (d, i));
            return all.into_iter().map(|(i, d)| (&self.topics[i], d)).collect();
        };
        let is_descendant = |mut i: usize| {
            while let Some(p) = self.parent[i] {
                if p == f {
                    return true;
                }
                i = p;
            }
            false
        };
        let mut near: Vec<(usize, u32, u8)> = (0..self.topics.len())
            .filter(|&i| i != f)
            .map(|i| {
                let group = if self.parent[i] == Some(f) {
                    0
                } else if self.parent[i] == self.parent[f] {
                    1
                } else if is_descendant(i) {
                    2
                } else {
                    3
                };
                (i, self.distance_idx(f, i), group)
            })
            .collect();
        near.sort_by_key(|&(i, d, group)| (group, d, i));
        near.into_iter()
            .map(|(i, d, _)| (&self.topics[i], d))
            .collect()
    }

    /// The sentence with this id.
    pub fn sentence(&self, id: &str) -> Option<&Sentence> {
        let &(t, kind, language, k) = self.sentences.get(id)?;
        self.topics[t].sentences(kind, language).get(k)
    }

    /// The sentences of a topic of one kind in one language (empty for an unknown topic).
    pub fn sentences(&self, topic: &str, kind: SentenceKind, language: Language) -> &[Sentence] {
        self.topic(topic)
            .map(|t| t.sentences(kind, language))
            .unwrap_or_default()
    }

    /// The replies of a topic to an answer of this polarity (empty for an uncertain answer or
    /// an unknown topic).
    pub fn replies(&self, topic: &str, polarity: Polarity, language: Language) -> &[Sentence] {
        match SentenceKind::reply_for(polarity) {
            Some(kind) => self.sentences(topic, kind, language),
            None => &[],
        }
    }

    /// The questions of a topic not yet asked, in document order: `is_asked` gets sentence ids.
    pub fn unasked_questions<'a, F>(
        &'a self,
        topic: &str,
        language: Language,
        is_asked: F,
    ) -> impl Iterator<Item = &'a Sentence> + 'a
    where
        F: Fn(&str) -> bool + 'a,
    {
        self.sentences(topic, SentenceKind::Question, language)
            .iter()
            .filter(move |s| !is_asked(&s.id))
    }

    /// The first question not yet asked, of `from` itself or else of the nearest topic in
    /// [`Ontology::topics_near`] order (children, siblings, ...): the Dialogue Manager's topic switch. `None` when every
    /// question of the language has been asked.
    pub fn next_question<F>(&self, from: &str, language: Language, is_asked: F) -> Option<&Sentence>
    where
        F: Fn(&str) -> bool,
    {
        let own = self
            .topic(from)
            .into_iter()
            .flat_map(|t| t.sentences(SentenceKind::Question, language));
        let near = self
            .topics_near(from)
            .into_iter()
            .flat_map(|(t, _)| t.sentences(SentenceKind::Question, language));
        own.chain(near).find(|s| !is_asked(&s.id))
    }

    /// The best matching topic for a user sentence; see [`crate::matching`] for the rules.
    pub fn match_topic(&self, text: &str, language: Language) -> Option<TopicMatch<'_>> {
        self.matcher.best(&self.topics, text, language)
    }

    /// Every matching topic, best first, for the first language with a match (`language`, then
    /// the other).
    pub fn match_topics(&self, text: &str, language: Language) -> Vec<TopicMatch<'_>> {
        self.matcher.ranked(&self.topics, text, language)
    }

    /// Whether an answer is positive, negative or uncertain, by the answer vocabulary
    /// (`cair:yesExpression`, `cair:noExpression`, `cair:dontKnowExpression`): the leftmost
    /// longest expression decides; `language` is searched first, then the other. `None` when no
    /// expression occurs. Accents are folded as everywhere, so `si` counts as `sì`.
    pub fn classify_answer(&self, text: &str, language: Language) -> Option<Polarity> {
        self.matcher.classify(text, language)
    }

    /// The answer expressions of one polarity in one language, as written.
    pub fn answer_expressions(&self, polarity: Polarity, language: Language) -> &[String] {
        self.answers[polarity as usize].get(language)
    }
}

/// 32-bit FNV-1a: tiny, stable across platforms and Rust versions (unlike `DefaultHasher`).
fn fnv1a(text: &str) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for b in text.bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_known_values() {
        // Reference values of FNV-1a 32.
        assert_eq!(fnv1a(""), 0x811c_9dc5);
        assert_eq!(fnv1a("a"), 0xe40c_292c);
        assert_eq!(fnv1a("foobar"), 0xbf9c_f968);
    }
}
