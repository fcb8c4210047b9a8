//! How a group reacts to the robot, turn by turn: who speaks, for how long, saying what,
//! and how much conversation time passes. Pure logic over a seeded generator.
//!
//! The group only perceives what the robot *does* ([`RobotAct`]: whom it named, whether it
//! asked a question, on which subject, how long it spoke); it never sees the policy.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::SimulatorError;
use crate::bank::{self, CHIME_IN, FAMILIES, NO, REQUESTS, UNSURE, YES};
use crate::random::{exponential, lognormal_with_mean, pick, standard_normal, weighted_index};
use crate::traits::Traits;

/// The behaviour parameters shared by every participant (the traits make them differ).
/// Rates are per second of silence; see the crate documentation for the reasoning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Behaviour {
    /// Rate at which a participant of dominance 0.5 takes an open floor (nobody named).
    pub open_floor_rate: f64,
    /// Dominance multiplies rates by `exp(gain · (dominance − 0.5))`.
    pub dominance_gain: f64,
    /// Rate at which a named participant answers, times their addressed responsiveness.
    pub addressed_rate: f64,
    /// Rate at which someone who just spoke is followed within the same turn by another
    /// participant of dominance 0.5 (chiming in, adding something).
    pub follow_rate: f64,
    /// Rates towards a friend of the last speaker are multiplied by `1 + boost · affinity`.
    pub friend_boost: f64,
    /// The participant who spoke last before the robot's answer keeps the exchange going
    /// with the robot: their open-floor rate is multiplied by `1 + continuation_boost`
    /// (children talking *to the robot* rather than to each other; a reaction to the
    /// conversation, not to the policy). Only when the robot names nobody: once it names
    /// someone else, the last speaker is one bystander among the others.
    #[serde(default)]
    pub continuation_boost: f64,
    /// Probability that what one participant says is recorded as two pieces: they pause
    /// longer than the recorder's segment-closing silence (0.5 s) and go on, so the client
    /// sends two consecutive pieces of the same speaker (a self-transition in its
    /// `latest_turns`). The words are the same; each extra piece adds one recorder overhead
    /// (0.8 s) to the speaker's speaking time, as a real second segment would.
    #[serde(default)]
    pub pause_split: f64,
    /// The longest silence before somebody answers the robot (s); then the most willing
    /// participant speaks anyway.
    pub max_first_latency: f64,
    /// The recorder ends a turn after this much silence (s).
    pub turn_end_silence: f64,
    /// The most pieces one turn holds.
    pub max_pieces: usize,
    /// Mean duration of a piece by dominance d: `base + per_dominance · d` seconds.
    pub duration_base: f64,
    pub duration_per_dominance: f64,
    /// Log-normal spread of piece durations.
    pub duration_sigma: f64,
    /// Chiming in after someone is shorter than answering the robot: this factor.
    pub follow_up_factor: f64,
    /// Shyness shortens pieces by `1 − loss · shyness`.
    pub shyness_duration_loss: f64,
    /// Shyness fades as `exp(−t / time_constant)` with conversation time t...
    pub shyness_time_constant: f64,
    /// ...and by this factor with every piece the participant says.
    pub shyness_per_piece: f64,
    /// Seconds of a recorded segment that are not speech (the recorder's pre-roll and
    /// trailing silence).
    pub recorder_overhead: f64,
    /// Speech recognition, speaker identification and the server's answer (s per turn).
    pub system_latency: f64,
    /// The robot's speaking rate, words per second.
    pub robot_rate: f64,
    /// Time one plan action of the robot takes (s).
    pub action_seconds: f64,
    /// Probability that an answer stays on the robot's subject.
    pub on_topic: f64,
    /// Probability that an answer to a question starts with yes or no.
    pub yes_no_start: f64,
    /// Probability of a positive answer about a favourite subject, and about another.
    pub like_interest: f64,
    pub like_other: f64,
    /// Probability that a first piece is a request to the robot (time, weather, a hug).
    pub request_probability: f64,
    /// Probability (times current shyness) that a participant only hesitates.
    pub unsure_probability: f64,
}

