//! The policies as the Dialogue Manager runs them: which policy, its configuration, the
//! moderation state carried in the dialogue state, and the decision of each turn.

use std::fmt;
use std::str::FromStr;

use dialogue_state::{DialogueState, DialogueStatistics, Turn};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::community::{CommunityGraph, SpeakerPartition, partition};
use crate::speakers::{Roster, Totals, TurnView, last_speaker};
use crate::{PolicyError, louvain::check_resolution};

/// The five policies of the paper, by their codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PolicyKind {
    /// Neutral: the robot addresses nobody and answers whoever spoke.
    #[serde(rename = "N")]
    Neutral,
    /// Balancing, hard.
    #[serde(rename = "BH")]
    BalancingHard,
    /// Balancing, soft.
    #[serde(rename = "BS")]
    BalancingSoft,
    /// Community, hard.
    #[serde(rename = "CH")]
    CommunityHard,
    /// Community, soft.
    #[serde(rename = "CS")]
    CommunitySoft,
}

/// How a policy picks whom to address.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Addressing {
    /// The least active speaker (argmin D).
    Balancing,
    /// A random speaker of a community other than the last speaker's.
    Community,
}

/// What the robot does when someone other than the addressed person answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strictness {
    /// Ignore the answer, ask the addressed person again.
    Hard,
    /// Reply to the answer, then ask the addressed person again.
    Soft,
}

impl PolicyKind {
    pub const ALL: [PolicyKind; 5] = [
        PolicyKind::Neutral,
        PolicyKind::BalancingHard,
        PolicyKind::BalancingSoft,
        PolicyKind::CommunityHard,
        PolicyKind::CommunitySoft,
    ];

    /// The paper's code: `N`, `BH`, `BS`, `CH`, `CS`.
    pub fn code(self) -> &'static str {
        match self {
            PolicyKind::Neutral => "N",
            PolicyKind::BalancingHard => "BH",
            PolicyKind::BalancingSoft => "BS",
            PolicyKind::CommunityHard => "CH",
            PolicyKind::CommunitySoft => "CS",
        }
    }

    /// How the policy picks whom to address; `None` for Neutral.
    pub fn addressing(self) -> Option<Addressing> {
        match self {
            PolicyKind::Neutral => None,
            PolicyKind::BalancingHard | PolicyKind::BalancingSoft => Some(Addressing::Balancing),
            PolicyKind::CommunityHard | PolicyKind::CommunitySoft => Some(Addressing::Community),
        }
    }

    /// Hard or soft; `None` for Neutral.
    pub fn strictness(self) -> Option<Strictness> {
        match self {
            PolicyKind::Neutral => None,
            PolicyKind::BalancingHard | PolicyKind::CommunityHard => Some(Strictness::Hard),
            PolicyKind::BalancingSoft | PolicyKind::CommunitySoft => Some(Strictness::Soft),
        }
    }
}

impl fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.code())
    }
}

impl FromStr for PolicyKind {
    type Err = PolicyError;

    /// Reads a code, case-insensitively.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PolicyKind::ALL
            .into_iter()
            .find(|k| k.code().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| PolicyError::UnknownPolicy(s.to_owned()))
    }
}

/// The policies' parameters, chosen once per session (the Dialogue Manager stores them in
/// the dialogue state at `/start`). Deserializes with every field optional (the
/// deployment defaults below); `null` for `max_asks` or `silence_repeats` means no bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// γ1, the weight of the speaking-time share in D (paper: 0.5).
    pub gamma_time: f64,
    /// γ2, the weight of the word-count share in D (paper: 0.5).
    pub gamma_words: f64,
    /// The paper's M, in seconds, for Balancing's shares and the metrics: the newest
    /// entries of the client's `moving_window`, each kept while the entries newer than it
    /// total at most M (the client's own rule). `None`: the client's whole window (300 s
    /// in the 2023 client, the paper's M).
    pub window_s: Option<f64>,
    /// How the Community policy's graph is built (which transitions, which turns, the
    /// diagonal, the weights): see [`CommunityGraph`].
    pub community_graph: CommunityGraph,
    /// Louvain's resolution for the communities (1: classic modularity).
    pub resolution: f64,
    /// How many times in all one question is put to one person (first time included)
    /// before the robot gives up and addresses someone else. At least 1; `None`: never
    /// give up (the paper's rule: the hard policies repeat the question to the intended
    /// person until they answer).
    pub max_asks: Option<u32>,
    /// How many of those repeats may be for silence (nobody registered answered);
    /// `None`: no bound.
    pub silence_repeats: Option<u32>,
    /// Louvain's seed for [`crate::turn_metrics`] (the policies seed from the state).
    pub metrics_seed: u64,
}

