//! Who is registered, how much each one spoke in the moving window (the paper's D_i), and
//! who spoke in the current turn.

use dialogue_state::{DialogueStatistics, GENERIC_SPEAKER, SpeakingTime, Turn};
use serde::Serialize;

use crate::{PolicyConfig, PolicyError};

/// D values closer than this are a tie (they are shares in [0, 1]).
const TIE: f64 = 1e-12;

/// The registered speakers: `mapping_index_speaker` without the generic speaker, in
/// mapping order. Roster indices are positions in this list.
#[derive(Debug, Clone)]
pub(crate) struct Roster<'a> {
    ids: Vec<&'a str>,
    /// The first 8 bytes of each id: profile ids are looked up for every window entry and
    /// latest turn, and most comparisons fail on this word without a `memcmp`.
    prefixes: Vec<u64>,
}

fn prefix(id: &str) -> u64 {
    let bytes = id.as_bytes();
    match bytes.first_chunk::<8>() {
        Some(word) => u64::from_le_bytes(*word),
        None => {
            let mut word = [0u8; 8];
            word[..bytes.len()].copy_from_slice(bytes);
            u64::from_le_bytes(word)
        }
    }
}

impl<'a> Roster<'a> {
    pub(crate) fn new(stats: &'a DialogueStatistics) -> Result<Self, PolicyError> {
        let ids: Vec<&str> = stats
            .mapping_index_speaker
            .iter()
            .map(String::as_str)
            .filter(|id| *id != GENERIC_SPEAKER)
            .collect();
        if ids.len() <= 32 {
            for (i, a) in ids.iter().enumerate() {
                if ids[..i].contains(a) {
                    return Err(PolicyError::DuplicateSpeaker((*a).to_owned()));
                }
            }
        } else {
            let mut sorted = ids.clone();
            sorted.sort_unstable();
            if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                return Err(PolicyError::DuplicateSpeaker(w[0].to_owned()));
            }
        }
        let prefixes = ids.iter().map(|id| prefix(id)).collect();
        Ok(Self { ids, prefixes })
    }

    pub(crate) fn len(&self) -> usize {
        self.ids.len()
    }

    pub(crate) fn id(&self, index: usize) -> &'a str {
        self.ids[index]
    }

    pub(crate) fn index(&self, id: &str) -> Option<usize> {
        let key = prefix(id);
        self.prefixes
            .iter()
            .zip(&self.ids)
            .position(|(&p, known)| p == key && *known == id)
    }
}

/// How much one registered speaker took part in the moving window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Participation {
    pub profile_id: String,
    /// Seconds of speech in the moving window.
    pub speaking_time: f64,
    /// Words in the moving window.
    pub words: u64,
    /// The paper's D_i = γ1·T_i + γ2·W_i, T_i and W_i this speaker's shares of the
    /// window's speaking time and words (among registered speakers).
    pub dominance: f64,
}

/// Moving-window totals and D of every registered speaker, in roster order.
#[derive(Debug, Clone)]
pub(crate) struct Totals {
    pub(crate) time: Vec<f64>,
    pub(crate) words: Vec<u64>,
    pub(crate) dominance: Vec<f64>,
}

pub(crate) fn speaking_time(profile_id: &str, time: &SpeakingTime) -> Result<f64, PolicyError> {
    if let SpeakingTime::Text(text) = time
        && let Some(t) = plain_decimal(text)
    {
        return Ok(t);
    }
    time.seconds()
        .filter(|t| t.is_finite() && *t >= 0.0)
        .ok_or_else(|| PolicyError::InvalidSpeakingTime {
            profile_id: profile_id.to_owned(),
            value: serde_json::to_string(time).unwrap_or_default(),
        })
}

/// `digits[.digits]` with at most 15 digits, the form of every window time the client
/// writes, read exactly as `str::parse` reads it (both the digits and the power of ten are
/// exact doubles, and one division rounds correctly: Clinger's fast path) but a few times
/// faster; anything else is left to `str::parse`.
fn plain_decimal(text: &str) -> Option<f64> {
    const POW10: [f64; 16] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    ];
    let mut mantissa = 0u64;
    let mut digits = 0usize;
    let mut fraction: Option<usize> = None;
    for &b in text.as_bytes() {
        match b {
            b'0'..=b'9' => {
                digits += 1;
                if digits > 15 {
                    return None;
                }
                mantissa = mantissa * 10 + u64::from(b - b'0');
                if let Some(f) = fraction.as_mut() {
                    *f += 1;
                }
            }
            b'.' if fraction.is_none() => fraction = Some(0),
            _ => return None,
        }
    }
    (digits > 0).then(|| mantissa as f64 / POW10[fraction.unwrap_or(0)])
}

