//! The conversation languages: the workspace's one [`Language`] type (from `dialogue-state`),
//! which reads every spelling clients send (`en-US`, `it`, `it_IT.UTF-8`, ...), and
//! [`LanguageChoice`]: a given language, or whichever of the two is spoken.

use dialogue_state::UnknownLanguage;
pub use dialogue_state::{Language, LanguageChoice};

impl From<UnknownLanguage> for crate::SttError {
    fn from(error: UnknownLanguage) -> Self {
        crate::SttError::UnsupportedLanguage(error.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_codes_parse_and_an_unsupported_one_is_named() {
        assert_eq!("en-US".parse::<Language>().unwrap(), Language::En);
        assert_eq!(" it_it ".parse::<Language>().unwrap(), Language::It);
        let err: crate::SttError = "de-DE".parse::<Language>().unwrap_err().into();
        assert!(err.to_string().contains("de-DE"), "{err}");
    }
}
