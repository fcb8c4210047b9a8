//! Fitting the simulated groups to the paper's baseline (the N row of Table I) alone.
//!
//! **What is fitted.** Seven parameters of the participant model, the ones the Neutral
//! sessions can tell apart ([`FitParameter`]): the spread of talkativeness in taking the
//! floor (`traits.dominance_sd`) and in the length of what one says
//! (`behaviour.duration_per_dominance`), the tendency of the last speaker to go on talking
//! to the robot (`behaviour.continuation_boost`), the tendency to follow another child
//! within a turn (`behaviour.follow_rate`) and to follow a friend
//! (`behaviour.friend_boost`), and the speaking rate (`traits.rate_mean`, words per second,
//! which the words error tells apart from the speaking-time error), and how often a
//! participant pauses within what they say long enough for the recorder to cut it into two
//! pieces (`behaviour.pause_split`: a self-transition in the client's `latest_turns`, with
//! the same words and one more recorder overhead per extra piece, which the communities tell
//! apart from the errors). The
//! response to being addressed (`addressed_*`, `bystander_*`) cannot be fitted from N: the
//! robot names nobody under N. It keeps its prior values, and everything the other
//! policies do differently is a prediction.
//!
//! **Against what.** The paper's N row: speaking-time error 40 ± 26 s, words error
//! 66 ± 42, communities 3.0 ± 0.5 (15 sessions). The loss is the sum of the squared
//! z-scores of the three means: each simulated mean against the paper's in units of the
//! paper's standard error (sd/√15). The spread of the speaking-time error across sessions
//! is reported as a fourth z-score (against 26 s, in units of its standard error
//! sd/√(2·14)) but not fitted: fitting it as well traded the communities away (a first fit
//! with it reached N communities of only 2.6-2.7 on unseen groups). The figures are in
//! `docs/research-fidelity.md`.
//!
//! **How.** Seeded and deterministic: a Latin hypercube of candidates over the box
//! [`FitParameter::bounds`] (ChaCha8 from the fit seed), then rounds of a compass search
//! around the best (each coordinate ± a step, the step halved every round). Every
//! candidate runs the *same* fitting groups (common random numbers), whose seeds are
//! disjoint from the evaluation sessions'. Running a candidate is the caller's job (it
//! needs the server): this module proposes candidates and scores them.
//!
//! **What it does not settle.** The search is local. A wider one (more hypercube points,
//! the recorder's unidentified share as an eighth parameter) fits the N row's three means
//! better, starts fewer N sessions with every speaker apart (not in the loss), and predicts
//! B* communities about 0.25 and C* about 0.4 higher: the N row alone does not fully determine the
//! predictions (`docs/research-fidelity.md`, "Stop 23").

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimulationParams;

/// A fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitParameter {
    DominanceSd,
    DurationPerDominance,
    ContinuationBoost,
    FollowRate,
    FriendBoost,
    RateMean,
    PauseSplit,
}

impl FitParameter {
    pub const ALL: [Self; 7] = [
        Self::DominanceSd,
        Self::DurationPerDominance,
        Self::ContinuationBoost,
        Self::FollowRate,
        Self::FriendBoost,
        Self::RateMean,
        Self::PauseSplit,
    ];

    /// Where the parameter lives in [`SimulationParams`].
    pub fn path(self) -> &'static str {
        match self {
            Self::DominanceSd => "traits.dominance_sd",
            Self::DurationPerDominance => "behaviour.duration_per_dominance",
            Self::RateMean => "traits.rate_mean",
            Self::ContinuationBoost => "behaviour.continuation_boost",
            Self::FollowRate => "behaviour.follow_rate",
            Self::FriendBoost => "behaviour.friend_boost",
            Self::PauseSplit => "behaviour.pause_split",
        }
    }

    /// The search box: plausible values for 11-13-year-olds (see the crate documentation).
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Self::DominanceSd => (0.05, 0.35),
            // Mean piece length 1.5 + this × dominance seconds.
            Self::DurationPerDominance => (0.5, 6.0),
            Self::ContinuationBoost => (0.0, 8.0),
            Self::FollowRate => (0.0, 0.2),
            Self::FriendBoost => (0.0, 6.0),
            // Children of 11-13 articulate about 1.8-2.8 words/s.
            Self::RateMean => (1.8, 2.8),
            // Share of utterances with a pause the recorder cuts at.
            Self::PauseSplit => (0.0, 0.8),
        }
    }

    pub fn get(self, params: &SimulationParams) -> f64 {
        match self {
            Self::DominanceSd => params.traits.dominance_sd,
            Self::DurationPerDominance => params.behaviour.duration_per_dominance,
            Self::RateMean => params.traits.rate_mean,
            Self::ContinuationBoost => params.behaviour.continuation_boost,
            Self::FollowRate => params.behaviour.follow_rate,
            Self::FriendBoost => params.behaviour.friend_boost,
            Self::PauseSplit => params.behaviour.pause_split,
        }
    }

    pub fn set(self, params: &mut SimulationParams, value: f64) {
        match self {
            Self::DominanceSd => params.traits.dominance_sd = value,
            Self::DurationPerDominance => params.behaviour.duration_per_dominance = value,
            Self::RateMean => params.traits.rate_mean = value,
            Self::ContinuationBoost => params.behaviour.continuation_boost = value,
            Self::FollowRate => params.behaviour.follow_rate = value,
            Self::FriendBoost => params.behaviour.friend_boost = value,
            Self::PauseSplit => params.behaviour.pause_split = value,
        }
    }
}

/// A point of the search: one value per [`FitParameter::ALL`], in order.
pub type Point = [f64; FitParameter::ALL.len()];

