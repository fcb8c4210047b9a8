//! Recognising a request for a robot action in one utterance, and writing it as a plan
//! item the robot client runs.
//!
//! **Architecture Invariant:** pure. No I/O, no async, no logging, no HTTP or serde
//! types: the service layer ([`crate::plan`]) converts at the edge.
//!
//! How an utterance is read:
//! 1. `tokenize`: lower case, punctuation dropped, accents folded in the matching key
//!    (the raw form, accents kept, is what parameters are made of); English apostrophes
//!    are removed (`what's` → `whats`), Italian elisions split (`l'ora` → `l ora`).
//! 2. The *core*: polite and addressing words are stripped from both ends, repeatedly
//!    ("ok pepper can you please … for me") — the `leading` and `trailing` phrases of
//!    the request file.
//! 3. The rules of the language (`ontology/plan-requests.{en,it}.toml`, read by `intent::data`)
//!    are tried in order; the first whose pattern matches the
//!    **whole** core, and whose parameters are acceptable, wins. Whole-core matching is
//!    the precision rule: "i like to play football" has no rule, "play football" is
//!    refused by the song-title check, "the weather was nice on holiday" is not a request.

mod data;
mod pattern;
mod rules;

use std::fmt;
use std::sync::LazyLock;

use data::LanguageRules;
pub use data::RulesError;
/// The languages the Plan Manager understands: the system's one type, so every spelling
/// the other services accept (`it_IT.UTF-8`, `en`, ...) is accepted here too.
pub use dialogue_state::Language;
use pattern::{Capture, Pattern};

/// Declares [`Action`] with its wire names, in the order of the client's list.
macro_rules! actions {
    ($($variant:ident => $name:literal,)*) => {
        /// An action the robot client can run.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Action {
            $($variant,)*
        }

        impl Action {
            /// Every action, in the order of the client's list.
            pub const ALL: &[Action] = &[$(Action::$variant,)*];

            /// The name in the plan item (`action=NAME`).
            pub fn name(self) -> &'static str {
                match self {
                    $(Action::$variant => $name,)*
                }
            }
        }
    };
}