impl Default for PolicyConfig {
    /// The deployment default: [`PolicyConfig::deployment`].
    fn default() -> Self {
        Self::deployment()
    }
}

impl PolicyConfig {
    /// The names [`PolicyConfig::preset`] knows.
    pub const PRESETS: [&'static str; 2] = ["deployment", "paper"];

    /// For a robot among people: the paper's D and community graph, and a give-up rule so
    /// that nobody is asked one question forever (3 asks, 1 of them for silence).
    pub fn deployment() -> Self {
        Self {
            gamma_time: 0.5,
            gamma_words: 0.5,
            window_s: None,
            community_graph: CommunityGraph::PAPER,
            resolution: 1.0,
            max_asks: Some(3),
            silence_repeats: Some(1),
            metrics_seed: 0,
        }
    }

    /// The paper's rules: γ1 = γ2 = 0.5, the client's 5-minute window, the public client's
    /// community graph, and no give-up (Balancing always addresses argmin D and the hard
    /// policies repeat the question until the intended person answers).
    pub fn paper() -> Self {
        Self {
            max_asks: None,
            silence_repeats: None,
            ..Self::deployment()
        }
    }

    /// A preset by name: `deployment` or `paper`.
    pub fn preset(name: &str) -> Result<Self, PolicyError> {
        match name.trim() {
            "deployment" => Ok(Self::deployment()),
            "paper" => Ok(Self::paper()),
            other => Err(PolicyError::InvalidConfig {
                field: "preset",
                reason: format!("unknown preset {other:?}; expected deployment or paper"),
            }),
        }
    }

    /// Reads a configuration from JSON (every field optional, unknown fields refused) and
    /// validates it.
    pub fn from_value(value: serde_json::Value) -> Result<Self, PolicyError> {
        let config = Self::deserialize(value).map_err(|e| PolicyError::InvalidConfig {
            field: "policy_params",
            reason: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// `self` with the fields of `overrides` (a JSON object of this struct's fields, e.g.
    /// `{"max_asks": 5}`) in place of its own, validated: a session's parameters over a
    /// preset. A field replaces the preset's whole value (`community_graph` included).
    pub fn with_overrides(&self, overrides: &serde_json::Value) -> Result<Self, PolicyError> {
        let serde_json::Value::Object(fields) = overrides else {
            return Err(PolicyError::InvalidConfig {
                field: "policy_params",
                reason: "expected a JSON object of policy parameters".to_owned(),
            });
        };
        let mut merged = serde_json::to_value(self).map_err(|e| PolicyError::InvalidConfig {
            field: "policy_params",
            reason: e.to_string(),
        })?;
        if let serde_json::Value::Object(base) = &mut merged {
            base.extend(fields.iter().map(|(k, v)| (k.clone(), v.clone())));
        }
        Self::from_value(merged)
    }

    /// Checks every value is in range.
    pub fn validate(&self) -> Result<(), PolicyError> {
        for (field, value) in [
            ("gamma_time", self.gamma_time),
            ("gamma_words", self.gamma_words),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(PolicyError::InvalidConfig {
                    field,
                    reason: format!("{value} is not a finite number ≥ 0"),
                });
            }
        }
        if let Some(m) = self.window_s
            && !(m.is_finite() && m > 0.0)
        {
            return Err(PolicyError::InvalidConfig {
                field: "window_s",
                reason: format!("{m} is not a positive number of seconds"),
            });
        }
        self.community_graph.validate()?;
        check_resolution(self.resolution)?;
        if self.max_asks == Some(0) {
            return Err(PolicyError::InvalidConfig {
                field: "max_asks",
                reason: "a question is asked at least once".to_owned(),
            });
        }
        Ok(())
    }
}

/// A question the robot put to someone: an id the Dialogue Manager chooses (to know it
/// again) and the text to say again when repeating it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PendingQuestion {
    pub id: String,
    pub text: String,
}

impl PendingQuestion {
    pub fn new(id: impl Into<String>, text: impl Into<String>) -> Self {
        Self {
            id: id.into(),
            text: text.into(),
        }
    }
}

/// Where the conversation stands for the policy.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum Phase {
    /// No question waits for an answer (start of the session, Neutral, or the robot
    /// addressed nobody).
    #[default]
    Idle,
    /// The robot asked `speaker` the `question` and waits for that person's answer.
    Awaiting {
        speaker: String,
        question: PendingQuestion,
        /// Times the question was put to the speaker so far (≥ 1).
        asked: u32,
        /// How many of the repeats were for silence.
        silences: u32,
    },
}

/// What the policies remember between turns. The server keeps no memory of its own: the
/// Dialogue Manager stores this as JSON in `DialogueState.extra["moderation"]`
/// ([`ModerationState::store`], [`ModerationState::load`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModerationState {
    /// Chosen once per session; with `turns` it seeds every random choice, so a turn
    /// replayed with the same state gives the same decision.
    pub seed: u64,
    /// Turns decided so far.
    #[serde(default)]
    pub turns: u64,
    /// The last person the robot addressed, for tie-breaking.
    #[serde(default)]
    pub last_addressed: Option<String>,
    #[serde(default)]
    pub phase: Phase,
}

