//! The conversation languages, one type for every crate: whatever spelling a client, a
//! command line or a configuration file uses, it is normalised here.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A language CAIR converses in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Language {
    /// English (`en`, `en-US`, `en-GB`, `en_US.UTF-8`, `english`, ...).
    En,
    /// Italian (`it`, `it-IT`, `it_IT.UTF-8`, `italiano`, ...).
    It,
}

/// A language spelling that is neither English nor Italian.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unsupported language {0:?}: use it-IT or en-US (also accepted: it, en, it_IT.UTF-8, italiano, english, ...)"
)]
pub struct UnknownLanguage(pub String);

impl Language {
    /// Both languages, English first.
    pub const ALL: [Language; 2] = [Language::En, Language::It];

    /// Parses any spelling clients use, case-insensitively: a BCP 47 tag (`it`, `it-IT`,
    /// `en-GB`), a POSIX locale (`it_IT.UTF-8`, `en_US@euro`), an ISO 639-2 code (`ita`,
    /// `eng`) or the language's name in English or Italian.
    pub fn from_tag(tag: &str) -> Option<Language> {
        let trimmed = tag.trim();
        // The primary subtag ends at the first separator of a tag or a locale.
        let primary = trimmed
            .split(['-', '_', '.', '@'])
            .next()
            .unwrap_or_default()
            .to_ascii_lowercase();
        let language = match primary.as_str() {
            "en" | "eng" | "english" | "inglese" => Language::En,
            "it" | "ita" | "italian" | "italiano" => Language::It,
            _ => return None,
        };
        // Whatever follows must look like subtags or a locale's codeset: letters, digits and
        // separators, nothing else (so `it; rm -rf` is not Italian).
        let rest_ok = trimmed[primary.len()..]
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'@'));
        (rest_ok && trimmed.len() <= 35).then_some(language)
    }

    /// The two-letter ISO 639-1 code (`en`, `it`): sentence ids, OpenAI-compatible servers.
    pub fn code(self) -> &'static str {
        match self {
            Language::En => "en",
            Language::It => "it",
        }
    }

    /// The BCP 47 tag the robot clients send (`en-US`, `it-IT`).
    pub fn bcp47(self) -> &'static str {
        match self {
            Language::En => "en-US",
            Language::It => "it-IT",
        }
    }

    /// The language's name in English, for prompts.
    pub fn english_name(self) -> &'static str {
        match self {
            Language::En => "English",
            Language::It => "Italian",
        }
    }

    /// The other language: where matching falls back when this one finds nothing.
    pub fn other(self) -> Language {
        match self {
            Language::En => Language::It,
            Language::It => Language::En,
        }
    }
}

impl fmt::Display for Language {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.code())
    }
}

impl FromStr for Language {
    type Err = UnknownLanguage;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Language::from_tag(s).ok_or_else(|| UnknownLanguage(s.to_owned()))
    }
}

/// Written as the two-letter code; read from any spelling [`Language::from_tag`] accepts.
impl Serialize for Language {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.code())
    }
}

impl<'de> Deserialize<'de> for Language {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// The language of a user's words, when they say it clearly: Italian or English only
/// (what we converse in), by `whatlang`'s trigram model, and only for a text of at least
/// [`MIN_DETECTION_WORDS`] words whose detection confidence between the two is at least
/// [`MIN_DETECTION_CONFIDENCE`]. Short turns ("ok", "sì va bene") say nothing. (`whatlang`'s
/// own `is_reliable` is calibrated for 69 languages and refuses most spoken sentences.)
pub fn detect_language(text: &str) -> Option<Language> {
    if text.split_whitespace().count() < MIN_DETECTION_WORDS {
        return None;
    }
    let detector =
        whatlang::Detector::with_allowlist(vec![whatlang::Lang::Ita, whatlang::Lang::Eng]);
    let info = detector.detect(text)?;
    if info.confidence() < MIN_DETECTION_CONFIDENCE {
        return None;
    }
    match info.lang() {
        whatlang::Lang::Ita => Some(Language::It),
        whatlang::Lang::Eng => Some(Language::En),
        _ => None,
    }
}

/// Fewer words than this never decide a session's language.
pub const MIN_DETECTION_WORDS: usize = 4;
/// `whatlang`'s confidence (0 to 1) between Italian and English needed to decide.
pub const MIN_DETECTION_CONFIDENCE: f64 = 0.5;

/// Folds a text for matching: Unicode lower case, accents removed (`è` → `e`, `æ` → `ae`),
/// every run of non-alphanumeric characters one space, trimmed. Keywords, commands and
/// user sentences are compared in this form by every crate.
pub fn fold_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut pending_space = false;
    for c in text.chars().flat_map(char::to_lowercase) {
        if is_combining_mark(c) {
            continue;
        }
        if c.is_alphanumeric() {
            if pending_space && !out.is_empty() {
                out.push(' ');
            }
            pending_space = false;
            push_folded(&mut out, c);
        } else {
            pending_space = true;
        }
    }
    out
}

/// A combining diacritical mark (`e` + U+0301 is `é` written in two characters).
pub fn is_combining_mark(c: char) -> bool {
    matches!(c, '\u{0300}'..='\u{036F}')
}

