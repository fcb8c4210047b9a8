//! The session driver: a simulated group talking to a real Hub through the simulated
//! Pepper client, exactly as the robot would (turn XML, statistics, dialogue state).

use std::time::Duration;

use dialogue_state::{GENERIC_SPEAKER, Piece, Turn};
use pepper_client::{ClientConfig, Gender, PepperClient, RobotAnswer, Speaker};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimulatorError;
use crate::model::{Behaviour, Group, RobotAct};
use crate::random::mix_seed;
use crate::traits::{TraitDistribution, Traits, draw_names};

/// One simulated session.
#[derive(Debug, Clone)]
pub struct SessionConfig {
    /// The Hub's base URL.
    pub hub_url: String,
    /// The policy code sent when the session starts (the participants never see it).
    pub policy: String,
    /// Seeds everything: the group, its behaviour, the profile ids, the server's choices.
    pub seed: u64,
    /// Only English: the utterance bank is English.
    pub language: String,
    /// Participants in the group (the paper: 4).
    pub participants: usize,
    /// Conversation time of the session, in seconds (the paper: 15 minutes).
    pub duration_s: f64,
    pub traits: TraitDistribution,
    pub behaviour: Behaviour,
    pub identification: Identification,
    /// The longest one request to the Hub may take.
    pub timeout: Duration,
}

impl SessionConfig {
    /// The paper's session: 4 participants, 15 minutes, English.
    pub fn new(hub_url: impl Into<String>, policy: impl Into<String>, seed: u64) -> Self {
        Self {
            hub_url: hub_url.into(),
            policy: policy.into(),
            seed,
            language: "en-US".into(),
            participants: 4,
            duration_s: 900.0,
            traits: TraitDistribution::default(),
            behaviour: Behaviour::default(),
            identification: Identification::default(),
            timeout: Duration::from_secs(30),
        }
    }

    /// The same session with other model parameters.
    pub fn with_params(self, params: &SimulationParams) -> Self {
        Self {
            traits: params.traits.clone(),
            behaviour: params.behaviour.clone(),
            identification: params.identification.clone(),
            ..self
        }
    }

    pub fn validate(&self) -> Result<(), SimulatorError> {
        self.traits.validate()?;
        self.behaviour.validate()?;
        self.identification.validate()?;
        let bad = |s: &str| Err(SimulatorError::InvalidConfig(s.to_owned()));
        if !self.language.to_ascii_lowercase().starts_with("en") {
            return bad("the simulator's utterances are English: use an en language (en-US)");
        }
        if self.participants < 2 || self.participants > crate::traits::NAMES.len() {
            return bad("a simulated group has between 2 and 20 participants");
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return bad("the session duration must be positive");
        }
        Ok(())
    }
}

/// How often the recorder fails to identify who spoke and sends the generic speaker
/// instead (identification confidence below its threshold): short clips carry less voice,
/// so `P = base + short · exp(−speech / short_scale_s)`, speech being the piece's seconds
/// without the recorder's overhead.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Identification {
    pub base: f64,
    pub short: f64,
    pub short_scale_s: f64,
}

impl Default for Identification {
    fn default() -> Self {
        Self {
            base: 0.05,
            short: 0.4,
            short_scale_s: 1.5,
        }
    }
}

impl Identification {
    /// Probability that a piece of `speech_s` seconds of speech is not identified.
    pub fn failure(&self, speech_s: f64) -> f64 {
        (self.base + self.short * (-speech_s.max(0.0) / self.short_scale_s).exp()).clamp(0.0, 1.0)
    }