impl ModerationState {
    /// The key of the state in `DialogueState.extra`.
    pub const KEY: &'static str = "moderation";

    /// The state at the start of a session.
    pub fn new(seed: u64) -> Self {
        Self {
            seed,
            turns: 0,
            last_addressed: None,
            phase: Phase::Idle,
        }
    }

    /// The state once the robot has put `question` to `speaker`. Asking the question
    /// already pending for that speaker (a [`QuestionChoice::RepeatPending`]) keeps the
    /// counts [`Moderator::decide`] already updated; anything else starts a new count.
    pub fn ask(mut self, speaker: &str, question: PendingQuestion) -> Self {
        let same = matches!(&self.phase, Phase::Awaiting { speaker: s, question: q, .. }
            if s == speaker && q.id == question.id);
        if !same {
            self.phase = Phase::Awaiting {
                speaker: speaker.to_owned(),
                question,
                asked: 1,
                silences: 0,
            };
        }
        self.last_addressed = Some(speaker.to_owned());
        self
    }

    /// The person the robot waits for and the question put to them, if any.
    pub fn pending(&self) -> Option<(&str, &PendingQuestion)> {
        match &self.phase {
            Phase::Idle => None,
            Phase::Awaiting {
                speaker, question, ..
            } => Some((speaker, question)),
        }
    }

    /// The seed of the current turn's random choices: the session seed mixed with the
    /// turn count (SplitMix64 finalizer, so consecutive turns get unrelated seeds).
    pub fn turn_seed(&self) -> u64 {
        splitmix64(self.seed ^ splitmix64(self.turns))
    }

    /// Reads the state from `dialogue_state.extra["moderation"]`; `None` when absent.
    pub fn load(dialogue_state: &DialogueState) -> Result<Option<Self>, PolicyError> {
        match dialogue_state.extra.get(Self::KEY) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(value) => Self::deserialize(value)
                .map(Some)
                .map_err(|e| PolicyError::InvalidState(e.to_string())),
        }
    }

    /// Writes the state into `dialogue_state.extra["moderation"]`.
    pub fn store(&self, dialogue_state: &mut DialogueState) -> Result<(), PolicyError> {
        let value =
            serde_json::to_value(self).map_err(|e| PolicyError::InvalidState(e.to_string()))?;
        dialogue_state.extra.insert(Self::KEY.to_owned(), value);
        Ok(())
    }
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Which question to put to the addressed person.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum QuestionChoice {
    /// A new question, of the Dialogue Manager's choosing.
    New,
    /// The question still pending, again.
    RepeatPending(PendingQuestion),
}

/// Whom the robot addresses this turn, and with what.
#[derive(Debug, Clone, PartialEq)]
pub struct Address {
    /// A registered speaker, never the generic one.
    pub speaker: String,
    /// Community policies: the addressed speaker's community (profile ids, mapping order),
    /// for the dialogue state's `addressed_community`.
    pub community: Option<Vec<String>>,
    pub question: QuestionChoice,
}