impl Default for Behaviour {
    fn default() -> Self {
        Self {
            open_floor_rate: 0.5,
            dominance_gain: 3.5,
            addressed_rate: 1.5,
            follow_rate: 0.06,
            friend_boost: 2.5,
            continuation_boost: 0.0,
            pause_split: 0.0,
            max_first_latency: 8.0,
            turn_end_silence: 2.0,
            max_pieces: 5,
            duration_base: 1.5,
            duration_per_dominance: 4.5,
            duration_sigma: 0.45,
            follow_up_factor: 0.6,
            shyness_duration_loss: 0.5,
            shyness_time_constant: 300.0,
            shyness_per_piece: 0.85,
            recorder_overhead: 0.8,
            system_latency: 2.0,
            robot_rate: 2.5,
            action_seconds: 4.0,
            on_topic: 0.75,
            yes_no_start: 0.7,
            like_interest: 0.9,
            like_other: 0.55,
            request_probability: 0.02,
            unsure_probability: 0.25,
        }
    }
}

impl Behaviour {
    /// Checks that every parameter makes sense.
    pub fn validate(&self) -> Result<(), SimulatorError> {
        let non_negative = [
            self.open_floor_rate,
            self.dominance_gain,
            self.addressed_rate,
            self.follow_rate,
            self.friend_boost,
            self.continuation_boost,
            self.max_first_latency,
            self.turn_end_silence,
            self.duration_base,
            self.duration_per_dominance,
            self.duration_sigma,
            self.follow_up_factor,
            self.shyness_duration_loss,
            self.recorder_overhead,
            self.system_latency,
            self.action_seconds,
        ];
        if non_negative.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(SimulatorError::InvalidConfig(
                "behaviour: rates, times and factors must be finite and >= 0".into(),
            ));
        }
        let probabilities = [
            self.pause_split,
            self.shyness_per_piece,
            self.on_topic,
            self.yes_no_start,
            self.like_interest,
            self.like_other,
            self.request_probability,
            self.unsure_probability,
        ];
        if probabilities.iter().any(|p| !(0.0..=1.0).contains(p)) {
            return Err(SimulatorError::InvalidConfig(
                "behaviour: probabilities must be in [0, 1]".into(),
            ));
        }
        if !(self.shyness_time_constant.is_finite()
            && self.shyness_time_constant > 0.0
            && self.robot_rate.is_finite()
            && self.robot_rate > 0.0)
        {
            return Err(SimulatorError::InvalidConfig(
                "behaviour: the shyness time constant and the robot's rate must be positive".into(),
            ));
        }
        if self.max_pieces == 0 {
            return Err(SimulatorError::InvalidConfig(
                "behaviour: max_pieces must be >= 1".into(),
            ));
        }
        Ok(())
    }
}

/// What the robot did, as the children perceive it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotAct {
    /// The participant the robot named, if it named one.
    pub addressed: Option<usize>,
    /// Whether it ended with a question.
    pub question: bool,
    /// The subject (an ontology topic id), if any.
    pub topic: Option<String>,
    /// Words it said.
    pub words: usize,
    /// Plan actions it performed (a song, a gesture).
    pub actions: usize,
}

/// One piece of a turn: what one participant said without interruption.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Utterance {
    /// Index of the participant.
    pub speaker: usize,
    /// What they said, as the recorder transcribes it.
    pub text: String,
    /// The recorded segment's duration, in seconds.
    pub seconds: f64,
}

/// A group of participants and the conversation clock.
#[derive(Debug, Clone)]
pub struct Group {
    traits: Vec<Traits>,
    behaviour: Behaviour,
    /// Pieces each participant has said so far (speaking warms them up).
    pieces_said: Vec<u32>,
    /// The last participant who spoke, if anyone has.
    last_speaker: Option<usize>,
    /// Conversation time so far, in seconds.
    clock: f64,
}

impl Group {
    pub fn new(traits: Vec<Traits>, behaviour: Behaviour) -> Result<Self, SimulatorError> {
        behaviour.validate()?;
        if traits.is_empty() {
            return Err(SimulatorError::InvalidConfig(
                "a group needs at least one participant".into(),
            ));
        }
        if let Some(t) = traits
            .iter()
            .find(|t| t.interests.iter().any(|&f| f >= FAMILIES.len()))
        {
            return Err(SimulatorError::InvalidConfig(format!(
                "unknown interest in {t:?}"
            )));
        }
        Ok(Self {
            pieces_said: vec![0; traits.len()],
            traits,
            behaviour,
            last_speaker: None,
            clock: 0.0,
        })
    }

