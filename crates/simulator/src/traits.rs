//! Who the simulated participants are: their traits, and the distribution groups are drawn
//! from (the same for every policy).

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::SimulatorError;
use crate::bank::FAMILIES;
use crate::random::{clamped_normal, weighted_index};

/// One participant's stable dispositions. Every value is in `[0, 1]` unless said otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Traits {
    /// How readily they take the floor when nobody is named, and how long they speak
    /// (0: very reserved, 1: very talkative).
    pub dominance: f64,
    /// How readily they answer when the robot names them.
    pub addressed_responsiveness: f64,
    /// How readily they speak anyway when the robot names someone else (interrupting,
    /// answering for a classmate).
    pub bystander_responsiveness: f64,
    /// Shyness at the start of the session; it fades with time and with each thing they say.
    pub initial_shyness: f64,
    /// Their sub-group of friends (participants with the same number are friends); a
    /// participant without friends in the group has a number of their own.
    pub subgroup: usize,
    /// How strongly they follow their friends: speak right after them, on their subject.
    pub affinity: f64,
    /// Articulation rate in words per second.
    pub speaking_rate: f64,
    /// Their favourite subjects, indices into [`crate::bank::FAMILIES`].
    pub interests: Vec<usize>,
}

/// The distribution groups are drawn from. Defaults: see the crate documentation for why
/// they are plausible for 11-13-year-olds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TraitDistribution {
    /// Dominance ~ Normal(mean, sd), clamped to [0.02, 0.98].
    pub dominance_mean: f64,
    pub dominance_sd: f64,
    /// Addressed responsiveness ~ Uniform(min, max).
    pub addressed_min: f64,
    pub addressed_max: f64,
    /// Bystander responsiveness ~ Uniform(min, max).
    pub bystander_min: f64,
    pub bystander_max: f64,
    /// Initial shyness ~ Normal(base − slope·dominance, sd), clamped to [0, 0.9]: reserved
    /// children tend to start shyer.
    pub shyness_base: f64,
    pub shyness_dominance_slope: f64,
    pub shyness_sd: f64,
    /// Sizes of friend sub-groups and their weights (the group is split by drawing sizes
    /// until everyone has one; size 1 means no friend in the group).
    pub subgroup_sizes: Vec<(usize, f64)>,
    /// Affinity ~ Uniform(min, max) for someone with friends; 0 for someone alone.
    pub affinity_min: f64,
    pub affinity_max: f64,
    /// Speaking rate ~ Normal(mean, sd) words/s, clamped to [1.5, 3.2].
    pub rate_mean: f64,
    pub rate_sd: f64,
    /// Favourite subjects per participant; friends share one of them.
    pub interests: usize,
}

impl Default for TraitDistribution {
    fn default() -> Self {
        Self {
            dominance_mean: 0.5,
            dominance_sd: 0.22,
            addressed_min: 0.7,
            addressed_max: 1.0,
            bystander_min: 0.05,
            bystander_max: 0.4,
            shyness_base: 0.6,
            shyness_dominance_slope: 0.6,
            shyness_sd: 0.15,
            subgroup_sizes: vec![(1, 0.3), (2, 0.55), (3, 0.15)],
            affinity_min: 0.4,
            affinity_max: 1.0,
            rate_mean: 2.2,
            rate_sd: 0.25,
            interests: 3,
        }
    }
}

impl TraitDistribution {
    /// Checks that every parameter makes sense.
    pub fn validate(&self) -> Result<(), SimulatorError> {
        let bad = |what: &str| Err(SimulatorError::InvalidConfig(what.to_owned()));
        let finite = [
            self.dominance_mean,
            self.dominance_sd,
            self.addressed_min,
            self.addressed_max,
            self.bystander_min,
            self.bystander_max,
            self.shyness_base,
            self.shyness_dominance_slope,
            self.shyness_sd,
            self.affinity_min,
            self.affinity_max,
            self.rate_mean,
            self.rate_sd,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return bad("trait distribution: every parameter must be a finite number");
        }
        let unit =
            |lo: f64, hi: f64| (0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi) && lo <= hi;
        if !unit(self.addressed_min, self.addressed_max)
            || !unit(self.bystander_min, self.bystander_max)
            || !unit(self.affinity_min, self.affinity_max)
        {
            return bad("trait distribution: ranges must satisfy 0 <= min <= max <= 1");
        }
        if self.dominance_sd < 0.0 || self.shyness_sd < 0.0 || self.rate_sd < 0.0 {
            return bad("trait distribution: standard deviations must be >= 0");
        }
        if self.rate_mean <= 0.0 {
            return bad("trait distribution: the speaking rate must be positive");
        }
        if self.subgroup_sizes.is_empty()
            || self
                .subgroup_sizes
                .iter()
                .any(|&(size, w)| size == 0 || !(w.is_finite() && w >= 0.0))
            || self.subgroup_sizes.iter().all(|&(_, w)| w == 0.0)
        {
            return bad(
                "trait distribution: subgroup sizes must be >= 1 with non-negative weights, not all 0",
            );
        }
        if self.interests == 0 || self.interests > FAMILIES.len() {
            return bad(
                "trait distribution: interests must be between 1 and the number of families",
            );
        }
        Ok(())
    }