/// What happened this turn, for logs and studies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnEvent {
    /// Neutral policy: nobody addressed.
    Neutral,
    /// No question was pending: the policy chose someone.
    Opened,
    /// The addressed person answered.
    Answered,
    /// Someone else answered; the question is repeated to the addressed person.
    Interrupted,
    /// Nobody registered answered; the question is repeated.
    Silence,
    /// The question was asked as often as allowed: someone else is chosen.
    GaveUp,
    /// The addressed person is no longer registered: someone else is chosen.
    AddresseeLeft,
}

/// The policy's decision for one turn.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Whether the robot replies to what was said this turn.
    pub reply_to_answer: bool,
    /// Whose words the robot replies to (a registered speaker, or the generic one when only
    /// they spoke); `None` when it does not reply.
    pub answered_by: Option<String>,
    /// Whom to address; `None` for Neutral, or when nobody can be addressed.
    pub address: Option<Address>,
    pub event: TurnEvent,
    /// The state to store, once the question is put: for [`QuestionChoice::New`] call
    /// [`ModerationState::ask`] on it with the question chosen; a repeat is already
    /// counted (calling `ask` with the same question is harmless).
    pub next_state: ModerationState,
}

/// Runs one policy with one configuration. Cheap to build; holds no conversation data.
#[derive(Debug, Clone, PartialEq)]
pub struct Moderator {
    kind: PolicyKind,
    config: PolicyConfig,
}

impl Moderator {
    pub fn new(kind: PolicyKind, config: PolicyConfig) -> Result<Self, PolicyError> {
        config.validate()?;
        Ok(Self { kind, config })
    }

    pub fn kind(&self) -> PolicyKind {
        self.kind
    }

    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// The communities of the registered speakers as this turn's decision sees them
    /// (the same graph, seed and Louvain run the Community policies use), each in mapping
    /// order; for every policy, so that a session log can record them.
    pub fn communities(
        &self,
        stats: &DialogueStatistics,
        state: &ModerationState,
    ) -> Result<Vec<Vec<String>>, PolicyError> {
        let roster = Roster::new(stats)?;
        let mut rng = ChaCha8Rng::seed_from_u64(state.turn_seed());
        let p = partition(
            stats,
            &roster,
            &self.config.community_graph,
            self.config.resolution,
            &mut rng,
        )?;
        Ok(p.all(&roster))
    }

    /// Decides the robot's move after `turn`. `stats` are the statistics the client sent
    /// (already updated with this turn); `state` is the stored [`ModerationState`].
    /// Deterministic: the same inputs give the same decision.
    pub fn decide(
        &self,
        stats: &DialogueStatistics,
        turn: &Turn,
        state: &ModerationState,
    ) -> Result<Decision, PolicyError> {
        let roster = Roster::new(stats)?;
        let view = TurnView::new(turn, &roster);
        let mut next = ModerationState {
            seed: state.seed,
            turns: state.turns.wrapping_add(1),
            last_addressed: state.last_addressed.clone(),
            phase: Phase::Idle,
        };
        let reply_all = view.speech();
        let answerer = view.answerer(&roster);

        let (Some(addressing), Some(strictness)) = (self.kind.addressing(), self.kind.strictness())
        else {
            return Ok(Decision {
                reply_to_answer: reply_all,
                answered_by: answerer,
                address: None,
                event: TurnEvent::Neutral,
                next_state: next,
            });
        };

        let chooser = Chooser {
            config: &self.config,
            stats,
            roster: &roster,
            view: &view,
            state,
            addressing,
        };
        let Phase::Awaiting {
            speaker,
            question,
            asked,
            silences,
        } = &state.phase
        else {
            return chooser.fresh(next, reply_all, answerer, None, TurnEvent::Opened);
        };
        let Some(intended) = roster.index(speaker) else {
            return chooser.fresh(next, reply_all, answerer, None, TurnEvent::AddresseeLeft);
        };
        if view.spoke(intended) {
            return chooser.fresh(next, true, Some(speaker.clone()), None, TurnEvent::Answered);
        }
        // The intended person did not answer: somebody else did, or nobody registered.
        let silent = view.last_registered.is_none();
        let (reply, answered_by) = match strictness {
            Strictness::Hard => (false, None),
            Strictness::Soft => (reply_all, answerer),
        };
        let may_repeat = self.config.max_asks.is_none_or(|max| *asked < max)
            && (!silent
                || self
                    .config
                    .silence_repeats
                    .is_none_or(|max| *silences < max));
        if !may_repeat {
            return chooser.fresh(next, reply, answered_by, Some(intended), TurnEvent::GaveUp);
        }
        next.phase = Phase::Awaiting {
            speaker: speaker.clone(),
            question: question.clone(),
            asked: asked.saturating_add(1),
            silences: silences.saturating_add(u32::from(silent)),
        };
        next.last_addressed = Some(speaker.clone());
        let community = match addressing {
            Addressing::Balancing => None,
            Addressing::Community => {
                let (p, _) = chooser.partition()?;
                Some(p.members(p.membership[intended], &roster))
            }
        };
        Ok(Decision {
            reply_to_answer: reply,
            answered_by,
            address: Some(Address {
                speaker: speaker.clone(),
                community,
                question: QuestionChoice::RepeatPending(question.clone()),
            }),
            event: if silent {
                TurnEvent::Silence
            } else {
                TurnEvent::Interrupted
            },
            next_state: next,
        })
    }
}

