//! Free Spoken Digit Dataset recordings, `{digit}_{speaker}_{index}.wav` (8 kHz mono, 16 bit).
//!
//! The repository holds digits 0-9 of indices 0-12 for george, jackson, nicolas and theo (and the
//! few others `fixtures/fsdd/README.md` lists); `CAIR_FSDD_DIR` names the folder of a larger copy
//! (the one holding `recordings/`), for benchmarks that want more.

use std::ops::Range;
use std::path::PathBuf;

use speech::audio::{Audio, load_wav, resample};

/// The dataset's sample rate.
pub const SAMPLE_RATE: u32 = 8000;

/// The variable naming a folder with the whole dataset's `recordings/`.
pub const DIR_VARIABLE: &str = "CAIR_FSDD_DIR";

/// The dataset folder in use: `CAIR_FSDD_DIR`, else the repository's subset.
pub fn dir() -> PathBuf {
    std::env::var_os(DIR_VARIABLE)
        .map(PathBuf::from)
        .unwrap_or_else(|| crate::fixtures().join("fsdd"))
}

/// The path of a recording named like `3_theo_20` (with or without `.wav`).
pub fn path(name: &str) -> PathBuf {
    let file = if name.ends_with(".wav") {
        name.to_owned()
    } else {
        format!("{name}.wav")
    };
    dir().join("recordings").join(file)
}

/// A recording as the bytes of its WAV file.
pub fn bytes(name: &str) -> Vec<u8> {
    let path = path(name);
    std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "cannot read {}: {e} (the repository holds indices 0-12 of each digit and speaker; \
             set {DIR_VARIABLE} to the whole dataset for others)",
            path.display()
        )
    })
}

/// A recording decoded at its own rate ([`SAMPLE_RATE`]).
pub fn audio(name: &str) -> Audio {
    let audio = load_wav(&bytes(name)).unwrap_or_else(|e| panic!("{}: {e}", path(name).display()));
    assert_eq!(
        audio.sample_rate,
        SAMPLE_RATE,
        "{}: not at 8 kHz",
        path(name).display()
    );
    audio
}

/// A recording's samples at `rate` (resampled when it is not [`SAMPLE_RATE`]).
pub fn samples(name: &str, rate: u32) -> Vec<f32> {
    let audio = audio(name);
    if rate == SAMPLE_RATE {
        audio.samples
    } else {
        resample(&audio, rate).samples
    }
}

/// Digit `digit` said by `speaker`, take `index`, at `rate`.
pub fn recording(digit: usize, speaker: &str, index: usize, rate: u32) -> Vec<f32> {
    samples(&format!("{digit}_{speaker}_{index}"), rate)
}

/// The ten digits of each index in turn (0-9 of the first index, then of the next), each
/// recording resampled on its own, concatenated.
pub fn digits(speaker: &str, indices: Range<usize>, rate: u32) -> Vec<f32> {
    indices
        .flat_map(|i| (0..10).map(move |d| (d, i)))
        .flat_map(|(d, i)| recording(d, speaker, i, rate))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_subset_holds_what_its_readme_says() {
        if std::env::var_os(DIR_VARIABLE).is_some() {
            return; // Another copy is in use; its contents are its own.
        }
        let files = std::fs::read_dir(dir().join("recordings")).unwrap().count();
        assert_eq!(files, 4 * 10 * 13 + 5);
        for speaker in ["george", "jackson", "nicolas", "theo"] {
            let all = digits(speaker, 0..13, SAMPLE_RATE);
            // Each recording is about 0.2-0.8 s: 130 of them make 40-100 s.
            let seconds = all.len() as f64 / f64::from(SAMPLE_RATE);
            assert!((40.0..100.0).contains(&seconds), "{speaker}: {seconds} s");
        }
    }

    #[test]
    #[should_panic(expected = "CAIR_FSDD_DIR")]
    fn a_recording_outside_the_subset_names_the_variable() {
        if std::env::var_os(DIR_VARIABLE).is_some() {
            panic!("{DIR_VARIABLE} is set");
        }
        bytes("0_george_49");
    }
}
