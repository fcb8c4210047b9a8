//! From Whisper's generated tokens to text: byte-level BPE decoding, special tokens dropped, and
//! the guards CTranslate2 does not have (a loop of repeated tokens is cut to one occurrence).
//!
//! Whisper's vocabulary is GPT-2's byte-level BPE: each token is a string of printable characters
//! that stand for bytes through GPT-2's `bytes_to_unicode` table. Decoding maps every character
//! back to its byte and reads the bytes as UTF-8; that is all the tokenizer's decoder does for
//! these tokens, so no tokenizer library is needed.

/// Whether GPT-2's `bytes_to_unicode` writes byte `b` as itself (printable Latin-1).
#[allow(clippy::manual_range_contains)] // `contains` is not a const fn
const fn printable(b: u32) -> bool {
    (b >= 0x21 && b <= 0x7e) || (b >= 0xa1 && b <= 0xac) || b >= 0xae
}

/// The bytes written shifted, in byte order: byte `SHIFTED[n]` is written as U+0100 + n.
const SHIFTED: [u8; 68] = {
    let mut out = [0u8; 68];
    let (mut b, mut n) = (0u32, 0usize);
    while b < 0x100 {
        if !printable(b) {
            out[n] = b as u8;
            n += 1;
        }
        b += 1;
    }
    assert!(n == 68, "GPT-2 shifts 68 bytes");
    out
};

/// GPT-2's `bytes_to_unicode`, inverted (character -> byte).
fn byte_of(c: char) -> Option<u8> {
    let code = c as u32;
    if code < 0x100 {
        return printable(code).then_some(code as u8);
    }
    SHIFTED.get((code - 0x100) as usize).copied()
}

/// True for Whisper's control tokens (`<|endoftext|>`, `<|it|>`, `<|0.00|>`, ...).
pub fn is_special(token: &str) -> bool {
    token.starts_with("<|") && token.ends_with("|>")
}

/// Decodes generated token strings to text, skipping special tokens; invalid UTF-8 (a character
/// cut between tokens) becomes U+FFFD rather than an error.
pub fn decode(tokens: &[String]) -> String {
    let mut bytes = Vec::new();
    for token in tokens.iter().filter(|t| !is_special(t)) {
        for c in token.chars() {
            match byte_of(c) {
                Some(b) => bytes.push(b),
                // Not a byte-level character: keep it as it is.
                None => bytes.extend_from_slice(c.to_string().as_bytes()),
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Longest block, in tokens, that [`collapse_loops`] looks for.
const MAX_PERIOD: usize = 16;
/// A block repeated this many times in a row is a loop, not speech.
const MIN_REPEATS: usize = 3;

/// Cuts every run of a block of 1..=16 tokens repeated 3 or more times in a row down to one
/// occurrence. Whisper on a long silence or a noisy clip can loop on a phrase until the length
/// cap; people do not say the same words three times running often enough to lose anything.
pub fn collapse_loops<T: PartialEq + Clone>(tokens: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(tokens.len());
    let mut i = 0;
    while i < tokens.len() {
        let mut skipped = false;
        for period in 1..=MAX_PERIOD {
            if i + period * MIN_REPEATS > tokens.len() {
                break;
            }
            let block = &tokens[i..i + period];
            let mut repeats = 1;
            while i + (repeats + 1) * period <= tokens.len()
                && &tokens[i + repeats * period..i + (repeats + 1) * period] == block
            {
                repeats += 1;
            }
            if repeats >= MIN_REPEATS {
                out.extend_from_slice(block);
                i += repeats * period;
                skipped = true;
                break;
            }
        }
        if !skipped {
            out.push(tokens[i].clone());
            i += 1;
        }
    }
    out
}

/// Most tokens to generate for `seconds` of audio: fast speech is about 4 words (6-8 tokens) a
/// second; twice that plus a margin never cuts speech and stops a loop early (Whisper's own cap,
/// 448, would let a 2 s clip loop for seconds of decoding).
pub fn token_cap(seconds: f64, prompt_len: usize) -> usize {
    let speech = (seconds.max(0.0) * 15.0).ceil() as usize + 16;
    (prompt_len + speech).min(448)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(tokens: &[&str]) -> Vec<String> {
        tokens.iter().map(|t| t.to_string()).collect()
    }

    #[test]
    fn byte_table_is_gpt2s() {
        // 'Ġ' (U+0120) is the space, 'Ċ' (U+010A) the newline, 'Ã' + '¨' the two bytes of 'è'.
        assert_eq!(byte_of('Ġ'), Some(b' '));
        assert_eq!(byte_of('Ċ'), Some(b'\n'));
        assert_eq!(byte_of('!'), Some(b'!'));
        assert_eq!(byte_of('\u{ad}'), None);
        // The table is a bijection onto 0..=255.
        let mut seen = [false; 256];
        for code in (0x21u32..0x100).chain(0x100..0x144) {
            if let Some(b) = char::from_u32(code).and_then(byte_of) {
                assert!(!seen[b as usize], "byte {b} twice");
                seen[b as usize] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn decodes_italian_and_drops_control_tokens() {
        let tokens = strings(&[
            "<|startoftranscript|>",
            "<|it|>",
            "ĠIl",
            "Ġmio",
            "Ġcibo",
            "ĠÃ¨",
            "Ġla",
            "Ġpizza",
            ".",
            "<|endoftext|>",
        ]);
        // 'è' is bytes C3 A8, written 'Ã' '¨' in the vocabulary, in one token or split in two.
        assert_eq!(decode(&tokens), " Il mio cibo è la pizza.");
        let split = strings(&["ĠÃ", "¨"]);
        assert_eq!(decode(&split), " è");
    }

    #[test]
    fn loops_are_cut_and_speech_is_kept() {
        let looped = [1, 2, 3, 4, 5, 4, 5, 4, 5, 4, 5, 6];
        assert_eq!(collapse_loops(&looped), vec![1, 2, 3, 4, 5, 6]);
        let single = [7, 7, 7, 7, 7];
        assert_eq!(collapse_loops(&single), vec![7]);
        // Twice is speech ("no no"), not a loop.
        let twice = [1, 9, 9, 2, 3, 2, 3];
        assert_eq!(collapse_loops(&twice), twice.to_vec());
    }

    #[test]
    fn the_cap_grows_with_the_audio_and_stops_at_448() {
        assert!(token_cap(2.0, 4) < token_cap(5.0, 4));
        assert!(token_cap(5.0, 4) >= 4 + 5 * 8);
        assert_eq!(token_cap(60.0, 4), 448);
    }
}
