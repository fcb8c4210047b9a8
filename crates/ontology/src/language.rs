//! The conversation languages (one type for every crate, from `dialogue-state`) and a
//! per-language container.

use serde::{Deserialize, Serialize};

pub use dialogue_state::{Language, UnknownLanguage};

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
