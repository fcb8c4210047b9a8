//! The two conversation languages and a per-language container.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A conversation language of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Language {
    /// English (`en`, `en-US`, `en-GB`, ...).
    En,
    /// Italian (`it`, `it-IT`, ...).
    It,
}

impl Language {
    /// Both languages, English first.
    pub const ALL: [Language; 2] = [Language::En, Language::It];

    /// Parses a BCP 47 tag by its primary subtag, case-insensitively: `en`, `en-US`, `EN_us`, `it-IT`.
    pub fn from_tag(tag: &str) -> Option<Language> {
        let primary = tag.split(['-', '_']).next().unwrap_or_default();
        if primary.eq_ignore_ascii_case("en") {
            Some(Language::En)
        } else if primary.eq_ignore_ascii_case("it") {
            Some(Language::It)
        } else {
            None
        }
    }

    /// The two-letter code used in language tags and sentence ids.
    pub fn code(self) -> &'static str {
        match self {
            Language::En => "en",
            Language::It => "it",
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

/// A language tag that is neither English nor Italian.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unsupported language tag {0:?} (expected en, en-US, it, it-IT, ...)")]
pub struct UnknownLanguage(pub String);

impl FromStr for Language {
    type Err = UnknownLanguage;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Language::from_tag(s.trim()).ok_or_else(|| UnknownLanguage(s.to_owned()))
    }
}

/// One value per language.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PerLanguage<T> {
    /// The English value.
    pub en: T,
    /// The Italian value.
    pub it: T,
}

impl<T> PerLanguage<T> {
    /// The value for `language`.
    pub fn get(&self, language: Language) -> &T {
        match language {
            Language::En => &self.en,
            Language::It => &self.it,
        }
    }

    /// The value for `language`, mutably.
    pub fn get_mut(&mut self, language: Language) -> &mut T {
        match language {
            Language::En => &mut self.en,
            Language::It => &mut self.it,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags() {
        for (tag, expected) in [
            ("en", Some(Language::En)),
            ("en-US", Some(Language::En)),
            ("EN_gb", Some(Language::En)),
            ("it-IT", Some(Language::It)),
            ("it", Some(Language::It)),
            ("IT", Some(Language::It)),
            ("fr-FR", None),
            ("", None),
            ("eng", None),
        ] {
            assert_eq!(Language::from_tag(tag), expected, "{tag}");
        }
        assert!("de".parse::<Language>().is_err());
        assert_eq!(" it-IT ".parse::<Language>(), Ok(Language::It));
    }
}
