//! Word error rate, for benchmarks and accuracy checks.

/// Word-level edit counts of a hypothesis against a reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WordErrors {
    /// Substitutions + deletions + insertions of the best alignment.
    pub edits: usize,
    /// Words in the reference.
    pub reference_words: usize,
}

impl WordErrors {
    /// Adds another utterance's counts (a corpus WER is total edits over total reference words).
    pub fn add(&mut self, other: WordErrors) {
        self.edits += other.edits;
        self.reference_words += other.reference_words;
    }

    /// Edits per reference word; 0 for an empty reference and empty hypothesis, and the number of
    /// inserted words when only the reference is empty.
    pub fn rate(&self) -> f64 {
        if self.reference_words == 0 {
            self.edits as f64
        } else {
            self.edits as f64 / self.reference_words as f64
        }
    }
}

/// Levenshtein distance over whitespace-separated words (both texts should be normalised first).
pub fn word_error_rate(reference: &str, hypothesis: &str) -> WordErrors {
    let r: Vec<&str> = reference.split_whitespace().collect();
    let h: Vec<&str> = hypothesis.split_whitespace().collect();
    // One row of the dynamic programme at a time: prev[j] = distance(r[..i], h[..j]).
    let mut prev: Vec<usize> = (0..=h.len()).collect();
    let mut cur = vec![0usize; h.len() + 1];
    for i in 1..=r.len() {
        cur[0] = i;
        for j in 1..=h.len() {
            let sub = prev[j - 1] + usize::from(r[i - 1] != h[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    WordErrors {
        edits: prev[h.len()],
        reference_words: r.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(reference: &str, hypothesis: &str, edits: usize) {
        let e = word_error_rate(reference, hypothesis);
        assert_eq!(e.edits, edits, "{reference:?} vs {hypothesis:?}");
        assert_eq!(e.reference_words, reference.split_whitespace().count());
    }

    #[test]
    fn counts_edits() {
        check("a b c", "a b c", 0);
        check("a b c", "a x c", 1);
        check("a b c", "a c", 1);
        check("a b c", "a b c d", 1);
        check("a b c", "", 3);
        check("", "x y", 2);
        check("", "", 0);
        check("i like football", "i like foot ball", 2);
        check("the cat sat", "sat the cat", 2);
    }

    #[test]
    fn corpus_rate_sums_counts() {
        let mut total = WordErrors::default();
        total.add(word_error_rate("a b", "a"));
        total.add(word_error_rate("c d e f", "c d e f"));
        assert_eq!(total.rate(), 1.0 / 6.0);
    }
}
