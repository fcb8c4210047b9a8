//! Short sentences in Italian and English synthesised by espeak-ng, with their transcripts
//! (`fixtures/espeak`, listed in `sentences.tsv`; `make-fixtures.sh` regenerates them).

use std::path::PathBuf;

use speech::audio::{Audio, load_wav};

/// The folder of the recordings and `sentences.tsv`.
pub fn dir() -> PathBuf {
    crate::fixtures().join("espeak")
}

/// One recording, decoded (`en-05.wav`, `it-01.wav`, ...).
pub fn audio(name: &str) -> Audio {
    let path = dir().join(name);
    let bytes =
        std::fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    load_wav(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Panics unless every one of `words` is a word of `transcript` (space-separated).
pub fn assert_words(transcript: &str, words: &[&str]) {
    let heard: Vec<&str> = transcript.split(' ').collect();
    for w in words {
        assert!(heard.contains(w), "{w:?} not in transcript {transcript:?}");
    }
}

/// One line of `sentences.tsv`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sentence {
    /// The recording, in [`dir`].
    pub file: String,
    /// The language code as written (`en`, `it`).
    pub language: String,
    /// What is said.
    pub text: String,
}

/// Every sentence of `sentences.tsv` (`file`, `language`, `voice`, `text`, tab-separated;
/// blank lines and `#` comments skipped); a line with fewer columns fails naming its number.
pub fn sentences() -> Vec<Sentence> {
    let path = dir().join("sentences.tsv");
    let tsv = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    tsv.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
        .map(
            |(n, l)| match l.split('\t').collect::<Vec<_>>().as_slice() {
                [file, language, _voice, text, ..] => Sentence {
                    file: (*file).to_owned(),
                    language: (*language).to_owned(),
                    text: (*text).to_owned(),
                },
                _ => panic!(
                    "{}:{}: expected 4 tab-separated columns",
                    path.display(),
                    n + 1
                ),
            },
        )
        .collect()
}
