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