/// `base` with the fitted parameters set to `point`.
pub fn apply(base: &SimulationParams, point: &Point) -> SimulationParams {
    let mut params = base.clone();
    for (p, &v) in FitParameter::ALL.iter().zip(point) {
        p.set(&mut params, v);
    }
    params
}

/// The fitted parameters' values in `params`.
pub fn point_of(params: &SimulationParams) -> Point {
    FitParameter::ALL.map(|p| p.get(params))
}

/// What the fit compares: the N row, simulated or the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeutralRow {
    pub sessions: usize,
    pub speaking_time_error_mean: f64,
    pub speaking_time_error_sd: f64,
    pub word_count_error_mean: f64,
    pub word_count_error_sd: f64,
    pub communities_mean: f64,
    pub communities_sd: f64,
}

impl NeutralRow {
    /// The paper's Table I, column N.
    pub const PAPER: Self = Self {
        sessions: 15,
        speaking_time_error_mean: 40.0,
        speaking_time_error_sd: 26.0,
        word_count_error_mean: 66.0,
        word_count_error_sd: 42.0,
        communities_mean: 3.0,
        communities_sd: 0.5,
    };
}

/// The z-scores of `simulated` against `target`, by term: speaking-time mean, words mean,
/// communities mean, speaking-time sd.
pub fn z_scores(simulated: &NeutralRow, target: &NeutralRow) -> [f64; 4] {
    let n = target.sessions.max(2) as f64;
    let se = |sd: f64| sd / n.sqrt();
    [
        (simulated.speaking_time_error_mean - target.speaking_time_error_mean)
            / se(target.speaking_time_error_sd),
        (simulated.word_count_error_mean - target.word_count_error_mean)
            / se(target.word_count_error_sd),
        (simulated.communities_mean - target.communities_mean) / se(target.communities_sd),
        (simulated.speaking_time_error_sd - target.speaking_time_error_sd)
            / (target.speaking_time_error_sd / (2.0 * (n - 1.0)).sqrt()),
    ]
}

/// The loss: the sum of the squared z-scores of the three means (the fourth, the
/// speaking-time sd, is reported only).
pub fn loss(simulated: &NeutralRow, target: &NeutralRow) -> f64 {
    z_scores(simulated, target)[..3].iter().map(|z| z * z).sum()
}

/// `count` points of a Latin hypercube over the box, seeded: in each dimension the range
/// is cut into `count` strata, each used once, at a random place within it.
pub fn latin_hypercube(seed: u64, count: usize) -> Vec<Point> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = vec![[0.0; FitParameter::ALL.len()]; count];
    for (d, p) in FitParameter::ALL.iter().enumerate() {
        let (lo, hi) = p.bounds();
        let mut strata: Vec<usize> = (0..count).collect();
        // Fisher-Yates, drawn from the same generator.
        for i in (1..count).rev() {
            let j = rng.random_range(0..=i);
            strata.swap(i, j);
        }
        for (point, &s) in points.iter_mut().zip(&strata) {
            let u: f64 = rng.random();
            point[d] = lo + (hi - lo) * (s as f64 + u) / count as f64;
        }
    }
    points
}

/// The compass-search neighbours of `center`: each coordinate moved by ± `step` × its
/// range, clamped to the box, duplicates of `center` left out.
pub fn compass(center: &Point, step: f64) -> Vec<Point> {
    let mut out = Vec::new();
    for (d, p) in FitParameter::ALL.iter().enumerate() {
        let (lo, hi) = p.bounds();
        for sign in [-1.0, 1.0] {
            let mut q = *center;
            q[d] = (center[d] + sign * step * (hi - lo)).clamp(lo, hi);
            if q[d] != center[d] {
                out.push(q);
            }
        }
    }
    out
}

/// One evaluated candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// `latin_hypercube` or `compass round k`.
    pub stage: String,
    pub point: Point,
    pub row: NeutralRow,
    pub z: [f64; 4],
    pub loss: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hypercube_is_seeded_stratified_and_in_the_box() {
        let a = latin_hypercube(3, 8);
        assert_eq!(a, latin_hypercube(3, 8));
        assert_ne!(a, latin_hypercube(4, 8));
        for (d, p) in FitParameter::ALL.iter().enumerate() {
            let (lo, hi) = p.bounds();
            let mut strata: Vec<usize> = a
                .iter()
                .map(|q| {
                    assert!((lo..=hi).contains(&q[d]));
                    ((q[d] - lo) / (hi - lo) * 8.0).floor() as usize
                })
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..8).collect::<Vec<_>>(), "{p:?}");
        }
    }

    #[test]
    fn the_paper_row_has_zero_loss_and_errors_count_in_standard_errors() {
        let paper = NeutralRow::PAPER;
        assert_eq!(loss(&paper, &paper), 0.0);
        let off = NeutralRow {
            communities_mean: 3.0 + 0.5 / 15f64.sqrt(),
            ..paper
        };
        assert!((loss(&off, &paper) - 1.0).abs() < 1e-12);
        let spread = NeutralRow {
            speaking_time_error_sd: 10.0,
            ..paper
        };
        assert_eq!(loss(&spread, &paper), 0.0, "the sd is reported, not fitted");
        assert!(z_scores(&spread, &paper)[3] < -3.0);
    }

    #[test]
    fn compass_moves_one_coordinate_within_the_box() {
        let lo = FitParameter::ALL.map(|p| p.bounds().0);
        let n = compass(&lo, 0.25);
        assert_eq!(
            n.len(),
            FitParameter::ALL.len(),
            "only upward moves from the lower corner"
        );
        for q in &n {
            assert_eq!(q.iter().zip(&lo).filter(|(a, b)| a != b).count(), 1);
        }
        let params = apply(&SimulationParams::default(), &n[0]);
        assert_eq!(point_of(&params), n[0]);
    }
}
