//! The conversation languages and the codes the robot client and the HTTP API use for them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::SttError;

/// A language CAIR converses in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Language {
    /// US English, `en-US`.
    #[default]
    #[serde(rename = "en-US")]
    English,
    /// Italian, `it-IT`.
    #[serde(rename = "it-IT")]
    Italian,
}

impl Language {
    /// The BCP 47 tag the robot client sends (`en-US`, `it-IT`).
    pub fn bcp47(self) -> &'static str {
        match self {
            Language::English => "en-US",
            Language::Italian => "it-IT",
        }
    }

    /// The ISO 639-1 code OpenAI-compatible servers take (`en`, `it`).
    pub fn iso639_1(self) -> &'static str {
        match self {
            Language::English => "en",
            Language::Italian => "it",
        }
    }
}

impl fmt::Display for Language {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.bcp47())
    }
}

impl FromStr for Language {
    type Err = SttError;

    /// Accepts what clients send: `en-US`, `it-IT`, bare `en`/`it`, any region of those languages
    /// (`en-GB`), underscores (`it_IT`), any case, surrounding spaces.
    fn from_str(code: &str) -> Result<Self, Self::Err> {
        let trimmed = code.trim();
        let primary = trimmed
            .split(['-', '_'])
            .next()
            .unwrap_or_default()
            .to_ascii_lowercase();
        match primary.as_str() {
            "en" | "eng" | "english" => Ok(Language::English),
            "it" | "ita" | "italian" => Ok(Language::Italian),
            _ => Err(SttError::UnsupportedLanguage(trimmed.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(code: &str, expected: Option<Language>) {
        let got = code.parse::<Language>().ok();
        assert_eq!(got, expected, "parsing {code:?}");
    }

    #[test]
    fn parses_client_codes() {
        check("en-US", Some(Language::English));
        check("it-IT", Some(Language::Italian));
        check("en", Some(Language::English));
        check("IT", Some(Language::Italian));
        check(" it_it ", Some(Language::Italian));
        check("en-GB", Some(Language::English));
        check("english", Some(Language::English));
        check("fr-FR", None);
        check("", None);
        check("-US", None);
        check("ent", None);
    }

    #[test]
    fn codes_round_trip() {
        for lang in [Language::English, Language::Italian] {
            assert_eq!(lang.bcp47().parse::<Language>().unwrap(), lang);
            assert_eq!(lang.iso639_1().parse::<Language>().unwrap(), lang);
        }
        assert_eq!(Language::Italian.to_string(), "it-IT");
        assert_eq!(
            serde_json::to_string(&Language::English).unwrap(),
            "\"en-US\""
        );
    }

    #[test]
    fn unsupported_code_is_named_in_the_error() {
        let err = "de-DE".parse::<Language>().unwrap_err();
        assert!(err.to_string().contains("de-DE"), "{err}");
    }
}
