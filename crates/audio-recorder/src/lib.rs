//! The Audio Recorder service: cuts a turn's audio into speech segments, transcribes and identifies each.