    pub fn validate(&self) -> Result<(), SimulatorError> {
        if !((0.0..=1.0).contains(&self.base)
            && (0.0..=1.0).contains(&self.short)
            && self.short_scale_s.is_finite()
            && self.short_scale_s > 0.0)
        {
            return Err(SimulatorError::InvalidConfig(
                "identification: base and short are probabilities, short_scale_s is positive"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// Every model parameter, as one JSON document (`cair experiment --params FILE`); missing
/// fields keep their defaults.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationParams {
    pub traits: TraitDistribution,
    pub behaviour: Behaviour,
    pub identification: Identification,
}

impl SimulationParams {
    /// Reads the JSON document.
    pub fn from_json(text: &str) -> Result<Self, SimulatorError> {
        let params: Self =
            serde_json::from_str(text).map_err(|e| SimulatorError::InvalidConfig(e.to_string()))?;
        params.traits.validate()?;
        params.behaviour.validate()?;
        params.identification.validate()?;
        Ok(params)
    }
}

/// A participant as the report shows them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Participant {
    pub name: String,
    pub profile_id: String,
    pub traits: Traits,
}

/// A piece as it was sent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SentPiece {
    /// Who really spoke.
    pub speaker: usize,
    /// The profile id the recorder put on it (the generic one when identification failed).
    pub profile_id: String,
    pub text: String,
    pub seconds: f64,
}

/// One turn of the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulatedTurn {
    /// Conversation time when the group started answering (s).
    pub at_s: f64,
    /// Whom the robot had named before this turn.
    pub addressed: Option<usize>,
    pub pieces: Vec<SentPiece>,
    /// What the robot answered.
    pub robot: String,
}

/// What a session did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionReport {
    /// The Hub's session id (its log is `sessions/<id>.jsonl`), if it gave one.
    pub session_id: Option<String>,
    pub policy: String,
    pub seed: u64,
    pub participants: Vec<Participant>,
    pub first_sentence: String,
    pub turns: Vec<SimulatedTurn>,
    /// Conversation time simulated (s).
    pub simulated_s: f64,
}