actions! {
    Volume => "volume",
    VoiceSpeed => "voicespeed",
    Hello => "hello",
    Namaste => "namaste",
    Konnichiwa => "konnichiwa",
    Time => "time",
    Date => "date",
    Weather => "weather",
    PlaySong => "playsong",
    PlayKaraoke => "playkaraoke",
    WikiSearch => "wikisearch",
    Translate => "translate",
    Dictionary => "dictionary",
    Move => "move",
    Go => "go",
    LearnPlace => "learnplace",
    SetPosition => "setposition",
    GoTo => "goto",
    Rest => "rest",
    WakeUp => "wakeup",
    ForgetMap => "forgetmap",
    Hug => "hug",
    Handshake => "handshake",
    Privacy => "privacy",
    FollowMe => "followme",
    PlayMovie => "playmovie",
    ShowInstructions => "showinstructions",
    ShowExercise => "showexercise",
    Registration => "registration",
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A recognised request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanRequest {
    pub action: Action,
    /// In plan order: single-word parameters first, the free-text one (if any) last,
    /// because the client reads free text with `key=(.*)`.
    pub parameters: Vec<(&'static str, String)>,
    /// The plan item, `#action=NAME key=value ...`.
    pub plan: String,
    /// What the robot says before running it, in the utterance's language.
    pub plan_sentence: String,
}

/// One word of an utterance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Token {
    /// Folded form, what patterns compare.
    pub(crate) key: String,
    /// The word as said (lower case, accents kept), what parameters are made of.
    pub(crate) raw: String,
    /// The word was elided onto the next one (`l'` in `l'ora`): join with `'`, not a space.
    pub(crate) glue: bool,
}

/// Whether `word` is one key as [`tokenize`] makes it (what request files must use):
/// letters and digits, folded by the system's one folding, [`dialogue_state::fold_text`].
pub(crate) fn is_folded(word: &str) -> bool {
    word.chars().all(char::is_alphanumeric) && dialogue_state::fold_text(word) == word
}

fn is_apostrophe(c: char) -> bool {
    matches!(c, '\'' | '’' | '‘' | '`' | 'ʼ')
}

/// Splits `text` into words; see the module header.
pub(crate) fn tokenize(text: &str, language: Language) -> Vec<Token> {
    let mut tokens = Vec::new();
    let mut current = Token {
        key: String::new(),
        raw: String::new(),
        glue: false,
    };
    let finish = |tokens: &mut Vec<Token>, current: &mut Token, glue: bool| {
        if !current.raw.is_empty() {
            current.glue = glue;
            tokens.push(std::mem::replace(
                current,
                Token {
                    key: String::new(),
                    raw: String::new(),
                    glue: false,
                },
            ));
        }
    };
    let chars: Vec<char> = text.chars().flat_map(char::to_lowercase).collect();
    for (i, &c) in chars.iter().enumerate() {
        if c.is_alphanumeric() {
            current.raw.push(c);
            // The same folding as `dialogue_state::fold_text`, one letter at a time.
            dialogue_state::push_folded(&mut current.key, c);
        } else if dialogue_state::is_combining_mark(c) && !current.raw.is_empty() {
            // A decomposed accent (`e` + U+0301): kept as said, dropped from the key.
            current.raw.push(c);
        } else if is_apostrophe(c)
            && !current.raw.is_empty()
            && chars.get(i + 1).is_some_and(|n| n.is_alphanumeric())
        {
            match language {
                // `what's`, `don't`: one word, matched without the apostrophe.
                Language::En => current.raw.push('\''),
                // `l'ora`, `com'è`: two words.
                Language::It => finish(&mut tokens, &mut current, true),
            }
        } else if c == '%' {
            finish(&mut tokens, &mut current, false);
            tokens.push(Token {
                key: "%".to_owned(),
                raw: "%".to_owned(),
                glue: false,
            });
        } else {
            finish(&mut tokens, &mut current, false);
        }
    }
    finish(&mut tokens, &mut current, false);
    tokens
}

/// Joins tokens back into the words as said.
pub(crate) fn join_raw(tokens: &[Token]) -> String {
    let mut out = String::new();
    for (i, token) in tokens.iter().enumerate() {
        out.push_str(&token.raw);
        if i + 1 < tokens.len() {
            out.push(if token.glue { '\'' } else { ' ' });
        }
    }
    out
}

fn keys_start_with(tokens: &[Token], words: &[&str]) -> bool {
    tokens.len() >= words.len() && words.iter().zip(tokens).all(|(w, t)| t.key == *w)
}

fn keys_end_with(tokens: &[Token], words: &[&str]) -> bool {
    tokens.len() >= words.len()
        && words
            .iter()
            .rev()
            .zip(tokens.iter().rev())
            .all(|(w, t)| t.key == *w)
}

/// The utterance without the polite and addressing words around the request.
fn core<'t>(tokens: &'t [Token], rules: &LanguageRules) -> &'t [Token] {
    let mut core = tokens;
    'strip: loop {
        for phrase in &rules.leading {
            if core.len() > phrase.len() && keys_start_with(core, phrase) {
                core = &core[phrase.len()..];
                continue 'strip;
            }
        }
        for phrase in &rules.trailing {
            if core.len() > phrase.len() && keys_end_with(core, phrase) {
                core = &core[..core.len() - phrase.len()];
                continue 'strip;
            }
        }
        return core;
    }
}

/// What a matched pattern found, handed to a rule's parameter builder.
pub(crate) struct Found<'a> {
    pub(crate) language: Language,
    /// The language's rules, for the word lists a parameter rule refuses.
    pub(crate) rules: &'static LanguageRules,
    tokens: &'a [Token],
    captures: Vec<(&'static str, Capture)>,
}

impl Found<'_> {
    /// The tokens a free-text or number slot captured; `None` when they are only
    /// articles and prepositions ("show me an exercise" names no exercise `an`).
    pub(crate) fn tokens(&self, slot: &str) -> Option<&[Token]> {
        let tokens = self
            .captures
            .iter()
            .find_map(|(name, capture)| match capture {
                Capture::Span(start, end) if *name == slot => Some(&self.tokens[*start..*end]),
                _ => None,
            })?;
        if tokens
            .iter()
            .all(|t| self.rules.function_words.contains(&t.key.as_str()))
        {
            return None;
        }
        Some(tokens)
    }

    /// A slot's words as said.
    pub(crate) fn text(&self, slot: &str) -> Option<String> {
        self.tokens(slot).map(join_raw)
    }

    /// The canonical value of a vocabulary slot.
    pub(crate) fn value(&self, slot: &str) -> Option<&'static str> {
        self.captures
            .iter()
            .find_map(|(name, capture)| match capture {
                Capture::Value(value) if *name == slot => Some(*value),
                _ => None,
            })
    }
}

