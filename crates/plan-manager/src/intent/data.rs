//! The request files (`ontology/plan-requests.{en,it}.toml`): read, checked and compiled
//! once, at start. Every problem is a [`RulesError`] naming the file and the line.
//!
//! The rules live for the whole process (the compiled patterns and the parameters borrow
//! their words), so loading a file keeps its strings for good: load each file once.

use std::collections::HashMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

use super::pattern::{Pattern, Vocabulary};
use super::{Action, Build, Rule, is_folded, rules};

/// A request file that cannot be used, with where the problem is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct RulesError {
    /// The file, as named by whoever loaded it.
    pub file: String,
    /// The line (1-based) of the problem.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// The file as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    leading: Vec<Spanned<String>>,
    trailing: Vec<Spanned<String>>,
    tail: Spanned<String>,
    function_words: Vec<Spanned<String>>,
    groups: HashMap<String, Spanned<String>>,
    vocabularies: HashMap<String, Vec<(Spanned<String>, String)>>,
    refuse: RefuseFile,
    rules: Vec<RuleFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RefuseFile {
    not_cities: Vec<Spanned<String>>,
    generic_titles: Vec<Spanned<String>>,
    not_songs: Vec<Spanned<String>>,
    not_music: Vec<Spanned<String>>,
    deictic: Vec<Spanned<String>>,
    not_places: Vec<Spanned<String>>,
    generic_exercises: Vec<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    action: Spanned<String>,
    pattern: Spanned<String>,
    params: Spanned<String>,
}

/// Free text that a parameter rule refuses (see the file's `[refuse]` table).
#[derive(Debug)]
pub(crate) struct Refusals {
    pub(crate) not_cities: Vec<&'static str>,
    pub(crate) generic_titles: Vec<&'static str>,
    pub(crate) not_songs: Vec<&'static str>,
    pub(crate) not_music: Vec<&'static str>,
    pub(crate) deictic: Vec<&'static str>,
    pub(crate) not_places: Vec<&'static str>,
    pub(crate) generic_exercises: Vec<&'static str>,
}

/// The requests of one language, compiled.
pub(crate) struct LanguageRules {
    /// Phrases stripped from the start of an utterance, each as its words.
    pub(crate) leading: Vec<Vec<&'static str>>,
    /// Phrases stripped from the end.
    pub(crate) trailing: Vec<Vec<&'static str>>,
    /// Articles and prepositions: a slot of only these is empty.
    pub(crate) function_words: Vec<&'static str>,
    pub(crate) refuse: Refusals,
    /// The rules, in the order they are tried.
    pub(crate) rules: Vec<Rule>,
}

