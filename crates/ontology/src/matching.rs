//! Keyword matching and answer classification, on tables built once at load time.
//!
//! Both sides go through [`crate::normalize`] (lower case, accents folded, punctuation and
//! apostrophes as word separators), and every word of a keyword is interned to a number, so a turn
//! costs one hash lookup per word of the user sentence plus a comparison per keyword starting
//! with that word.
//!
//! **Matching.** Keywords match whole words only (`art` does not match `party`; `ice cream`
//! matches `I like ICE-CREAM!`). The text is scanned left to right and at each word the longest
//! keyword starting there wins (leftmost-longest, no overlaps: in `table tennis` the keyword
//! `tennis` of another topic does not also match). If several topics have that same keyword, all
//! get it. In Italian a word the table does not know is retried without an elided article or
//! preposition (`larte` → `arte`), for recorders that strip apostrophes.
//!
//! **Score.** A topic scores the sum of the word counts of its distinct matched keywords
//! (saying a keyword twice does not count twice). Ranking: higher score, then longer longest
//! keyword, then deeper topic (more specific), then document order. The given language is
//! searched first; only if nothing matches there is the other language searched.

use crate::language::{Language, PerLanguage};
use crate::model::Topic;
use crate::text::{Words, strip_italian_elision};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use serde::{Deserialize, Serialize};

/// The polarity of an answer to a yes/no question.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    /// Yes, of course, I love it, ...
    Positive = 0,
    /// No, never, not really, ...
    Negative = 1,
    /// I don't know, maybe, it depends, ...
    Uncertain = 2,
}

/// The topic found in a user sentence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicMatch<'a> {
    /// The topic.
    pub topic: &'a Topic,
    /// The language whose keywords matched.
    pub language: Language,
    /// The distinct keywords that matched, as written in the ontology, in text order.
    pub matched_keywords: Vec<&'a str>,
    /// The sum of the word counts of `matched_keywords`.
    pub score: u32,
}

/// FNV-1a for the word tables: words are short, and SipHash's flood resistance buys nothing
/// for a table fixed at load time.
#[derive(Default)]
struct Fnv(u64);

impl Hasher for Fnv {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut h = if self.0 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        self.0 = h;
    }
}

type WordMap = HashMap<String, u32, BuildHasherDefault<Fnv>>;

#[derive(Debug, Clone)]
struct Phrase {
    words: Box<[u32]>,
    /// Topic index, or polarity.
    owner: u32,
    /// Keyword index in the topic's list for the language.
    item: u32,
}

/// Phrases of one language, indexed by their first word.
#[derive(Debug, Clone)]
struct PhraseTable {
    vocabulary: WordMap,
    /// By first word id: phrase indices, longest phrase first.
    starts: Vec<Vec<u32>>,
    phrases: Vec<Phrase>,
    italian: bool,
}

impl PhraseTable {
    fn new(language: Language) -> PhraseTable {
        PhraseTable {
            vocabulary: WordMap::default(),
            starts: Vec::new(),
            phrases: Vec::new(),
            italian: language == Language::It,
        }
    }

    fn add(&mut self, text: &str, owner: u32, item: u32) {
        let words = Words::new(text);
        if words.is_empty() {
            return; // `check` reports it
        }
        let ids: Box<[u32]> = words
            .iter()
            .map(|w| {
                let next = self.vocabulary.len() as u32;
                *self.vocabulary.entry(w.to_owned()).or_insert(next)
            })
            .collect();
        self.starts.resize(self.vocabulary.len(), Vec::new());
        self.starts[ids[0] as usize].push(self.phrases.len() as u32);
        self.phrases.push(Phrase {
            words: ids,
            owner,
            item,
        });
    }

    fn finish(&mut self) {
        for list in &mut self.starts {
            // Stable: among equally long phrases the first added stays first.
            list.sort_by_key(|&p| std::cmp::Reverse(self.phrases[p as usize].words.len()));
        }
    }

    fn ids(&self, words: &Words) -> Vec<Option<u32>> {
        words
            .iter()
            .map(|w| {
                self.vocabulary.get(w).copied().or_else(|| {
                    if self.italian {
                        strip_italian_elision(w).find_map(|rest| self.vocabulary.get(rest).copied())
                    } else {
                        None
                    }
                })
            })
            .collect()
    }