impl Totals {
    /// Sums the moving window per registered speaker. Entries of anyone else (the generic
    /// speaker, someone no longer registered) are left out of the totals, so the shares are
    /// among the people the robot can address. Every entry's time is still validated.
    pub(crate) fn new(
        stats: &DialogueStatistics,
        roster: &Roster<'_>,
        config: &PolicyConfig,
    ) -> Result<Self, PolicyError> {
        let n = roster.len();
        let mut time = vec![0.0; n];
        let mut words = vec![0u64; n];
        let mut times = Vec::with_capacity(stats.moving_window.len());
        for entry in &stats.moving_window {
            times.push(speaking_time(&entry.profile_id, &entry.speaking_time)?);
        }
        // The paper's M, by the client's rule: an entry is kept while the entries newer
        // than it total at most M.
        let first = match config.window_s {
            None => 0,
            Some(m) => {
                let mut newer = 0.0;
                let mut first = times.len();
                while first > 0 && newer <= m {
                    first -= 1;
                    newer += times[first];
                }
                first
            }
        };
        for (entry, &t) in stats.moving_window.iter().zip(&times).skip(first) {
            if let Some(i) = roster.index(&entry.profile_id) {
                time[i] += t;
                words[i] = words[i].saturating_add(entry.number_of_words);
            }
        }
        let total_time: f64 = time.iter().sum();
        let total_words: u64 = words.iter().fold(0u64, |a, &w| a.saturating_add(w));
        let dominance = (0..n)
            .map(|i| {
                let t = if total_time > 0.0 {
                    time[i] / total_time
                } else {
                    0.0
                };
                let w = if total_words > 0 {
                    words[i] as f64 / total_words as f64
                } else {
                    0.0
                };
                config.gamma_time * t + config.gamma_words * w
            })
            .collect();
        Ok(Self {
            time,
            words,
            dominance,
        })
    }

    /// The least active eligible speaker: argmin D. Ties (within 1e-12) go to, in order:
    /// someone other than `last_speaker`, someone other than `last_addressed`, the lowest
    /// mapping index.
    pub(crate) fn least_active(
        &self,
        eligible: impl Fn(usize) -> bool,
        last_speaker: Option<usize>,
        last_addressed: Option<usize>,
    ) -> Option<usize> {
        let min = (0..self.dominance.len())
            .filter(|&i| eligible(i))
            .map(|i| self.dominance[i])
            .fold(f64::INFINITY, f64::min);
        (0..self.dominance.len())
            .filter(|&i| eligible(i) && self.dominance[i] <= min + TIE)
            .min_by_key(|&i| (Some(i) == last_speaker, Some(i) == last_addressed, i))
    }
}

/// Moving-window participation of every registered speaker, in mapping order.
pub fn participation(
    stats: &DialogueStatistics,
    config: &PolicyConfig,
) -> Result<Vec<Participation>, PolicyError> {
    config.validate()?;
    let roster = Roster::new(stats)?;
    let totals = Totals::new(stats, &roster, config)?;
    Ok((0..roster.len())
        .map(|i| Participation {
            profile_id: roster.id(i).to_owned(),
            speaking_time: totals.time[i],
            words: totals.words[i],
            dominance: totals.dominance[i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::plain_decimal;

    proptest! {
        #[test]
        fn any_short_decimal_reads_as_str_parse(int in 0u64..1_000_000_000, frac in 0u64..1_000_000, width in 0usize..7) {
            let text = if width == 0 { int.to_string() } else { format!("{int}.{:0width$}", frac % 10u64.pow(width as u32)) };
            prop_assert_eq!(plain_decimal(&text), Some(text.parse::<f64>().unwrap()));
        }
    }

    #[test]
    fn plain_decimals_read_as_str_parse_reads_them() {
        let exact = [
            "0",
            "3.2",
            "2.051",
            "12.112",
            "0.1",
            "7.874",
            "300",
            "1.",
            ".5",
            "123456789012.345",
        ];
        for text in exact {
            assert_eq!(plain_decimal(text), text.parse::<f64>().ok(), "{text}");
        }
        for text in [
            "",
            ".",
            "1e3",
            "-1",
            " 1",
            "1.2.3",
            "1234567890123456",
            "nan",
        ] {
            assert_eq!(plain_decimal(text), None, "{text}");
        }
    }
}

/// Who spoke in the current turn. A piece counts only if its text is not blank.
#[derive(Debug, Clone)]
pub(crate) struct TurnView<'t> {
    /// Roster indices of the registered speakers who spoke, in roster order.
    spoke: Vec<bool>,
    /// The last registered speaker who spoke.
    pub(crate) last_registered: Option<usize>,
    /// The last piece's speaker, whoever it is (generic included).
    pub(crate) last_any: Option<&'t str>,
}

impl<'t> TurnView<'t> {
    pub(crate) fn new(turn: &'t Turn, roster: &Roster<'_>) -> Self {
        let mut spoke = vec![false; roster.len()];
        let mut last_registered = None;
        let mut last_any = None;
        for piece in &turn.pieces {
            if piece.text.trim().is_empty() {
                continue;
            }
            last_any = Some(piece.profile_id.as_str());
            if let Some(i) = roster.index(&piece.profile_id) {
                spoke[i] = true;
                last_registered = Some(i);
            }
        }
        Self {
            spoke,
            last_registered,
            last_any,
        }
    }

    /// Anything said at all (by anyone, generic speaker included).
    pub(crate) fn speech(&self) -> bool {
        self.last_any.is_some()
    }

    pub(crate) fn spoke(&self, index: usize) -> bool {
        self.spoke[index]
    }

    /// Whom the robot answers when it replies: the last registered speaker who spoke, else
    /// whoever spoke (the generic speaker).
    pub(crate) fn answerer(&self, roster: &Roster<'_>) -> Option<String> {
        self.last_registered
            .map(|i| roster.id(i))
            .or(self.last_any)
            .map(str::to_owned)
    }
}

/// The last registered speaker: of the turn, else of `latest_turns` (the statistics may
/// have been updated with this turn already, or the turn may be silent).
pub(crate) fn last_speaker(
    view: &TurnView<'_>,
    stats: &DialogueStatistics,
    roster: &Roster<'_>,
) -> Option<usize> {
    view.last_registered.or_else(|| {
        stats
            .latest_turns
            .iter()
            .rev()
            .find_map(|id| roster.index(id))
    })
}