    pub fn traits(&self) -> &[Traits] {
        &self.traits
    }

    pub fn behaviour(&self) -> &Behaviour {
        &self.behaviour
    }

    /// Conversation time so far (s).
    pub fn clock(&self) -> f64 {
        self.clock
    }

    /// Whether `a` and `b` are friends (distinct participants of one sub-group).
    pub fn friends(&self, a: usize, b: usize) -> bool {
        a != b && self.traits[a].subgroup == self.traits[b].subgroup
    }

    /// A participant's shyness now.
    pub fn shyness(&self, i: usize) -> f64 {
        let b = &self.behaviour;
        self.traits[i].initial_shyness
            * (-self.clock / b.shyness_time_constant).exp()
            * b.shyness_per_piece.powi(self.pieces_said[i] as i32)
    }

    fn dominance_factor(&self, i: usize) -> f64 {
        (self.behaviour.dominance_gain * (self.traits[i].dominance - 0.5)).exp()
    }

    fn friend_factor(&self, i: usize, of: Option<usize>) -> f64 {
        match of {
            Some(s) if self.friends(i, s) => {
                1.0 + self.behaviour.friend_boost * self.traits[i].affinity
            }
            _ => 1.0,
        }
    }

    fn continuation_factor(&self, i: usize) -> f64 {
        if self.last_speaker == Some(i) {
            1.0 + self.behaviour.continuation_boost
        } else {
            1.0
        }
    }

    /// The robot speaks (and acts): the clock advances by its speaking time.
    pub fn robot_speaks(&mut self, act: &RobotAct) {
        let b = &self.behaviour;
        self.clock += act.words as f64 / b.robot_rate + act.actions as f64 * b.action_seconds;
    }

    /// Rate at which participant `i` starts speaking first after the robot.
    pub fn first_rate(&self, i: usize, act: &RobotAct) -> f64 {
        let b = &self.behaviour;
        let t = &self.traits[i];
        let warm = 1.0 - self.shyness(i);
        match act.addressed {
            // Named: they answer, if more slowly when still shy.
            Some(a) if a == i => {
                b.addressed_rate * t.addressed_responsiveness * (1.0 - 0.5 * self.shyness(i))
            }
            // Someone else named: only the less restrained speak anyway. No continuation:
            // the robot has turned to another child, so whoever spoke last is a bystander
            // like the others (the boost describes an open floor, the only case the N row,
            // which fits it, ever shows).
            Some(_) => {
                b.open_floor_rate
                    * self.dominance_factor(i)
                    * t.bystander_responsiveness
                    * warm
                    * self.friend_factor(i, self.last_speaker)
            }
            None => {
                b.open_floor_rate
                    * self.dominance_factor(i)
                    * warm
                    * self.friend_factor(i, self.last_speaker)
                    * self.continuation_factor(i)
            }
        }
    }

    /// Rate at which participant `i` follows `speaker` within the same turn; `answered`
    /// tells whether `i` has already spoken in this turn.
    pub fn follow_rate(&self, i: usize, speaker: usize, act: &RobotAct, answered: bool) -> f64 {
        if i == speaker {
            return 0.0;
        }
        let b = &self.behaviour;
        let t = &self.traits[i];
        let named = act.addressed == Some(i);
        if named && !answered {
            // Someone answered in their place: the named child still answers.
            return b.addressed_rate * t.addressed_responsiveness * (1.0 - 0.5 * self.shyness(i));
        }
        let restraint = match act.addressed {
            Some(a) if a != i => t.bystander_responsiveness,
            _ => 1.0,
        };
        b.follow_rate
            * self.dominance_factor(i)
            * (1.0 - self.shyness(i))
            * restraint
            * self.friend_factor(i, Some(speaker))
    }