    /// Draws a group of `n` participants.
    pub fn draw_group(&self, n: usize, rng: &mut impl Rng) -> Vec<Traits> {
        // Friend sub-groups: sizes drawn until everyone has one, over a shuffled order.
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let weights: Vec<f64> = self.subgroup_sizes.iter().map(|&(_, w)| w).collect();
        let mut subgroup = vec![0usize; n];
        let mut next = 0;
        let mut group_id = 0;
        while next < n {
            let size = weighted_index(rng, &weights).map_or(1, |i| self.subgroup_sizes[i].0);
            let end = (next + size).min(n);
            for &member in &order[next..end] {
                subgroup[member] = group_id;
            }
            next = end;
            group_id += 1;
        }
        let sizes: Vec<usize> = (0..group_id)
            .map(|g| subgroup.iter().filter(|&&s| s == g).count())
            .collect();
        // A shared favourite subject per sub-group: friends like the same things.
        let shared: Vec<usize> = (0..group_id)
            .map(|_| rng.random_range(0..FAMILIES.len()))
            .collect();

        (0..n)
            .map(|i| {
                let dominance =
                    clamped_normal(rng, self.dominance_mean, self.dominance_sd, 0.02, 0.98);
                let shy_mean = self.shyness_base - self.shyness_dominance_slope * dominance;
                let has_friends = sizes[subgroup[i]] > 1;
                let mut interests = vec![shared[subgroup[i]]];
                while interests.len() < self.interests {
                    let f = rng.random_range(0..FAMILIES.len());
                    if !interests.contains(&f) {
                        interests.push(f);
                    }
                }
                Traits {
                    dominance,
                    addressed_responsiveness: rng
                        .random_range(self.addressed_min..=self.addressed_max),
                    bystander_responsiveness: rng
                        .random_range(self.bystander_min..=self.bystander_max),
                    initial_shyness: clamped_normal(rng, shy_mean, self.shyness_sd, 0.0, 0.9),
                    subgroup: subgroup[i],
                    affinity: if has_friends {
                        rng.random_range(self.affinity_min..=self.affinity_max)
                    } else {
                        0.0
                    },
                    speaking_rate: clamped_normal(rng, self.rate_mean, self.rate_sd, 1.5, 3.2),
                    interests,
                }
            })
            .collect()
    }
}

/// Names of the simulated children (Italian first names, as at the Genoa school) with the
/// registration's gender code.
pub const NAMES: &[(&str, &str)] = &[
    ("Giulia", "f"),
    ("Matteo", "m"),
    ("Sofia", "f"),
    ("Lorenzo", "m"),
    ("Aurora", "f"),
    ("Leonardo", "m"),
    ("Ginevra", "f"),
    ("Francesco", "m"),
    ("Alice", "f"),
    ("Tommaso", "m"),
    ("Beatrice", "f"),
    ("Riccardo", "m"),
    ("Emma", "f"),
    ("Edoardo", "m"),
    ("Chiara", "f"),
    ("Gabriele", "m"),
    ("Martina", "f"),
    ("Andrea", "m"),
    ("Noemi", "f"),
    ("Pietro", "m"),
];

/// `n` distinct names for a group.
pub(crate) fn draw_names(n: usize, rng: &mut impl Rng) -> Vec<(&'static str, &'static str)> {
    let mut names = NAMES.to_vec();
    names.shuffle(rng);
    names.truncate(n);
    names
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn groups_are_reproducible_and_traits_in_range() {
        let dist = TraitDistribution::default();
        dist.validate().unwrap();
        let a = dist.draw_group(4, &mut ChaCha8Rng::seed_from_u64(9));
        let b = dist.draw_group(4, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(a, b);
        let c = dist.draw_group(4, &mut ChaCha8Rng::seed_from_u64(10));
        assert_ne!(a, c);
        for t in &a {
            for v in [
                t.dominance,
                t.addressed_responsiveness,
                t.bystander_responsiveness,
                t.initial_shyness,
                t.affinity,
            ] {
                assert!((0.0..=1.0).contains(&v), "{t:?}");
            }
            assert!((1.5..=3.2).contains(&t.speaking_rate));
            assert_eq!(t.interests.len(), dist.interests);
        }
    }

    #[test]
    fn friends_share_an_interest_and_loners_have_no_affinity() {
        let dist = TraitDistribution::default();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut pairs = 0;
        for _ in 0..200 {
            let g = dist.draw_group(4, &mut rng);
            for i in 0..4 {
                let friends = (0..4)
                    .filter(|&j| j != i && g[j].subgroup == g[i].subgroup)
                    .count();
                if friends == 0 {
                    assert_eq!(g[i].affinity, 0.0);
                } else {
                    assert!(g[i].affinity >= dist.affinity_min);
                }
                for j in 0..4 {
                    if j != i && g[j].subgroup == g[i].subgroup {
                        pairs += 1;
                        assert_eq!(g[i].interests[0], g[j].interests[0]);
                    }
                }
            }
        }
        assert!(pairs > 0);
    }

    #[test]
    fn bad_distributions_are_rejected() {
        let bad = [
            TraitDistribution {
                addressed_min: 0.9,
                addressed_max: 0.5,
                ..Default::default()
            },
            TraitDistribution {
                rate_mean: 0.0,
                ..Default::default()
            },
            TraitDistribution {
                subgroup_sizes: vec![],
                ..Default::default()
            },
            TraitDistribution {
                subgroup_sizes: vec![(0, 1.0)],
                ..Default::default()
            },
            TraitDistribution {
                dominance_sd: f64::NAN,
                ..Default::default()
            },
            TraitDistribution {
                interests: 0,
                ..Default::default()
            },
        ];
        for d in bad {
            assert!(d.validate().is_err(), "{d:?}");
        }
    }
}
