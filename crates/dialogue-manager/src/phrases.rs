//! The Dialogue Manager's own phrases (the greeting, the "we have talked about everything"
//! sentence) and the optional LLM's prompts, as data: `ontology/dialogue-phrases.toml`, compiled
//! into the binary and checked once, at start ([`Phrases::shipped`]). Every problem is a
//! [`PhrasesError`] naming the file and the line.

use std::ops::Range;
use std::sync::LazyLock;

use dialogue_state::Language;
use serde::Deserialize;
use toml::Spanned;

/// The shipped file, as its errors name it.
pub const SHIPPED_FILE: &str = "ontology/dialogue-phrases.toml";
const SHIPPED_TEXT: &str = include_str!("../../../ontology/dialogue-phrases.toml");

/// A phrases file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct PhrasesError {
    /// The file, as named by whoever loaded it.
    pub file: String,
    /// The line (1-based) of the problem.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    en: SpokenFile,
    it: SpokenFile,
    llm: PromptsFile,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpokenFile {
    greeting: Spanned<String>,
    exhausted: Spanned<String>,
    repeat_lead: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PromptsFile {
    system: Spanned<String>,
    any_topic: Spanned<String>,
    reply: Spanned<String>,
    question: Spanned<String>,
}

/// What the robot says in one language.
#[derive(Debug, Clone, PartialEq)]
struct Spoken {
    greeting: String,
    exhausted: String,
    repeat_lead: String,
}

/// The Dialogue Manager's phrases and prompts, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Phrases {
    en: Spoken,
    it: Spoken,
    system: String,
    any_topic: String,
    reply: String,
    question: String,
}