/// A roster index to address and, for Community, that person's community.
type Choice = (usize, Option<Vec<String>>);

/// Chooses a new addressee for one turn.
struct Chooser<'a> {
    config: &'a PolicyConfig,
    stats: &'a DialogueStatistics,
    roster: &'a Roster<'a>,
    view: &'a TurnView<'a>,
    state: &'a ModerationState,
    addressing: Addressing,
}

impl Chooser<'_> {
    /// This turn's partition of the speakers, and the generator (seeded with the turn seed)
    /// in the state Louvain left it, for the random choice that follows.
    fn partition(&self) -> Result<(SpeakerPartition, ChaCha8Rng), PolicyError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.state.turn_seed());
        let p = partition(
            self.stats,
            self.roster,
            &self.config.community_graph,
            self.config.resolution,
            &mut rng,
        )?;
        Ok((p, rng))
    }

    /// A decision addressing a newly chosen person (anyone but `exclude`) with a new
    /// question.
    fn fresh(
        &self,
        next: ModerationState,
        reply_to_answer: bool,
        answered_by: Option<String>,
        exclude: Option<usize>,
        event: TurnEvent,
    ) -> Result<Decision, PolicyError> {
        let address = self.choose(exclude)?.map(|(i, community)| Address {
            speaker: self.roster.id(i).to_owned(),
            community,
            question: QuestionChoice::New,
        });
        Ok(Decision {
            reply_to_answer,
            answered_by: answered_by.filter(|_| reply_to_answer),
            address,
            event,
            next_state: next,
        })
    }

    /// The roster index to address and, for Community, that person's community.
    fn choose(&self, exclude: Option<usize>) -> Result<Option<Choice>, PolicyError> {
        let roster = self.roster;
        let last = last_speaker(self.view, self.stats, roster);
        let last_addressed = self
            .state
            .last_addressed
            .as_deref()
            .and_then(|id| roster.index(id));
        let eligible = |i: usize| Some(i) != exclude;
        match self.addressing {
            Addressing::Balancing => {
                let totals = Totals::new(self.stats, roster, self.config)?;
                Ok(totals
                    .least_active(eligible, last, last_addressed)
                    .map(|i| (i, None)))
            }
            Addressing::Community => {
                let (p, mut rng) = self.partition()?;
                let last_community = last.map(|i| p.membership[i]);
                let n = roster.len();
                let other = |i: usize| eligible(i) && Some(p.membership[i]) != last_community;
                let candidates = (0..n).filter(|&i| other(i)).count();
                let chosen = if candidates > 0 {
                    let pick = rng.random_range(0..candidates);
                    (0..n).filter(|&i| other(i)).nth(pick)
                } else {
                    // One community (or nobody else eligible in another): the least active
                    // person who is not the last speaker, else anyone eligible.
                    let totals = Totals::new(self.stats, roster, self.config)?;
                    totals
                        .least_active(|i| eligible(i) && Some(i) != last, last, last_addressed)
                        .or_else(|| totals.least_active(eligible, last, last_addressed))
                };
                Ok(chosen.map(|i| (i, Some(p.members(p.membership[i], roster)))))
            }
        }
    }
}