/// A profile id drawn from the session's generator, in UUID v4 form, so a seed
/// reproduces the ids too.
fn profile_id(rng: &mut impl Rng) -> String {
    let mut b: [u8; 16] = rng.random();
    b[6] = (b[6] & 0x0f) | 0x40;
    b[8] = (b[8] & 0x3f) | 0x80;
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// The participant the robot named: the one whose name it said last (children hear
/// their name; they do not read the dialogue state).
fn named(text: &str, participants: &[Participant]) -> Option<usize> {
    let words: Vec<String> = text
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect();
    words.iter().rev().find_map(|w| {
        participants
            .iter()
            .position(|p| p.name.to_lowercase() == *w)
    })
}

fn perceive(answer: &RobotAnswer, participants: &[Participant]) -> RobotAct {
    let spoken = answer.spoken();
    RobotAct {
        addressed: named(&answer.dialogue_text, participants),
        question: answer
            .pieces
            .last()
            .is_some_and(|p| p.sentence_type() == "q")
            || spoken.trim_end().ends_with('?'),
        topic: Some(answer.topic.clone()).filter(|t| !t.is_empty()),
        words: spoken.split_whitespace().count(),
        actions: answer.plan.len(),
    }
}

/// Runs one session to its end and reports what happened.
pub async fn run_session(config: &SessionConfig) -> Result<SessionReport, SimulatorError> {
    config.validate()?;
    // Separate streams, so that changing how the group behaves does not change who is in it.
    let mut group_rng = ChaCha8Rng::seed_from_u64(mix_seed(config.seed, 1));
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(config.seed, 2));
    let traits = config
        .traits
        .draw_group(config.participants, &mut group_rng);
    let names = draw_names(config.participants, &mut group_rng);

    let client_config = ClientConfig {
        language: config.language.clone(),
        policy: Some(config.policy.clone()),
        seed: Some(mix_seed(config.seed, 3)),
        simulated: true,
        timeout: config.timeout,
        ..ClientConfig::new(config.hub_url.clone())
    };
    let (mut client, first_sentence) = PepperClient::connect(client_config).await?;
    let mut participants = Vec::with_capacity(config.participants);
    for ((name, gender), traits) in names.iter().zip(traits.iter()) {
        let id = profile_id(&mut group_rng);
        client.register(Speaker {
            profile_id: id.clone(),
            name: (*name).to_owned(),
            gender: Gender::from_code(gender).unwrap_or(Gender::NonBinary),
        })?;
        participants.push(Participant {
            name: (*name).to_owned(),
            profile_id: id,
            traits: traits.clone(),
        });
    }
    let mut group = Group::new(traits, config.behaviour.clone())?;

    let mut act = RobotAct {
        addressed: named(&first_sentence, &participants),
        question: first_sentence.trim_end().ends_with('?'),
        topic: Some(client.dialogue_state().topic.clone()).filter(|t| !t.is_empty()),
        words: first_sentence.split_whitespace().count(),
        actions: 0,
    };
    group.robot_speaks(&act);
    let mut turns = Vec::new();
    while group.clock() < config.duration_s {
        let at_s = group.clock();
        let utterances = group.respond(&act, &mut rng);
        let pieces: Vec<SentPiece> = utterances
            .into_iter()
            .map(|u| {
                let speech = u.seconds - config.behaviour.recorder_overhead;
                let profile_id = if rng.random_bool(config.identification.failure(speech)) {
                    GENERIC_SPEAKER.to_owned()
                } else {
                    participants[u.speaker].profile_id.clone()
                };
                SentPiece {
                    speaker: u.speaker,
                    profile_id,
                    text: u.text,
                    seconds: u.seconds,
                }
            })
            .collect();
        let turn = Turn {
            pieces: pieces
                .iter()
                .map(|p| Piece::from_seconds(&p.profile_id, &p.text, p.seconds))
                .collect::<Result<_, _>>()?,
        }
        // The recorder merges consecutive pieces it attributes to one speaker.
        .merge_consecutive()?;
        let answer = client.say(&turn).await?;
        let addressed_before = act.addressed;
        act = perceive(&answer, &participants);
        group.robot_speaks(&act);
        turns.push(SimulatedTurn {
            at_s,
            addressed: addressed_before,
            pieces,
            robot: answer.spoken(),
        });
    }
    let session_id = client
        .dialogue_state()
        .extra
        .get("session")
        .and_then(|s| s.get("id"))
        .and_then(|id| id.as_str())
        .map(str::to_owned);
    Ok(SessionReport {
        session_id,
        policy: config.policy.clone(),
        seed: config.seed,
        participants,
        first_sentence,
        turns,
        simulated_s: group.clock(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn people(names: &[&str]) -> Vec<Participant> {
        names
            .iter()
            .map(|n| Participant {
                name: (*n).to_owned(),
                profile_id: String::new(),
                traits: TraitDistribution::default()
                    .draw_group(1, &mut ChaCha8Rng::seed_from_u64(0))
                    .remove(0),
            })
            .collect()
    }

    #[test]
    fn children_hear_their_name() {
        let p = people(&["Giulia", "Matteo", "Alice"]);
        assert_eq!(named("Great! Matteo, do you like dogs?", &p), Some(1));
        assert_eq!(named("I see. Alice, do you play tennis?", &p), Some(2));
        assert_eq!(named("Do you like dogs?", &p), None);
        // A name inside another word is not a name.
        assert_eq!(named("Do you like Malice?", &p), None);
    }

    #[test]
    fn profile_ids_are_uuid_shaped_and_seeded() {
        let a = profile_id(&mut ChaCha8Rng::seed_from_u64(1));
        let b = profile_id(&mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        assert_eq!(a.len(), 36);
        assert_eq!(a.as_bytes()[14], b'4');
        assert_ne!(a, GENERIC_SPEAKER);
    }

    #[test]
    fn short_pieces_are_identified_less_often() {
        let id = Identification::default();
        assert!(id.failure(0.5) > id.failure(3.0));
        assert!(id.failure(30.0) >= id.base && id.failure(30.0) < id.base + 0.01);
        assert!((0.0..=1.0).contains(&id.failure(-1.0)));
    }

    #[test]
    fn params_read_from_json_keep_defaults_and_refuse_unknown_fields() {
        let p = SimulationParams::from_json(r#"{"behaviour": {"follow_rate": 0.1}}"#).unwrap();
        assert_eq!(p.behaviour.follow_rate, 0.1);
        assert_eq!(p.behaviour.robot_rate, Behaviour::default().robot_rate);
        assert_eq!(p.traits, TraitDistribution::default());
        assert!(SimulationParams::from_json(r#"{"behaviour": {"speed": 1}}"#).is_err());
        assert!(SimulationParams::from_json(r#"{"identification": {"base": 3}}"#).is_err());
        assert!(SimulationParams::from_json("not json").is_err());
    }

    #[test]
    fn configs_are_validated() {
        let ok = SessionConfig::new("http://127.0.0.1:1", "N", 1);
        ok.validate().unwrap();
        for bad in [
            SessionConfig {
                language: "it-IT".into(),
                ..ok.clone()
            },
            SessionConfig {
                participants: 1,
                ..ok.clone()
            },
            SessionConfig {
                duration_s: 0.0,
                ..ok.clone()
            },
            SessionConfig {
                identification: Identification {
                    base: 2.0,
                    ..Default::default()
                },
                ..ok.clone()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