/// Pushes `c` (already lower case) without its accent.
pub fn push_folded(out: &mut String, c: char) {
    let folded = match c {
        'à' | 'á' | 'â' | 'ã' | 'ä' | 'å' | 'ā' | 'ă' | 'ą' => 'a',
        'ç' | 'ć' | 'č' => 'c',
        'è' | 'é' | 'ê' | 'ë' | 'ē' | 'ė' | 'ę' | 'ě' => 'e',
        'ì' | 'í' | 'î' | 'ï' | 'ī' | 'į' => 'i',
        'ñ' | 'ń' | 'ň' => 'n',
        'ò' | 'ó' | 'ô' | 'õ' | 'ö' | 'ø' | 'ō' | 'ő' => 'o',
        'ù' | 'ú' | 'û' | 'ü' | 'ū' | 'ů' | 'ű' => 'u',
        'ý' | 'ÿ' => 'y',
        'š' | 'ś' => 's',
        'ž' | 'ź' | 'ż' => 'z',
        'ł' => 'l',
        'æ' => return out.push_str("ae"),
        'œ' => return out.push_str("oe"),
        'ß' => return out.push_str("ss"),
        other => other,
    };
    out.push(folded);
}

/// The language a segment is transcribed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LanguageChoice {
    /// The session's (or the request's) language.
    Given(Language),
    /// Whichever of Italian and English is spoken, where the engine can tell (Whisper); an
    /// engine that cannot transcribes in `fallback`.
    Detect {
        /// The language of an engine that cannot detect.
        fallback: Language,
    },
}

impl LanguageChoice {
    /// The spelling that asks for detection (`language=auto`).
    pub const AUTO: &'static str = "auto";

    /// `auto` detects (falling back to `fallback`); anything else is a language.
    pub fn parse(text: &str, fallback: Language) -> Result<Self, UnknownLanguage> {
        if text.trim().eq_ignore_ascii_case(Self::AUTO) {
            Ok(Self::Detect { fallback })
        } else {
            text.parse::<Language>().map(Self::Given)
        }
    }

    /// A command-line value parser (clap's `value_parser = LanguageChoice::cli_parser(...)`):
    /// [`LanguageChoice::parse`] with `fallback`, its error naming `auto` too.
    pub fn cli_parser(
        fallback: Language,
    ) -> impl Fn(&str) -> Result<Self, String> + Clone + Send + Sync + 'static {
        move |text| Self::parse(text, fallback).map_err(|e| format!("{e}, or auto to detect"))
    }

    /// `auto`, or the language's BCP 47 tag.
    pub fn tag(self) -> &'static str {
        match self {
            Self::Given(language) => language.bcp47(),
            Self::Detect { .. } => Self::AUTO,
        }
    }

    /// The language an engine that cannot detect transcribes in.
    pub fn fallback(self) -> Language {
        match self {
            Self::Given(language) | Self::Detect { fallback: language } => language,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_clients_send_is_normalised() {
        for (tag, expected) in [
            ("en", Some(Language::En)),
            ("en-US", Some(Language::En)),
            ("EN_gb", Some(Language::En)),
            ("en_US.UTF-8", Some(Language::En)),
            ("english", Some(Language::En)),
            ("it-IT", Some(Language::It)),
            ("it", Some(Language::It)),
            ("IT", Some(Language::It)),
            (" it_IT.UTF-8 ", Some(Language::It)),
            ("it_IT@euro", Some(Language::It)),
            ("ita", Some(Language::It)),
            ("Italiano", Some(Language::It)),
            ("fr-FR", None),
            ("", None),
            ("e", None),
            ("itx", None),
            ("it; drop", None),
            ("it-IT-aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa", None),
        ] {
            assert_eq!(Language::from_tag(tag), expected, "{tag:?}");
        }
        let err = "de-DE".parse::<Language>().unwrap_err();
        assert!(err.to_string().contains("de-DE"), "{err}");
    }

    #[test]
    fn serde_writes_the_code_and_reads_any_spelling() {
        assert_eq!(serde_json::to_string(&Language::It).unwrap(), "\"it\"");
        let read: Language = serde_json::from_str("\"it_IT.UTF-8\"").unwrap();
        assert_eq!(read, Language::It);
        assert!(serde_json::from_str::<Language>("\"klingon\"").is_err());
        assert_eq!(Language::It.bcp47(), "it-IT");
        assert_eq!(Language::En.to_string(), "en");
    }

    #[test]
    fn detection_says_italian_or_english_only_when_clear() {
        assert_eq!(
            detect_language("mi piace molto giocare a calcio con i miei amici"),
            Some(Language::It)
        );
        assert_eq!(
            detect_language("i really like playing football with my friends"),
            Some(Language::En)
        );
        assert_eq!(
            detect_language("io ho un cane e due gatti"),
            Some(Language::It)
        );
        assert_eq!(detect_language("ok"), None);
        assert_eq!(detect_language("sì va bene"), None);
    }

    #[test]
    fn folding() {
        assert_eq!(fold_text("L'Arte, è bella!"), "l arte e bella");
        assert_eq!(fold_text("  PERCHE\u{301}  "), "perche");
        assert_eq!(fold_text("Œuvre--straße"), "oeuvre strasse");
        assert_eq!(fold_text("?!"), "");
    }

    #[test]
    fn auto_asks_for_detection_and_anything_else_is_a_language() {
        let it = Language::It;
        assert_eq!(
            LanguageChoice::parse(" Auto ", it).unwrap(),
            LanguageChoice::Detect { fallback: it }
        );
        assert_eq!(
            LanguageChoice::parse("en_US.UTF-8", it).unwrap(),
            LanguageChoice::Given(Language::En)
        );
        assert!(LanguageChoice::parse("automatic", it).is_err());
        assert_eq!(LanguageChoice::Detect { fallback: it }.tag(), "auto");
        assert_eq!(LanguageChoice::Detect { fallback: it }.fallback(), it);
        let parse = LanguageChoice::cli_parser(it);
        assert_eq!(parse("auto"), Ok(LanguageChoice::Detect { fallback: it }));
        let error = parse("klingon").unwrap_err();
        assert!(
            error.contains("klingon") && error.contains("auto"),
            "{error}"
        );
    }
}