/// Parameters in plan order.
pub(crate) type Params = Vec<(&'static str, String)>;

/// Builds a rule's parameters from what its pattern found, or refuses the match.
pub(crate) type Build = fn(&Found<'_>) -> Option<Params>;

pub(crate) struct Rule {
    action: Action,
    pattern: Pattern,
    build: Build,
}

/// The compiled rules of both languages. Compiling is done once; recognising only reads.
#[derive(Clone, Copy)]
pub struct Recognizer {
    english: &'static LanguageRules,
    italian: &'static LanguageRules,
}

/// The request files shipped in `ontology/`, compiled in.
const SHIPPED: [(&str, &str); 2] = [
    (
        "ontology/plan-requests.en.toml",
        include_str!("../../../ontology/plan-requests.en.toml"),
    ),
    (
        "ontology/plan-requests.it.toml",
        include_str!("../../../ontology/plan-requests.it.toml"),
    ),
];

static SHIPPED_RECOGNIZER: LazyLock<Result<Recognizer, RulesError>> = LazyLock::new(|| {
    let [(en_name, en_text), (it_name, it_text)] = SHIPPED;
    Recognizer::load((en_name, en_text), (it_name, it_text))
});

impl Recognizer {
    /// The shipped request files, read and checked once per process; call it at start to
    /// report a broken file (its name and line) instead of serving.
    pub fn shipped() -> Result<Self, RulesError> {
        SHIPPED_RECOGNIZER.clone()
    }

    /// Reads and checks request files given as `(name, text)`; the name is what errors
    /// cite. The rules are kept for the rest of the process: load each file once.
    pub fn load(english: (&str, &str), italian: (&str, &str)) -> Result<Self, RulesError> {
        Ok(Self {
            english: LanguageRules::load(english.0, english.1)?,
            italian: LanguageRules::load(italian.0, italian.1)?,
        })
    }

    /// The shipped rules.
    ///
    /// # Panics
    /// If a shipped request file is broken: a bug in this repository, which the test
    /// `the_shipped_request_files_load` catches (and `plan-manager` checks at start with
    /// [`Recognizer::shipped`]), never something input can cause.
    pub fn new() -> Self {
        Self::shipped().unwrap_or_else(|e| panic!("plan-manager request file: {e}"))
    }

    /// The request `text` makes, if it makes one.
    pub fn recognize(&self, text: &str, language: Language) -> Option<PlanRequest> {
        let rules = match language {
            Language::En => self.english,
            Language::It => self.italian,
        };
        let tokens = tokenize(text, language);
        let core = core(&tokens, rules);
        if core.is_empty() {
            return None;
        }
        rules.rules.iter().find_map(|rule| {
            let captures = rule.pattern.matches(core)?;
            let found = Found {
                language,
                rules,
                tokens: core,
                captures,
            };
            let parameters = (rule.build)(&found)?;
            if parameters.iter().any(|(_, value)| value.trim().is_empty()) {
                return None;
            }
            Some(PlanRequest {
                action: rule.action,
                plan: plan_item(rule.action, &parameters),
                plan_sentence: rules::sentence(rule.action, language, &parameters),
                parameters,
            })
        })
    }
}

impl Recognizer {
    /// The request `text` makes in a session in `session`: by that language's rules, else by
    /// the other language's (an English speaker in an Italian group still gets registered),
    /// the robot's sentence in the session's language either way.
    pub fn recognize_in_session(&self, text: &str, session: Language) -> Option<PlanRequest> {
        self.recognize(text, session).or_else(|| {
            let mut request = self.recognize(text, session.other())?;
            request.plan_sentence = rules::sentence(request.action, session, &request.parameters);
            Some(request)
        })
    }
}

impl Default for Recognizer {
    fn default() -> Self {
        Self::new()
    }
}

/// The request `text` makes, if it makes one, with the shipped rules compiled once per
/// process.
pub fn recognize(text: &str, language: Language) -> Option<PlanRequest> {
    Recognizer::new().recognize(text, language)
}

/// `#action=NAME key=value ...`. Values never hold `#` or `=`: tokens are letters,
/// digits and apostrophes only.
fn plan_item(action: Action, parameters: &[(&'static str, String)]) -> String {
    let mut plan = format!("#action={}", action.name());
    for (key, value) in parameters {
        plan.push(' ');
        plan.push_str(key);
        plan.push('=');
        plan.push_str(value);
    }
    // The 2024 client reads `what=` of every `showinstructions` (and raises without it); empty,
    // the robot's behaviour asks which instructions.
    if action == Action::ShowInstructions && parameters.iter().all(|(key, _)| *key != "what") {
        plan.push_str(" what=");
    }
    plan
}

#[cfg(test)]
mod tests;
