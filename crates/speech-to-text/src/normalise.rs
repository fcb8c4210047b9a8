//! Text normalisation to the form the robot client puts in a turn's XML (protocol.md, "A dialogue
//! turn"): lower case, punctuation stripped, whitespace collapsed, at most 512 characters.

/// Longest normalised text, in characters (Unicode scalar values), as the protocol allows a piece.
pub const MAX_TEXT_CHARS: usize = 512;

/// Normalises an engine's raw output.
///
/// - Letters are lower-cased (Unicode-aware: `È` becomes `è`); letters and digits are kept.
/// - An apostrophe between two letters or digits is kept, as `'`: the dialogue manager's patterns
///   match `don't` and Italian elisions such as `l'acqua`, which would become other words without
///   it. Typographic apostrophes (`’`, `ʼ`) become `'`.
/// - Any other character (punctuation, symbols, control characters, whitespace) separates words,
///   so `twenty-one` gives `twenty one` and `yes,no` gives `yes no`.
/// - Words are joined by single spaces, with none at either end.
/// - The result is cut to at most [`MAX_TEXT_CHARS`] characters at a word boundary; a single word
///   longer than that is cut inside it.
pub fn normalise(raw: &str) -> String {
    let chars: Vec<char> = raw.chars().collect();
    let mut words: Vec<String> = Vec::new();
    let mut word = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if c.is_alphanumeric() {
            word.extend(c.to_lowercase());
        } else if is_apostrophe(c)
            && !word.is_empty()
            && chars.get(i + 1).is_some_and(|n| n.is_alphanumeric())
        {
            word.push('\'');
        } else if !word.is_empty() {
            words.push(std::mem::take(&mut word));
        }
    }
    if !word.is_empty() {
        words.push(word);
    }
    join_within_limit(&words, MAX_TEXT_CHARS)
}

fn is_apostrophe(c: char) -> bool {
    matches!(c, '\'' | '\u{2019}' | '\u{02BC}')
}

/// Joins words with single spaces while the result stays within `limit` characters.
fn join_within_limit(words: &[String], limit: usize) -> String {
    let mut out = String::new();
    let mut len = 0usize;
    for w in words {
        let wlen = w.chars().count();
        let sep = usize::from(!out.is_empty());
        if len + sep + wlen > limit {
            if out.is_empty() {
                // One word longer than the limit: better a cut word than no text at all.
                out.extend(w.chars().take(limit));
            }
            break;
        }
        if sep == 1 {
            out.push(' ');
        }
        out.push_str(w);
        len += sep + wlen;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(raw: &str, expected: &str) {
        assert_eq!(normalise(raw), expected, "normalising {raw:?}");
    }

    #[test]
    fn lower_cases_and_strips_punctuation() {
        check("Hello, World!", "hello world");
        check(
            "What's the weather like in Genoa?",
            "what's the weather like in genoa",
        );
        check("I like football.", "i like football");
        check("«Ciao», disse.", "ciao disse");
        check("È PERCHÉ", "è perché");
        check("twenty-one (21) items; ok...", "twenty one 21 items ok");
        check("yes,no", "yes no");
    }

    #[test]
    fn keeps_only_inner_apostrophes() {
        check("don't", "don't");
        check("L\u{2019}acqua è fredda", "l'acqua è fredda");
        check("'quoted' words'", "quoted words");
        check("rock 'n' roll", "rock n roll");
        check("it's'", "it's");
    }

    #[test]
    fn collapses_whitespace() {
        check("  i\tlike \n\n football  ", "i like football");
        check("", "");
        check(" \t\n", "");
        check("?!.,;", "");
        check("a\u{0}b", "a b");
    }

    #[test]
    fn cuts_at_a_word_boundary() {
        let word = "abcdefghi"; // 9 characters, 10 with its separator
        let raw = vec![word; 60].join(" "); // 599 characters
        let out = normalise(&raw);
        assert!(out.chars().count() <= MAX_TEXT_CHARS);
        // 51 words take 51*9 + 50 = 509 characters; a 52nd would make 519.
        assert_eq!(out.split(' ').count(), 51);
        assert!(out.split(' ').all(|w| w == word), "a word was cut: {out}");
    }

    #[test]
    fn exactly_the_limit_is_kept_whole() {
        let raw = format!("{} {}", "a".repeat(255), "b".repeat(256));
        assert_eq!(normalise(&raw).chars().count(), 512);
    }

    #[test]
    fn counts_characters_not_bytes() {
        // 'è' is two bytes in UTF-8: 300 of them are 600 bytes but 300 characters.
        let raw = format!("{} {}", "è".repeat(300), "à".repeat(211));
        let out = normalise(&raw);
        assert_eq!(out.chars().count(), 512);
        let raw = format!("{} {}", "è".repeat(300), "à".repeat(212));
        assert_eq!(normalise(&raw), "è".repeat(300));
    }

    #[test]
    fn an_overlong_single_word_is_cut() {
        let out = normalise(&"x".repeat(1000));
        assert_eq!(out, "x".repeat(MAX_TEXT_CHARS));
    }
}
