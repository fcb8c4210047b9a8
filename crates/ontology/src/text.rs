//! Text normalisation shared by keywords and user sentences, so both sides fold the same way.
//!
//! Rules: Unicode lower-casing; accents folded (`è`, `é` and `e` + U+0301 all become `e`; `æ`, `œ`,
//! `ß` become `ae`, `oe`, `ss`); a word is a run of alphanumeric characters (`ə` is a letter); every
//! other character (spaces, punctuation, hyphens, straight and curly apostrophes) separates words,
//! so the Italian elision `l'arte` gives the words `l` `arte` and `rock-and-roll` gives three words.

/// A normalised text: the folded words, stored in one buffer.
#[derive(Debug, Default, Clone)]
pub(crate) struct Words {
    buf: String,
    spans: Vec<(usize, usize)>,
}

impl Words {
    pub(crate) fn new(text: &str) -> Words {
        let mut words = Words {
            buf: String::with_capacity(text.len()),
            spans: Vec::with_capacity(text.len() / 4 + 1),
        };
        let mut start = 0;
        for c in text.chars() {
            if is_combining_mark(c) {
                // A decomposed accent: dropped, and it does not split the word.
                continue;
            }
            if c.is_alphanumeric() {
                for lower in c.to_lowercase() {
                    push_folded(&mut words.buf, lower);
                }
            } else if words.buf.len() > start {
                words.spans.push((start, words.buf.len()));
                start = words.buf.len();
            }
        }
        if words.buf.len() > start {
            words.spans.push((start, words.buf.len()));
        }
        words
    }

    pub(crate) fn len(&self) -> usize {
        self.spans.len()
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    pub(crate) fn iter(&self) -> impl Iterator<Item = &str> + '_ {
        self.spans.iter().map(|&(a, b)| &self.buf[a..b])
    }
}

/// The normalised form of `text`: folded words joined by single spaces (`"L'Arte, è bella!"` →
/// `"l arte e bella"`). Keywords and user sentences are compared in this form.
pub fn normalize(text: &str) -> String {
    let words = Words::new(text);
    let mut out = String::with_capacity(words.buf.len() + words.len());
    for (i, w) in words.iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        out.push_str(w);
    }
    out
}

use dialogue_state::{is_combining_mark, push_folded};

/// Italian elided prefixes (`l'`, `dell'`, `un'` ...), longest first. A recorder that strips
/// apostrophes turns `l'arte` into `larte`; the Italian matcher then retries without the prefix.
pub(crate) const ITALIAN_ELISIONS: [&str; 13] = [
    "quell", "dell", "dall", "nell", "sull", "coll", "sant", "all", "bell", "un", "l", "d", "c",
];

/// `word` without an Italian elided prefix, when the rest starts with a vowel or `h` and has at
/// least three letters.
pub(crate) fn strip_italian_elision(word: &str) -> impl Iterator<Item = &str> + '_ {
    ITALIAN_ELISIONS.iter().filter_map(move |prefix| {
        let rest = word.strip_prefix(prefix)?;
        let first = rest.chars().next()?;
        (matches!(first, 'a' | 'e' | 'i' | 'o' | 'u' | 'h') && rest.chars().count() >= 3)
            .then_some(rest)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(input: &str, expected: &str) {
        assert_eq!(normalize(input), expected, "normalize({input:?})");
    }

    #[test]
    fn folding() {
        check("Hello, World!", "hello world");
        check("  L'Arte è   bella!!", "l arte e bella");
        check("dell’acqua", "dell acqua");
        check("perché? Perche\u{301}!", "perche perche");
        check("CITTÀ città citta'", "citta citta citta");
        check("rock-and-roll", "rock and roll");
        check("Sei mai statə in montagna?", "sei mai statə in montagna");
        check("Straße Œuvre", "strasse oeuvre");
        check("the 1990s", "the 1990s");
        check("...", "");
        check("", "");
    }

    #[test]
    fn elision() {
        assert_eq!(strip_italian_elision("larte").collect::<Vec<_>>(), ["arte"]);
        assert_eq!(strip_italian_elision("dellacqua").next(), Some("acqua"));
        // Candidates only: the matcher keeps those that are keyword words.
        assert_eq!(strip_italian_elision("latte").collect::<Vec<_>>(), ["atte"]);
        assert_eq!(strip_italian_elision("lo").count(), 0);
    }
}