impl Phrases {
    /// The shipped file's phrases (parsed once per process).
    pub fn shipped() -> Result<&'static Phrases, PhrasesError> {
        static SHIPPED: LazyLock<Result<Phrases, PhrasesError>> =
            LazyLock::new(|| Phrases::parse(SHIPPED_FILE, SHIPPED_TEXT));
        SHIPPED.as_ref().map_err(Clone::clone)
    }

    /// Parses and checks a phrases file's `text`; `file` names it in errors.
    pub fn parse(file: &str, text: &str) -> Result<Self, PhrasesError> {
        let error = |span: Option<Range<usize>>, message: String| PhrasesError {
            file: file.to_owned(),
            line: span.map_or(1, |s| {
                text[..s.start.min(text.len())].matches('\n').count() + 1
            }),
            message,
        };
        let parsed: File =
            toml::from_str(text).map_err(|e| error(e.span(), e.message().to_owned()))?;
        // Spoken phrases go to the robot as they are: `$` would be taken for a name
        // placeholder by the client, `ə` for a gender ending.
        let spoken = |phrase: Spanned<String>, key: &str| {
            let span = phrase.span();
            let phrase = phrase.into_inner();
            if phrase.trim().is_empty() {
                return Err(error(Some(span), format!("`{key}` is empty")));
            }
            if phrase.contains(['$', 'ə', '{', '}']) {
                return Err(error(
                    Some(span),
                    format!("`{key}` holds `$`, `ə` or braces, which the robot would not say"),
                ));
            }
            Ok(phrase)
        };
        let prompt = |template: Spanned<String>, key: &str, placeholders: &[&str]| {
            let span = template.span();
            let template = template.into_inner();
            let mut rest = template.clone();
            for name in placeholders {
                let placeholder = format!("{{{name}}}");
                if !rest.contains(&placeholder) {
                    return Err(error(
                        Some(span.clone()),
                        format!("`{key}` must hold {placeholder}"),
                    ));
                }
                rest = rest.replace(&placeholder, "");
            }
            if rest.contains(['{', '}']) {
                return Err(error(
                    Some(span),
                    format!(
                        "`{key}` has a brace that is not one of its placeholders ({})",
                        placeholders.join(", ")
                    ),
                ));
            }
            Ok(template)
        };
        let language = |file: SpokenFile, name: &str| -> Result<Spoken, PhrasesError> {
            Ok(Spoken {
                greeting: spoken(file.greeting, &format!("{name}.greeting"))?,
                exhausted: spoken(file.exhausted, &format!("{name}.exhausted"))?,
                repeat_lead: spoken(file.repeat_lead, &format!("{name}.repeat_lead"))?,
            })
        };
        Ok(Self {
            en: language(parsed.en, "en")?,
            it: language(parsed.it, "it")?,
            system: prompt(parsed.llm.system, "llm.system", &["language", "topic"])?,
            any_topic: prompt(parsed.llm.any_topic, "llm.any_topic", &[])?,
            reply: prompt(parsed.llm.reply, "llm.reply", &["reply"])?,
            question: prompt(parsed.llm.question, "llm.question", &["question"])?,
        })
    }

    fn spoken(&self, language: Language) -> &Spoken {
        match language {
            Language::En => &self.en,
            Language::It => &self.it,
        }
    }

    /// The first sentence of every session.
    pub fn greeting(&self, language: Language) -> &str {
        &self.spoken(language).greeting
    }

    /// Said when every sentence of the ontology has been used in the session.
    pub fn exhausted(&self, language: Language) -> &str {
        &self.spoken(language).exhausted
    }

    /// Said before a question asked again of the same person ("I was asking you:").
    pub fn repeat_lead(&self, language: Language) -> &str {
        &self.spoken(language).repeat_lead
    }

    /// The LLM's system message for a session in `language` about `topic`.
    pub fn system_prompt(&self, language: Language, topic: &str) -> String {
        let topic = if topic.is_empty() {
            &self.any_topic
        } else {
            topic
        };
        // The topic last: braces in it are not placeholders.
        self.system
            .replace("{language}", language.english_name())
            .replace("{topic}", topic)
    }

    /// The instruction for the robot's reply, given what the ontology would say.
    pub fn reply_instruction(&self, reply: &str) -> String {
        self.reply.replace("{reply}", reply)
    }

    /// The instruction to phrase the policy's question.
    pub fn question_instruction(&self, question: &str) -> String {
        self.question.replace("{question}", question)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_file_is_valid() {
        let phrases = Phrases::shipped().unwrap();
        assert!(phrases.greeting(Language::It).starts_with("Ciao"));
        assert!(phrases.exhausted(Language::En).contains("talked"));
        let system = phrases.system_prompt(Language::It, "");
        assert!(
            system.contains("Italian") && system.contains("anything"),
            "{system}"
        );
        assert!(phrases.reply_instruction("Bello!").contains("\"Bello!\""));
        assert!(
            phrases
                .question_instruction("Ti piace?")
                .contains("\"Ti piace?\"")
        );
    }

    fn with(key: &str, value: &str) -> String {
        SHIPPED_TEXT
            .lines()
            .map(|line| {
                if line.starts_with(&format!("{key} =")) {
                    format!("{key} = {value:?}")
                } else {
                    line.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn line_of(text: &str, key: &str) -> usize {
        text.lines()
            .position(|l| l.starts_with(&format!("{key} =")))
            .unwrap()
            + 1
    }

    #[test]
    fn errors_name_the_file_and_the_line() {
        for (key, value, expected) in [
            ("greeting", "  ", "empty"),
            ("exhausted", "Ciao $nome", "`$`"),
            ("system", "You are Pepper. Answer in {language}.", "{topic}"),
            ("reply", "Reply: {reply} {extra}", "brace"),
            ("question", "Ask it.", "{question}"),
        ] {
            let text = with(key, value);
            let e = Phrases::parse("phrases.toml", &text).unwrap_err();
            assert_eq!(e.file, "phrases.toml");
            assert_eq!(e.line, line_of(&text, key), "{key}: {e}");
            assert!(e.message.contains(expected), "{key}: {e}");
        }
        let e = Phrases::parse(
            "p.toml",
            &format!("{SHIPPED_TEXT}\n[fr]\ngreeting = \"Salut\"\n"),
        )
        .unwrap_err();
        assert!(e.message.contains("fr"), "{e}");
        let e = Phrases::parse("p.toml", "[en]\ngreeting = \"Hi\"\n").unwrap_err();
        assert!(
            e.message.contains("exhausted") || e.message.contains("missing"),
            "{e}"
        );
    }
}
