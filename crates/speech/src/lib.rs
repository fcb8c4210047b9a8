//! Audio loading, resampling, the RMS segmenter and offline speaker identification (GE2E encoder). No HTTP.