fn keep(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

impl LanguageRules {
    /// Reads, checks and compiles the request file `name` holding `text`.
    pub(crate) fn load(name: &str, text: &str) -> Result<&'static LanguageRules, RulesError> {
        let error = |span: Option<Range<usize>>, message: String| RulesError {
            file: name.to_owned(),
            line: span.map_or(1, |s| {
                text[..s.start.min(text.len())].matches('\n').count() + 1
            }),
            message,
        };
        let file: File =
            toml::from_str(text).map_err(|e| error(e.span(), e.message().to_owned()))?;

        let phrases = |list: Vec<Spanned<String>>, what: &str| {
            list.into_iter()
                .map(|phrase| {
                    let span = phrase.span();
                    let words: Vec<&'static str> =
                        keep(phrase.into_inner()).split_whitespace().collect();
                    match words.iter().find(|w| !is_folded(w)) {
                        _ if words.is_empty() => Err(error(Some(span), format!("empty {what}"))),
                        Some(word) => Err(error(
                            Some(span),
                            format!("{what} word {word:?} is not in folded form"),
                        )),
                        None => Ok(words),
                    }
                })
                .collect::<Result<Vec<_>, _>>()
        };
        let leading = phrases(file.leading, "leading filler")?;
        let trailing = phrases(file.trailing, "trailing filler")?;
        let function_words = phrases(file.function_words, "function word")?
            .into_iter()
            .flatten()
            .collect();

        let groups: HashMap<&'static str, &'static str> = file
            .groups
            .into_iter()
            .map(|(name, members)| (keep(name), keep(members.into_inner())))
            .collect();
        let vocabularies: HashMap<&'static str, Vocabulary> = file
            .vocabularies
            .into_iter()
            .map(|(kind, phrases)| {
                let pairs = phrases
                    .into_iter()
                    .map(|(phrase, value)| {
                        let span = phrase.span();
                        let phrase = phrase.into_inner();
                        // Matched word by word against folded tokens: a phrase not in that
                        // form would never match, silently.
                        match phrase.split('_').find(|w| w.is_empty() || !is_folded(w)) {
                            Some(word) => Err(error(
                                Some(span),
                                format!(
                                    "vocabulary {kind:?}: phrase {phrase:?}: word {word:?} is not in folded form"
                                ),
                            )),
                            None => Ok((keep(phrase), keep(value))),
                        }
                    })
                    .collect::<Result<Vec<(&'static str, &'static str)>, _>>()?;
                Ok((keep(kind), &*Box::leak(pairs.into_boxed_slice())))
            })
            .collect::<Result<_, RulesError>>()?;
        let tail_span = file.tail.span();
        let tail = keep(file.tail.into_inner());
        Pattern::compile(tail, |_| None, |_| None)
            .map_err(|e| error(Some(tail_span.clone()), e.to_string()))?;

        let mut compiled = Vec::with_capacity(file.rules.len());
        for rule in file.rules {
            let action = Action::ALL
                .iter()
                .copied()
                .find(|a| a.name() == rule.action.get_ref())
                .ok_or_else(|| {
                    error(
                        Some(rule.action.span()),
                        format!("unknown action {:?}", rule.action.get_ref()),
                    )
                })?;
            let build: Build = rules::builder(rule.params.get_ref()).ok_or_else(|| {
                error(
                    Some(rule.params.span()),
                    format!("unknown parameter rule {:?}", rule.params.get_ref()),
                )
            })?;
            let span = rule.pattern.span();
            let source = keep(rule.pattern.into_inner());
            let mut pattern = Pattern::compile(
                source,
                |name| groups.get(name).copied(),
                |kind| vocabularies.get(kind).copied(),
            )
            .map_err(|e| error(Some(span), e.to_string()))?;
            if !pattern.has_free_text() {
                pattern.push_optional(tail);
            }
            compiled.push(Rule {
                action,
                pattern,
                build,
            });
        }
        if compiled.is_empty() {
            return Err(error(None, "no rules".to_owned()));
        }

        let list = |words: Vec<Spanned<String>>| {
            words
                .into_iter()
                .map(|phrase| {
                    let span = phrase.span();
                    let phrase = keep(phrase.into_inner());
                    match phrase.split('_').find(|w| w.is_empty() || !is_folded(w)) {
                        Some(word) => Err(error(
                            Some(span),
                            format!(
                                "refused phrase {phrase:?}: word {word:?} is not in folded form"
                            ),
                        )),
                        None => Ok(phrase),
                    }
                })
                .collect::<Result<Vec<_>, _>>()
        };
        let refuse = Refusals {
            not_cities: list(file.refuse.not_cities)?,
            generic_titles: list(file.refuse.generic_titles)?,
            not_songs: list(file.refuse.not_songs)?,
            not_music: list(file.refuse.not_music)?,
            deictic: list(file.refuse.deictic)?,
            not_places: list(file.refuse.not_places)?,
            generic_exercises: list(file.refuse.generic_exercises)?,
        };
        Ok(Box::leak(Box::new(LanguageRules {
            leading,
            trailing,
            function_words,
            refuse,
            rules: compiled,
        })))
    }
}