    /// The group's answer to the robot: one turn of one or more pieces. The clock
    /// advances by the silences, the pieces, the recorder's closing silence and the
    /// system's latency.
    pub fn respond(&mut self, act: &RobotAct, rng: &mut impl Rng) -> Vec<Utterance> {
        let n = self.traits.len();
        let rates: Vec<f64> = (0..n).map(|i| self.first_rate(i, act)).collect();
        let total: f64 = rates.iter().sum();
        let latency = exponential(rng, total).min(self.behaviour.max_first_latency);
        self.clock += latency;
        // Somebody always ends the silence (the recorder waits for speech); with all rates
        // 0 the most dominant does.
        let first = weighted_index(rng, &rates).unwrap_or_else(|| {
            (0..n)
                .max_by(|&a, &b| {
                    self.traits[a]
                        .dominance
                        .total_cmp(&self.traits[b].dominance)
                })
                .unwrap_or(0)
        });

        let mut pieces: Vec<Utterance> = Vec::new();
        let mut families: Vec<Option<usize>> = Vec::new();
        let mut spoke = vec![false; n];
        let mut speaker = first;
        loop {
            let answering =
                !spoke[speaker] && (pieces.is_empty() || act.addressed == Some(speaker));
            let previous_family = families.last().copied().flatten();
            let (text, family) = self.compose(
                speaker,
                act,
                answering,
                pieces.is_empty(),
                previous_family,
                rng,
            );
            for (k, text) in self.split_at_pause(text, rng).into_iter().enumerate() {
                if k > 0 {
                    // The pause: longer than the recorder's segment end, shorter than its
                    // turn end.
                    self.clock += self.behaviour.turn_end_silence / 2.0;
                }
                let seconds = self.duration(speaker, &text, rng);
                self.clock += seconds;
                pieces.push(Utterance {
                    speaker,
                    text,
                    seconds,
                });
                families.push(family);
            }
            spoke[speaker] = true;
            self.pieces_said[speaker] += 1;
            self.last_speaker = Some(speaker);
            if pieces.len() >= self.behaviour.max_pieces {
                break;
            }
            let rates: Vec<f64> = (0..n)
                .map(|j| self.follow_rate(j, speaker, act, spoke[j]))
                .collect();
            let wait = exponential(rng, rates.iter().sum());
            if wait >= self.behaviour.turn_end_silence {
                break;
            }
            match weighted_index(rng, &rates) {
                Some(next) => {
                    self.clock += wait;
                    speaker = next;
                }
                None => break,
            }
        }
        self.clock += self.behaviour.turn_end_silence + self.behaviour.system_latency;
        pieces
    }

    /// What one participant says, as the recorder segments it: one piece, or with
    /// probability `pause_split` (and at least two words) two, cut at a random word.
    fn split_at_pause(&self, text: String, rng: &mut impl Rng) -> Vec<String> {
        let p = self.behaviour.pause_split;
        // No draw at 0, so that sessions without pauses stay what they were.
        if p <= 0.0 || !rng.random_bool(p) {
            return vec![text];
        }
        let words: Vec<&str> = text.split_whitespace().collect();
        if words.len() < 2 {
            return vec![text];
        }
        let cut = rng.random_range(1..words.len());
        vec![words[..cut].join(" "), words[cut..].join(" ")]
    }

    /// How long a piece takes: the words at the speaker's rate, plus the recorder's
    /// overhead, with a little variation.
    fn duration(&self, speaker: usize, text: &str, rng: &mut impl Rng) -> f64 {
        let words = text.split_whitespace().count() as f64;
        let jitter = (0.08 * standard_normal(rng)).exp();
        (self.behaviour.recorder_overhead + words / self.traits[speaker].speaking_rate * jitter)
            .min(30.0)
    }

