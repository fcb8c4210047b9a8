//! A tiny pattern language over word tokens, so the rule tables read like the sentences
//! they recognise.
//!
//! A pattern is a space-separated list of elements, matched against the *whole* core of
//! an utterance (never a substring, which is what keeps ordinary conversation out):
//!
//! | element | matches |
//! |---|---|
//! | `volume` | that word |
//! | `turn\|put` | one of the alternatives |
//! | `what_is\|whats` | an alternative of several words (`_` joins them) |
//! | `the?` | optional (also `a\|the?`: one of them, or nothing) |
//! | `@want` | a named group of alternatives of the language (see `rules::group`), also inside alternatives (`@tellme\|show_me`) |
//! | `{title}` | one or more words of free text, as few as the rest allows |
//! | `{n:num}` | one number written in digits |
//! | `{dir:direction}` | a phrase of a vocabulary, captured as its canonical value |
//!
//! Literal words are in the folded form of [`super::Token::key`]: lower case, no accents,
//! English apostrophes removed (`whats`), Italian elisions split (`l ora`).

use super::Token;

/// A vocabulary of phrases, each with the canonical value it stands for.
pub(crate) type Vocabulary = &'static [(&'static str, &'static str)];

#[derive(Debug)]
pub(crate) enum Element {
    /// Alternatives, each a sequence of words; `optional` also allows matching nothing.
    Words {
        alternatives: Vec<Vec<&'static str>>,
        optional: bool,
    },
    /// Free text, one or more tokens.
    Free(&'static str),
    /// One token of ASCII digits.
    Number(&'static str),
    /// One phrase out of a vocabulary; captures its canonical value.
    Phrase(&'static str, Vec<(Vec<&'static str>, &'static str)>),
}

/// A compiled pattern.
#[derive(Debug)]
pub(crate) struct Pattern {
    elements: Vec<Element>,
}

/// What a slot captured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Capture {
    /// Tokens `start..end` of the core.
    Span(usize, usize),
    /// A vocabulary's canonical value.
    Value(&'static str),
}

/// A pattern that does not compile: a bug in the rule tables, caught by their tests.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad pattern {pattern:?}: {reason}")]
pub(crate) struct PatternError {
    pub(crate) pattern: &'static str,
    pub(crate) reason: String,
}

impl Pattern {
    /// Compiles `source`; `group` resolves `@name` and `vocabulary` resolves `{x:kind}`.
    pub(crate) fn compile(
        source: &'static str,
        group: impl Fn(&str) -> Option<&'static str>,
        vocabulary: impl Fn(&str) -> Option<Vocabulary>,
    ) -> Result<Self, PatternError> {
        let fail = |reason: String| PatternError {
            pattern: source,
            reason,
        };
        let mut elements = Vec::new();
        for item in source.split_whitespace() {
            if let Some(slot) = item.strip_prefix('{') {
                let slot = slot
                    .strip_suffix('}')
                    .ok_or_else(|| fail(format!("unclosed slot {item:?}")))?;
                let element = match slot.split_once(':') {
                    None => Element::Free(slot),
                    Some((name, "num")) => Element::Number(name),
                    Some((name, kind)) => {
                        let vocab = vocabulary(kind)
                            .ok_or_else(|| fail(format!("unknown vocabulary {kind:?}")))?;
                        let phrases = vocab
                            .iter()
                            .map(|(phrase, value)| (phrase.split('_').collect(), *value))
                            .collect();
                        Element::Phrase(name, phrases)
                    }
                };
                elements.push(element);
                continue;
            }
            let (body, optional) = match item.strip_suffix('?') {
                Some(body) => (body, true),
                None => (item, false),
            };
            // `@name` alternatives are replaced by the group's own alternatives.
            let mut expanded: Vec<&'static str> = Vec::new();
            for alternative in body.split('|') {
                match alternative.strip_prefix('@') {
                    Some(name) => {
                        let members =
                            group(name).ok_or_else(|| fail(format!("unknown group @{name}")))?;
                        expanded.extend(members.split('|'));
                    }
                    None => expanded.push(alternative),
                }
            }
            let mut alternatives = Vec::new();
            for alternative in expanded {
                let words: Vec<&'static str> = alternative.split('_').collect();
                if words.iter().any(|w| w.is_empty()) {
                    return Err(fail(format!("empty word in {item:?}")));
                }
                if let Some(word) = words.iter().find(|w| !is_folded(w)) {
                    return Err(fail(format!("{word:?} is not in folded form")));
                }
                alternatives.push(words);
            }
            elements.push(Element::Words {
                alternatives,
                optional,
            });
        }
        if elements.is_empty() {
            return Err(fail("empty pattern".to_owned()));
        }
        Ok(Self { elements })
    }

    /// Whether the pattern has a free-text slot.
    pub(crate) fn has_free_text(&self) -> bool {
        self.elements.iter().any(|e| matches!(e, Element::Free(_)))
    }

    /// Appends an optional element of `alternatives` (`a|b_c`), already folded.
    pub(crate) fn push_optional(&mut self, alternatives: &'static str) {
        self.elements.push(Element::Words {
            alternatives: alternatives
                .split('|')
                .map(|a| a.split('_').collect())
                .collect(),
            optional: true,
        });
    }

    /// Matches the whole of `tokens`; on success the slots' captures, in pattern order.
    pub(crate) fn matches(&self, tokens: &[Token]) -> Option<Vec<(&'static str, Capture)>> {
        let mut captures = Vec::new();
        match_from(&self.elements, tokens, 0, &mut captures).then_some(captures)
    }
}

/// Whether `word` is a key as [`super::tokenize`] would produce it (`%` is a key too).
fn is_folded(word: &str) -> bool {
    word.split('%').all(super::is_folded)
}

fn starts_with(tokens: &[Token], at: usize, words: &[&str]) -> bool {
    tokens.len() >= at + words.len()
        && words
            .iter()
            .zip(&tokens[at..])
            .all(|(word, token)| token.key == *word)
}

/// Backtracking match of `elements` against `tokens[at..]`, which must be used up.
fn match_from(
    elements: &[Element],
    tokens: &[Token],
    at: usize,
    captures: &mut Vec<(&'static str, Capture)>,
) -> bool {
    let Some((first, rest)) = elements.split_first() else {
        return at == tokens.len();
    };
    match first {
        Element::Words {
            alternatives,
            optional,
        } => {
            for words in alternatives {
                if starts_with(tokens, at, words)
                    && match_from(rest, tokens, at + words.len(), captures)
                {
                    return true;
                }
            }
            *optional && match_from(rest, tokens, at, captures)
        }
        Element::Free(name) => {
            // As short as possible, so that optional words after a slot ("... today") are
            // left out of it.
            for end in at + 1..=tokens.len() {
                captures.push((name, Capture::Span(at, end)));
                if match_from(rest, tokens, end, captures) {
                    return true;
                }
                captures.pop();
            }
            false
        }
        Element::Number(name) => {
            let is_number = tokens
                .get(at)
                .is_some_and(|t| !t.key.is_empty() && t.key.bytes().all(|b| b.is_ascii_digit()));
            if !is_number {
                return false;
            }
            captures.push((name, Capture::Span(at, at + 1)));
            if match_from(rest, tokens, at + 1, captures) {
                return true;
            }
            captures.pop();
            false
        }
        Element::Phrase(name, phrases) => {
            for (words, value) in phrases {
                if starts_with(tokens, at, words) {
                    captures.push((name, Capture::Value(value)));
                    if match_from(rest, tokens, at + words.len(), captures) {
                        return true;
                    }
                    captures.pop();
                }
            }
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::{Language, tokenize};

    const DIRECTIONS: Vocabulary = &[("forward", "forward"), ("to_the_left", "left")];

    fn compile(source: &'static str) -> Result<Pattern, PatternError> {
        Pattern::compile(
            source,
            |name| (name == "polite").then_some("please|if_you_can"),
            |kind| (kind == "direction").then_some(DIRECTIONS),
        )
    }

    fn check(pattern: &'static str, text: &str, expected: Option<&[(&str, &str)]>) {
        let tokens = tokenize(text, Language::En);
        let found = compile(pattern).unwrap().matches(&tokens).map(|captures| {
            captures
                .into_iter()
                .map(|(name, capture)| {
                    let text = match capture {
                        Capture::Span(s, e) => tokens[s..e]
                            .iter()
                            .map(|t| t.key.as_str())
                            .collect::<Vec<_>>()
                            .join(" "),
                        Capture::Value(v) => v.to_owned(),
                    };
                    (name.to_owned(), text)
                })
                .collect::<Vec<_>>()
        });
        let expected = expected.map(|e| {
            e.iter()
                .map(|(n, t)| ((*n).to_owned(), (*t).to_owned()))
                .collect::<Vec<_>>()
        });
        assert_eq!(found, expected, "pattern {pattern:?} on {text:?}");
    }

    #[test]
    fn patterns_match_whole_cores_only() {
        check("turn|put the? volume up", "turn the volume up", Some(&[]));
        check("turn|put the? volume up", "put volume up", Some(&[]));
        check("turn|put the? volume up", "turn the volume up now", None);
        check("turn|put the? volume up", "please turn the volume up", None);
        check("what_is|whats the time", "what is the time", Some(&[]));
        check("what_is|whats the time", "what's the time", Some(&[]));
        check("@polite? stop", "if you can stop", Some(&[]));
        check("@polite? stop", "stop", Some(&[]));
    }

    #[test]
    fn slots_capture_what_they_should() {
        check(
            "weather in {city} today?",
            "weather in new york today",
            Some(&[("city", "new york")]),
        );
        check("weather in {city}", "weather in", None);
        check("volume {n:num}", "volume 50", Some(&[("n", "50")]));
        check("volume {n:num}", "volume fifty", None);
        check("go {d:direction}", "go to the left", Some(&[("d", "left")]));
        check("go {d:direction}", "go sideways", None);
    }

    #[test]
    fn bad_patterns_are_reported() {
        assert!(compile("").is_err());
        assert!(compile("{open").is_err());
        assert!(compile("{x:colour}").is_err());
        assert!(compile("@nogroup").is_err());
        assert!(compile("Volume").is_err());
        assert!(compile("più").is_err());
        assert!(compile("a||b").is_err());
    }
}