    /// Calls `f` on the leftmost-longest matches, in text order, until it returns false.
    fn scan(&self, ids: &[Option<u32>], mut f: impl FnMut(&Phrase) -> bool) {
        let mut i = 0;
        while i < ids.len() {
            let mut matched = 0;
            if let Some(id) = ids[i] {
                for &p in &self.starts[id as usize] {
                    let phrase = &self.phrases[p as usize];
                    let len = phrase.words.len();
                    if matched > len {
                        break; // only phrases as long as the match may join it
                    }
                    let fits = ids.len() - i >= len
                        && phrase
                            .words
                            .iter()
                            .zip(&ids[i..])
                            .all(|(w, x)| Some(*w) == *x);
                    if fits {
                        matched = len;
                        if !f(phrase) {
                            return;
                        }
                    }
                }
            }
            i += matched.max(1);
        }
    }
}

/// The keyword and answer tables of both languages.
#[derive(Debug, Clone)]
pub(crate) struct Matcher {
    keywords: PerLanguage<PhraseTable>,
    answers: PerLanguage<PhraseTable>,
}

impl Matcher {
    pub(crate) fn new(topics: &[Topic], answers: &[PerLanguage<Vec<String>>; 3]) -> Matcher {
        let mut m = Matcher {
            keywords: PerLanguage {
                en: PhraseTable::new(Language::En),
                it: PhraseTable::new(Language::It),
            },
            answers: PerLanguage {
                en: PhraseTable::new(Language::En),
                it: PhraseTable::new(Language::It),
            },
        };
        for language in Language::ALL {
            let table = m.keywords.get_mut(language);
            for (t, topic) in topics.iter().enumerate() {
                for (k, keyword) in topic.keywords.get(language).iter().enumerate() {
                    table.add(keyword, t as u32, k as u32);
                }
            }
            table.finish();
            let table = m.answers.get_mut(language);
            for (polarity, lists) in answers.iter().enumerate() {
                for (k, expression) in lists.get(language).iter().enumerate() {
                    table.add(expression, polarity as u32, k as u32);
                }
            }
            table.finish();
        }
        m
    }

    pub(crate) fn ranked<'a>(
        &self,
        topics: &'a [Topic],
        text: &str,
        language: Language,
    ) -> Vec<TopicMatch<'a>> {
        let words = Words::new(text);
        if words.is_empty() {
            return Vec::new();
        }
        for lang in [language, language.other()] {
            let ranked = self.ranked_in(topics, &words, lang);
            if !ranked.is_empty() {
                return ranked;
            }
        }
        Vec::new()
    }

    pub(crate) fn best<'a>(
        &self,
        topics: &'a [Topic],
        text: &str,
        language: Language,
    ) -> Option<TopicMatch<'a>> {
        self.ranked(topics, text, language).into_iter().next()
    }

    fn ranked_in<'a>(
        &self,
        topics: &'a [Topic],
        words: &Words,
        language: Language,
    ) -> Vec<TopicMatch<'a>> {
        let table = self.keywords.get(language);
        let ids = table.ids(words);
        // (topic, keyword, words), distinct, in text order.
        let mut hits: Vec<(u32, u32, u32)> = Vec::new();
        table.scan(&ids, |p| {
            if !hits.iter().any(|&(t, k, _)| t == p.owner && k == p.item) {
                hits.push((p.owner, p.item, p.words.len() as u32));
            }
            true
        });
        // (topic index, longest keyword, match)
        let mut found: Vec<(usize, u32, TopicMatch<'a>)> = Vec::new();
        for (t, k, len) in hits {
            let t = t as usize;
            let keyword = topics[t].keywords.get(language)[k as usize].as_str();
            match found.iter_mut().find(|(i, _, _)| *i == t) {
                Some((_, longest, m)) => {
                    m.matched_keywords.push(keyword);
                    m.score += len;
                    *longest = (*longest).max(len);
                }
                None => found.push((
                    t,
                    len,
                    TopicMatch {
                        topic: &topics[t],
                        language,
                        matched_keywords: vec![keyword],
                        score: len,
                    },
                )),
            }
        }
        found.sort_by(|(ta, la, a), (tb, lb, b)| {
            b.score
                .cmp(&a.score)
                .then(lb.cmp(la))
                .then(b.topic.depth.cmp(&a.topic.depth))
                .then(ta.cmp(tb))
        });
        found.into_iter().map(|(_, _, m)| m).collect()
    }

    pub(crate) fn classify(&self, text: &str, language: Language) -> Option<Polarity> {
        let words = Words::new(text);
        for lang in [language, language.other()] {
            let table = self.answers.get(lang);
            let ids = table.ids(&words);
            let mut first = None;
            table.scan(&ids, |p| {
                first = Some(p.owner);
                false
            });
            match first {
                Some(0) => return Some(Polarity::Positive),
                Some(1) => return Some(Polarity::Negative),
                Some(_) => return Some(Polarity::Uncertain),
                None => {}
            }
        }
        None
    }
}