    /// What a participant says, and the subject family it is about.
    fn compose(
        &self,
        speaker: usize,
        act: &RobotAct,
        answering: bool,
        first_piece: bool,
        previous_family: Option<usize>,
        rng: &mut impl Rng,
    ) -> (String, Option<usize>) {
        let b = &self.behaviour;
        let t = &self.traits[speaker];
        let shyness = self.shyness(speaker);
        // How long they mean to speak: log-normal around a dominance-dependent mean.
        let mut mean = (b.duration_base + b.duration_per_dominance * t.dominance)
            * (1.0 - b.shyness_duration_loss * shyness);
        if !answering {
            mean *= b.follow_up_factor;
        }
        let seconds = lognormal_with_mean(rng, mean, b.duration_sigma).min(30.0);
        let target = (((seconds - b.recorder_overhead).max(0.3)) * t.speaking_rate)
            .round()
            .max(1.0) as usize;

        if rng.random_bool((b.unsure_probability * shyness).clamp(0.0, 1.0)) {
            return (pick(rng, UNSURE).to_string(), None);
        }
        if first_piece && rng.random_bool(b.request_probability) {
            return (pick(rng, REQUESTS).to_string(), None);
        }
        let topic_family = act.topic.as_deref().and_then(bank::family_of);
        let favourite = *pick(rng, &t.interests);
        let mut words: Vec<&'static str> = Vec::new();
        let family = if answering && act.question {
            let likes = match topic_family {
                Some(f) if t.interests.contains(&f) => b.like_interest,
                _ => b.like_other,
            };
            let positive = rng.random_bool(likes);
            if rng.random_bool(b.yes_no_start) {
                let short = if positive {
                    pick(rng, YES)
                } else {
                    pick(rng, NO)
                };
                words.extend(short.split_whitespace());
            }
            match topic_family {
                Some(f) if positive && rng.random_bool(b.on_topic) => f,
                _ => {
                    if !positive && words.len() < target {
                        words.push("i");
                        words.push("prefer");
                        words.extend(FAMILIES[favourite].name.split_whitespace());
                    }
                    favourite
                }
            }
        } else if answering {
            topic_family
                .filter(|_| rng.random_bool(b.on_topic))
                .unwrap_or(favourite)
        } else {
            // Chiming in: often agreeing first, and friends stay on each other's subject.
            if rng.random_bool(0.5) {
                words.extend(pick(rng, CHIME_IN).split_whitespace());
            }
            let stay = if self.last_speaker.is_some_and(|s| self.friends(speaker, s)) {
                0.8
            } else {
                0.5
            };
            previous_family
                .filter(|_| rng.random_bool(stay))
                .unwrap_or(favourite)
        };
        bank::fill(rng, &mut words, family, target);
        (words.join(" "), Some(family))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn person(dominance: f64, shyness: f64, subgroup: usize, affinity: f64) -> Traits {
        Traits {
            dominance,
            addressed_responsiveness: 0.9,
            bystander_responsiveness: 0.2,
            initial_shyness: shyness,
            subgroup,
            affinity,
            speaking_rate: 2.2,
            interests: vec![0, 7, 14],
        }
    }

    fn open() -> RobotAct {
        RobotAct {
            addressed: None,
            question: true,
            topic: Some("Football".into()),
            words: 12,
            actions: 0,
        }
    }

    /// Share of pieces by each participant over `turns` open-floor turns.
    fn shares(group: &mut Group, turns: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut count = vec![0usize; group.traits().len()];
        let mut total = 0;
        for _ in 0..turns {
            let act = open();
            group.robot_speaks(&act);
            for u in group.respond(&act, &mut rng) {
                count[u.speaker] += 1;
                total += 1;
            }
        }
        count.iter().map(|&c| c as f64 / total as f64).collect()
    }

    #[test]
    fn dominant_participants_take_the_open_floor_more_and_speak_longer() {
        let traits = vec![
            person(0.9, 0.0, 0, 0.0),
            person(0.5, 0.0, 1, 0.0),
            person(0.1, 0.0, 2, 0.0),
        ];
        let mut group = Group::new(traits, Behaviour::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut time = [0.0; 3];
        let mut count = [0usize; 3];
        for _ in 0..600 {
            for u in group.respond(&open(), &mut rng) {
                time[u.speaker] += u.seconds;
                count[u.speaker] += 1;
            }
        }
        assert!(
            count[0] > 2 * count[1] && count[1] > 2 * count[2],
            "{count:?}"
        );
        let mean = |i: usize| time[i] / count[i] as f64;
        assert!(
            mean(0) > 1.5 * mean(2),
            "durations {} vs {}",
            mean(0),
            mean(2)
        );
    }

    #[test]
    fn a_shy_participant_speaks_less_early_on_than_later() {
        // Two identical participants but for the initial shyness of the first; many fresh
        // groups, so that the early turns are a large sample.
        let traits = vec![person(0.5, 0.9, 0, 0.0), person(0.5, 0.0, 1, 0.0)];
        let (mut early, mut late) = (0.0, 0.0);
        let groups = 300;
        for seed in 0..groups {
            let mut group = Group::new(traits.clone(), Behaviour::default()).unwrap();
            early += shares(&mut group, 6, seed)[0];
            // Twenty minutes of conversation later the shyness has faded.
            group.clock += 1200.0;
            late += shares(&mut group, 6, seed + 10_000)[0];
            assert!(group.shyness(0) < 0.05, "{}", group.shyness(0));
        }
        let (early, late) = (early / groups as f64, late / groups as f64);
        assert!(
            early < 0.35,
            "shy participant's share of the first turns: {early:.2}"
        );
        assert!(
            late - early > 0.1,
            "shy participant's share early {early:.2}, late {late:.2}"
        );
        // With the shyness gone, the two share the floor evenly.
        assert!((late - 0.5).abs() < 0.06, "late share {late:.2}");
    }

    #[test]
    fn friends_follow_each_other_more_often_than_chance() {
        // 0 and 1 are friends; 2 and 3 are on their own. Everyone equally dominant.
        let traits = vec![
            person(0.6, 0.0, 0, 0.9),
            person(0.6, 0.0, 0, 0.9),
            person(0.6, 0.0, 1, 0.0),
            person(0.6, 0.0, 2, 0.0),
        ];
        let mut group = Group::new(traits, Behaviour::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut sequence = Vec::new();
        for _ in 0..1500 {
            let act = open();
            group.robot_speaks(&act);
            sequence.extend(group.respond(&act, &mut rng).into_iter().map(|u| u.speaker));
        }
        let (mut after_friend, mut after_0_or_1) = (0usize, 0usize);
        for w in sequence.windows(2) {
            if w[0] != w[1] && w[0] < 2 {
                after_0_or_1 += 1;
                if w[1] < 2 {
                    after_friend += 1;
                }
            }
        }
        // By chance the friend would be one of three others: a third of the transitions.
        let share = after_friend as f64 / after_0_or_1 as f64;
        assert!(
            share > 0.5,
            "friend follows in {share:.2} of the transitions"
        );
    }

    /// Four equal participants, no friends, 800 turns: the share of turns that start with the
    /// last speaker of the previous one, the robot naming `named(last speaker)` each time.
    fn share_starting_with_the_last_speaker(
        boost: f64,
        seed: u64,
        named: impl Fn(Option<usize>) -> Option<usize>,
    ) -> f64 {
        let traits = (0..4).map(|i| person(0.5, 0.0, i, 0.0)).collect();
        let behaviour = Behaviour {
            continuation_boost: boost,
            ..Behaviour::default()
        };
        let mut group = Group::new(traits, behaviour).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut again, mut turns) = (0usize, 0usize);
        let mut last = None;
        for _ in 0..800 {
            let act = RobotAct {
                addressed: named(last),
                ..open()
            };
            group.robot_speaks(&act);
            let turn = group.respond(&act, &mut rng);
            if let (Some(l), Some(first)) = (last, turn.first()) {
                turns += 1;
                again += usize::from(first.speaker == l);
            }
            last = turn.last().map(|u| u.speaker);
        }
        again as f64 / turns as f64
    }

    #[test]
    fn the_continuation_boost_makes_the_last_speaker_go_on_talking_to_the_robot() {
        let share = |boost| share_starting_with_the_last_speaker(boost, 8, |_| None);
        let (none, strong) = (share(0.0), share(4.0));
        // Without it, one in four by chance; with 1 + 4 against three others, 5/8.
        assert!((0.15..0.35).contains(&none), "{none:.2}");
        assert!(strong > 0.5, "{strong:.2}");
    }

    #[test]
    fn the_last_speaker_does_not_talk_on_when_the_robot_names_someone_else() {
        // The continuation boost (an open-floor habit) must not change how often the last
        // speaker starts when the robot names another child.
        let share = |boost| {
            share_starting_with_the_last_speaker(boost, 9, |last| {
                Some(last.map_or(0, |l| (l + 1) % 4))
            })
        };
        let (none, strong) = (share(0.0), share(4.0));
        // A bystander's rate (0.5 × 0.2) against the named child's (1.5 × 0.9) and two other
        // bystanders': about one turn in sixteen, with or without the boost.
        assert!(none < 0.12 && strong < 0.12, "{none:.3} {strong:.3}");
        assert!((none - strong).abs() < 0.04, "{none:.3} {strong:.3}");
    }

    #[test]
    fn a_pause_splits_what_one_says_into_two_pieces_of_the_same_speaker() {
        let pieces = |split: f64| {
            let traits = (0..4).map(|i| person(0.5, 0.0, i, 0.0)).collect();
            let behaviour = Behaviour {
                pause_split: split,
                follow_rate: 0.0,
                ..Behaviour::default()
            };
            let mut group = Group::new(traits, behaviour).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(12);
            let (mut turns, mut pieces, mut words) = (0usize, 0usize, 0usize);
            for _ in 0..600 {
                let act = open();
                group.robot_speaks(&act);
                let turn = group.respond(&act, &mut rng);
                assert!(turn.iter().all(|u| u.speaker == turn[0].speaker));
                assert!(turn.iter().all(|u| !u.text.trim().is_empty()));
                turns += 1;
                pieces += turn.len();
                words += turn
                    .iter()
                    .map(|u| u.text.split_whitespace().count())
                    .sum::<usize>();
            }
            (pieces as f64 / turns as f64, words as f64 / turns as f64)
        };
        let (none, half) = (pieces(0.0), pieces(0.5));
        // Without following, one piece a turn; with pauses, ~1.5 (one-word answers stay one).
        assert_eq!(none.0, 1.0);
        assert!((1.35..1.55).contains(&half.0), "{half:?}");
        // The same amount said, within sampling noise.
        assert!((half.1 / none.1 - 1.0).abs() < 0.1, "{none:?} {half:?}");
    }

    #[test]
    fn the_named_participant_usually_answers_first() {
        let traits = vec![
            person(0.9, 0.0, 0, 0.0),
            person(0.1, 0.3, 1, 0.0),
            person(0.5, 0.0, 2, 0.0),
        ];
        let mut group = Group::new(traits, Behaviour::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let act = RobotAct {
            addressed: Some(1),
            ..open()
        };
        let mut first = [0usize; 3];
        let mut spoke = 0;
        for _ in 0..500 {
            let turn = group.respond(&act, &mut rng);
            first[turn[0].speaker] += 1;
            if turn.iter().any(|u| u.speaker == 1) {
                spoke += 1;
            }
        }
        assert!(
            first[1] > 300,
            "the named, reserved participant answered first {} of 500 times: {first:?}",
            first[1]
        );
        assert!(spoke > 450, "{spoke}");
    }

    #[test]
    fn pieces_have_words_at_a_childs_rate_and_the_clock_advances() {
        let traits = vec![person(0.5, 0.0, 0, 0.0), person(0.5, 0.0, 1, 0.0)];
        let mut group = Group::new(traits, Behaviour::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut words, mut seconds) = (0usize, 0.0);
        let before = group.clock();
        for _ in 0..300 {
            for u in group.respond(&open(), &mut rng) {
                assert!(!u.text.trim().is_empty());
                assert!(u.seconds > 0.0 && u.seconds <= 30.0);
                words += u.text.split_whitespace().count();
                seconds += u.seconds;
            }
        }
        assert!(group.clock() > before + seconds);
        let rate = words as f64 / seconds;
        // Words per recorded second: the articulation rate, diluted by the recorder's overhead.
        assert!((1.4..2.3).contains(&rate), "{rate}");
    }

    #[test]
    fn answers_to_questions_often_start_with_yes_or_no() {
        let traits = vec![person(0.5, 0.0, 0, 0.0)];
        let mut group = Group::new(traits, Behaviour::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let starts = (0..400)
            .filter(|_| {
                let text = &group.respond(&open(), &mut rng)[0].text;
                ["yes", "yeah", "no", "not", "of"]
                    .iter()
                    .any(|w| text.split_whitespace().next() == Some(*w))
            })
            .count();
        assert!((200..340).contains(&starts), "{starts}");
    }

    #[test]
    fn invalid_behaviour_is_rejected() {
        let traits = vec![person(0.5, 0.0, 0, 0.0)];
        for b in [
            Behaviour {
                robot_rate: 0.0,
                ..Default::default()
            },
            Behaviour {
                on_topic: 1.5,
                ..Default::default()
            },
            Behaviour {
                follow_rate: -1.0,
                ..Default::default()
            },
            Behaviour {
                max_pieces: 0,
                ..Default::default()
            },
            Behaviour {
                pause_split: 1.5,
                ..Default::default()
            },
        ] {
            assert!(Group::new(traits.clone(), b).is_err());
        }
        assert!(Group::new(Vec::new(), Behaviour::default()).is_err());
    }
}
