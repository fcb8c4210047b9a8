//! The dialogue itself, without I/O: from a user's turn and the carried state to the
//! robot's sentence pieces and the new state.
//!
//! Per turn:
//! 1. The policy ([`policies::Moderator`]) decides whether to reply to what was said and
//!    whom to address with which question (hard policies ignore a wrong answerer).
//! 2. When replying, the topic is found from the user's words ([`Ontology::match_topic`]:
//!    a keyword of another topic switches to it), and the answer's polarity picks a
//!    positive or negative reply of that topic ([`Ontology::classify_answer`]); an
//!    answer of unknown polarity gets a positive reply only when the user named a topic.
//! 3. The question is a new one of the topic, or of the nearest topic with one left
//!    ([`Ontology::next_question`]), or the pending one again.
//! 4. Every sentence said goes into the state (`said`), so nothing is said twice in a
//!    session.
//!
//! What lives in the dialogue state (the client carries it; the server keeps nothing):
//! `language`, `policy`, `said` (sentence ids), `moderation` (the policy's state machine),
//! and the client's own `topic`, `addressed_speaker`, `addressed_community`,
//! `sentence_type`, `dialogue_sentence`.
//!
//! Sentence types in the answer: `"s"` a statement (greeting, reply), `"q"` a question.

use std::sync::Arc;

use dialogue_state::{DialogueState, GENERIC_SPEAKER, Piece, Turn};
use ontology::{Language, Ontology, Polarity, Sentence, SentenceKind};
use policies::{
    Address, ModerationState, Moderator, PendingQuestion, PolicyConfig, PolicyKind, QuestionChoice,
};
use serde_json::Value;
use service_api::SentencePiece;
use service_api::dialogue::{ContinueResponse, StartResponse, TurnRequest, TurnResponse};
use service_api::state_keys;

use crate::phrases::Phrases;

/// Keys of our fields in `DialogueState.extra`.
pub const LANGUAGE_FIELD: &str = state_keys::LANGUAGE;
pub const POLICY_FIELD: &str = state_keys::POLICY;
pub const SAID_FIELD: &str = state_keys::SAID;
/// The session's policy parameters ([`PolicyConfig`] as JSON), chosen at `/start`.
pub const POLICY_PARAMS_FIELD: &str = "policy_params";
/// The communities the policy saw this turn, for the session log.
pub const COMMUNITIES_FIELD: &str = "communities";

/// Everything that can be wrong with a dialogue request.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("unknown language {0:?}: use en-US or it-IT (or en, it)")]
    UnknownLanguage(String),
    #[error("{0}")]
    Policy(#[from] policies::PolicyError),
    #[error("{0}")]
    Dialogue(#[from] dialogue_state::DialogueError),
    #[error("invalid dialogue state: {0}")]
    InvalidState(String),
    #[error("the turn has no piece of speech")]
    EmptyTurn,
    #[error("{0}")]
    Phrases(#[from] crate::phrases::PhrasesError),
}

/// The Dialogue Manager's logic, shared by all requests (read-only).
#[derive(Debug, Clone)]
pub struct DialogueEngine {
    ontology: Arc<Ontology>,
    default_policy: PolicyKind,
    policy_config: PolicyConfig,
    phrases: &'static Phrases,
}

fn parse_language(code: &str) -> Result<Language, EngineError> {
    Language::from_tag(code).ok_or_else(|| EngineError::UnknownLanguage(code.to_owned()))
}

impl DialogueEngine {
    pub fn new(
        ontology: Arc<Ontology>,
        default_policy: PolicyKind,
        policy_config: PolicyConfig,
    ) -> Result<Self, EngineError> {
        policy_config.validate()?;
        Ok(Self {
            ontology,
            default_policy,
            policy_config,
            phrases: Phrases::shipped()?,
        })
    }

    /// The fixed phrases and the LLM's prompts.
    pub fn phrases(&self) -> &'static Phrases {
        self.phrases
    }

    pub fn ontology(&self) -> &Ontology {
        &self.ontology
    }

    pub fn default_policy(&self) -> PolicyKind {
        self.default_policy
    }

    /// A session's policy parameters: the named `preset` (else the server's), with the
    /// fields of `overrides` over it (see [`PolicyConfig::with_overrides`]).
    pub fn session_config(
        &self,
        preset: Option<&str>,
        overrides: Option<&Value>,
    ) -> Result<PolicyConfig, EngineError> {
        let base = match preset {
            Some(name) => PolicyConfig::preset(name)?,
            None => self.policy_config.clone(),
        };
        Ok(match overrides {
            Some(fields) => base.with_overrides(fields)?,
            None => base,
        })
    }

    /// A new session: the greeting, an opening question, and the initial state carrying
    /// the language, the policy, its parameters (`config`, from
    /// [`DialogueEngine::session_config`]) and the policy's seed.
    pub fn start(
        &self,
        language_code: &str,
        policy_code: Option<&str>,
        config: &PolicyConfig,
        seed: u64,
    ) -> Result<StartResponse, EngineError> {
        config.validate()?;
        let language = parse_language(language_code)?;
        let policy = match policy_code {
            Some(code) => code.parse::<PolicyKind>()?,
            None => self.default_policy,
        };
        let mut state = DialogueState::new_session();
        state
            .extra
            .insert(LANGUAGE_FIELD.into(), Value::from(language.code()));
        state
            .extra
            .insert(POLICY_FIELD.into(), Value::from(policy.code()));
        let mut said = Vec::new();
        let mut first = self.phrases.greeting(language).to_owned();
        // Open on the first root topic; the policy addresses people once they have spoken.
        let opening_topic = self
            .ontology
            .roots()
            .first()
            .map(|t| t.id.clone())
            .unwrap_or_default();
        if let Some(question) = self
            .ontology
            .next_question(&opening_topic, language, |_| false)
        {
            first.push(' ');
            first.push_str(&question.text);
            said.push(question.id.clone());
            state.topic = question.topic.clone();
            state.sentence_type = "q".into();
        }
        state.dialogue_sentence = vec![vec!["q".into(), first.clone(), GENERIC_SPEAKER.into()]];
        state.extra.insert(SAID_FIELD.into(), Value::from(said));
        state.extra.insert(
            POLICY_PARAMS_FIELD.into(),
            serde_json::to_value(config).map_err(|e| EngineError::InvalidState(e.to_string()))?,
        );
        ModerationState::new(seed).store(&mut state)?;
        Ok(StartResponse {
            first_sentence: first,
            dialogue_state: state,
        })
    }

    /// Answers one turn.
    pub fn turn(&self, request: TurnRequest) -> Result<TurnResponse, EngineError> {
        let TurnRequest {
            pieces,
            mut dialogue_state,
            dialogue_statistics,
            prev_topic,
            two_part,
            speakers: _,
        } = request;
        dialogue_state.fill_client_fields();
        if pieces.is_empty() {
            return Err(EngineError::EmptyTurn);
        }
        let language = match dialogue_state.extra.get(LANGUAGE_FIELD) {
            Some(Value::String(code)) => parse_language(code)?,
            Some(other) => {
                return Err(EngineError::InvalidState(format!(
                    "language is {other}, not a string"
                )));
            }
            None => Language::En,
        };
        let policy = match dialogue_state.extra.get(POLICY_FIELD) {
            Some(Value::String(code)) => code.parse::<PolicyKind>()?,
            Some(other) => {
                return Err(EngineError::InvalidState(format!(
                    "policy is {other}, not a string"
                )));
            }
            None => self.default_policy,
        };
        let mut said = said_sentences(&dialogue_state)?;
        let turn = Turn {
            pieces: pieces
                .iter()
                .map(|p| Piece::from_seconds(&p.profile_id, &p.text, p.speaking_time))
                .collect::<Result<_, _>>()?,
        };
        let user_text = pieces
            .iter()
            .map(|p| p.text.as_str())
            .collect::<Vec<_>>()
            .join(" ");
        let last_speaker = turn.last_speaker().unwrap_or(GENERIC_SPEAKER).to_owned();

        // Single-user clients keep no statistics: they get the Neutral behaviour.
        let moderation =
            ModerationState::load(&dialogue_state)?.unwrap_or_else(|| ModerationState::new(0));
        let (reply_to_answer, answered_by, address, next_moderation) = match &dialogue_statistics {
            Some(stats) => {
                stats.validate()?;
                // The parameters chosen at the start of the session, else the server's.
                let config = match dialogue_state.extra.get(POLICY_PARAMS_FIELD) {
                    Some(value) => PolicyConfig::from_value(value.clone())?,
                    None => self.policy_config.clone(),
                };
                let moderator = Moderator::new(policy, config)?;
                let communities = moderator.communities(stats, &moderation)?;
                dialogue_state
                    .extra
                    .insert(COMMUNITIES_FIELD.into(), Value::from(communities));
                let decision = moderator.decide(stats, &turn, &moderation)?;
                (
                    decision.reply_to_answer,
                    decision.answered_by,
                    decision.address,
                    decision.next_state,
                )
            }
            None => (true, Some(last_speaker.clone()), None, moderation.clone()),
        };

        let mut topic = dialogue_state.topic.clone();
        let mut out: Vec<SentencePiece> = Vec::new();
        // Everything from `out[reply_len]` on is what follows the reply (the question).
        let mut reply_len = 0;
        if reply_to_answer {
            let replied_to = answered_by.clone().unwrap_or_else(|| last_speaker.clone());
            // Only the replied-to speaker's words choose the topic and the polarity.
            let their_text = words_of(&pieces, &replied_to).unwrap_or(user_text.clone());
            let matched = self.ontology.match_topic(&their_text, language);
            if let Some(m) = &matched {
                topic = m.topic.id.clone();
            }
            let polarity = self.ontology.classify_answer(&their_text, language);
            let kind = match polarity {
                Some(p) => SentenceKind::reply_for(p),
                None if matched.is_some() => Some(SentenceKind::PositiveReply),
                None => None,
            };
            if let Some(reply) = kind.and_then(|k| self.unsaid(&topic, k, language, &said)) {
                said.push(reply.id.clone());
                out.push(SentencePiece::new(
                    "s",
                    reply.text.clone(),
                    replied_to.clone(),
                ));
            }
            if polarity == Some(Polarity::Uncertain) && out.is_empty() {
                // Nothing in the ontology for "I don't know": move on without a reply.
            }
            reply_len = out.len();
        }

        let mut moderation = next_moderation;
        let (addressed, community) = match address {
            Some(Address {
                speaker,
                community,
                question,
            }) => {
                let (question, text) = match question {
                    QuestionChoice::RepeatPending(pending) => {
                        // Said again word for word it sounded broken: "I was asking you: ...".
                        let lead = self.phrases.repeat_lead(language);
                        let text = format!("{lead} {}", lower_first(&pending.text));
                        (pending, text)
                    }
                    QuestionChoice::New => {
                        let question = self.new_question(&mut topic, language, &mut said);
                        let text = question.text.clone();
                        (question, text)
                    }
                };
                out.push(SentencePiece::new(
                    "q",
                    addressed_to(&speaker, &text),
                    speaker.clone(),
                ));
                moderation = moderation.ask(&speaker, question);
                (speaker, community)
            }
            None => {
                let question = self.new_question(&mut topic, language, &mut said);
                let to = answered_by.unwrap_or(last_speaker);
                out.push(SentencePiece::new("q", question.text, to));
                (String::new(), None)
            }
        };

        let topic_distance = prev_topic
            .as_deref()
            .and_then(|prev| self.ontology.try_distance(prev, &topic))
            .map(f64::from);

        dialogue_state.topic = topic.clone();
        dialogue_state.addressed_speaker = addressed;
        dialogue_state.addressed_community = match community {
            Some(ids) => Value::from(ids),
            None => Value::from(""),
        };
        // A 2024 client asks for the rest of the turn with a second request: keep it here.
        let continuation = if two_part {
            out.split_off(reply_len)
        } else {
            Vec::new()
        };
        dialogue_state
            .extra
            .insert(state_keys::CONTINUATION.into(), pieces_value(&continuation));
        dialogue_state.sentence_type = out
            .last()
            .map(|p| p.sentence_type().to_owned())
            .unwrap_or_else(|| "s".to_owned());
        dialogue_state.dialogue_sentence = triples(&out);
        dialogue_state
            .extra
            .insert(SAID_FIELD.into(), Value::from(said));
        dialogue_state
            .extra
            .insert(POLICY_FIELD.into(), Value::from(policy.code()));
        moderation.store(&mut dialogue_state)?;

        Ok(TurnResponse {
            dialogue_sentence: out,
            dialogue_state,
            topic,
            topic_distance,
        })
    }

    /// The rest of a turn a 2024 client asked in two requests (`req_type` 2): the reply
    /// of the first answer as piece 0 (the client skips it), then what was kept for now.
    /// Asked again, or with nothing kept, piece 0 alone: the robot says nothing more.
    pub fn continuation(
        &self,
        mut dialogue_state: DialogueState,
    ) -> Result<ContinueResponse, EngineError> {
        dialogue_state.fill_client_fields();
        let continuation = match dialogue_state.extra.get(state_keys::CONTINUATION) {
            None | Some(Value::Null) => Vec::new(),
            Some(value) => {
                serde_json::from_value::<Vec<SentencePiece>>(value.clone()).map_err(|e| {
                    EngineError::InvalidState(format!(
                        "{} is not a list of [type, text, profile_id]: {e}",
                        state_keys::CONTINUATION
                    ))
                })?
            }
        };
        let reply: Vec<SentencePiece> = dialogue_state
            .dialogue_sentence
            .iter()
            .filter_map(|p| match p.as_slice() {
                [kind, text, id] => Some(SentencePiece::new(kind, text, id)),
                _ => None,
            })
            .collect();
        let lead = SentencePiece::new(
            "s",
            service_api::join_texts(&reply),
            reply
                .first()
                .map(|p| p.profile_id().to_owned())
                .unwrap_or_else(|| GENERIC_SPEAKER.to_owned()),
        );
        let mut answer = vec![lead];
        answer.extend(continuation.iter().cloned());
        let mut said = reply;
        said.extend(continuation);
        if let Some(last) = said.last() {
            dialogue_state.sentence_type = last.sentence_type().to_owned();
        }
        dialogue_state.dialogue_sentence = triples(&said);
        dialogue_state
            .extra
            .insert(state_keys::CONTINUATION.into(), Value::Array(Vec::new()));
        Ok(ContinueResponse {
            dialogue_sentence: answer,
            dialogue_state,
        })
    }

    /// The first sentence of a kind in a topic not said yet in this session.
    fn unsaid(
        &self,
        topic: &str,
        kind: SentenceKind,
        language: Language,
        said: &[String],
    ) -> Option<&Sentence> {
        self.ontology
            .sentences(topic, kind, language)
            .iter()
            .find(|s| !said.contains(&s.id))
    }

    /// A question not asked yet, of `topic` or the nearest topic that has one; moves
    /// `topic` there and records the question as said.
    fn new_question(
        &self,
        topic: &mut String,
        language: Language,
        said: &mut Vec<String>,
    ) -> PendingQuestion {
        let from = if self.ontology.topic(topic).is_some() {
            topic.clone()
        } else {
            self.ontology
                .roots()
                .first()
                .map(|t| t.id.clone())
                .unwrap_or_default()
        };
        match self
            .ontology
            .next_question(&from, language, |id| said.iter().any(|s| s == id))
        {
            Some(question) => {
                said.push(question.id.clone());
                *topic = question.topic.clone();
                PendingQuestion::new(question.id.clone(), question.text.clone())
            }
            None => PendingQuestion::new("exhausted", self.phrases.exhausted(language)),
        }
    }
}

/// `$<profile_id>, question`: the client says the name, then the question, whose first
/// letter is lowered unless it starts a name or "I" (a second capital, or a one-letter word).
fn addressed_to(speaker: &str, question: &str) -> String {
    format!("${speaker}, {}", lower_first(question))
}

/// `text` with its first letter in lower case when it starts a sentence ("Ti piace" → "ti
/// piace", "D'estate" → "d'estate"), not when it is a word in capitals ("I", "TV").
fn lower_first(text: &str) -> String {
    let mut chars = text.chars();
    match (chars.next(), chars.next()) {
        (Some(first), Some(second))
            if first.is_uppercase() && (second.is_lowercase() || second == '\'') =>
        {
            first.to_lowercase().chain(text.chars().skip(1)).collect()
        }
        _ => text.to_owned(),
    }
}

/// The words a speaker said in this turn, joined; `None` when they said nothing.
fn words_of(pieces: &[service_api::dialogue::UserPiece], speaker: &str) -> Option<String> {
    let words: Vec<&str> = pieces
        .iter()
        .filter(|p| p.profile_id == speaker)
        .map(|p| p.text.as_str())
        .collect();
    (!words.is_empty()).then(|| words.join(" "))
}

fn triples(pieces: &[SentencePiece]) -> Vec<Vec<String>> {
    pieces
        .iter()
        .map(|p| vec![p.0.clone(), p.1.clone(), p.2.clone()])
        .collect()
}

fn pieces_value(pieces: &[SentencePiece]) -> Value {
    Value::Array(
        pieces
            .iter()
            .map(|p| Value::from(vec![p.0.clone(), p.1.clone(), p.2.clone()]))
            .collect(),
    )
}

fn said_sentences(state: &DialogueState) -> Result<Vec<String>, EngineError> {
    match state.extra.get(SAID_FIELD) {
        None | Some(Value::Null) => Ok(Vec::new()),
        Some(Value::Array(items)) => items
            .iter()
            .map(|v| {
                v.as_str().map(str::to_owned).ok_or_else(|| {
                    EngineError::InvalidState(format!("said holds {v}, not a sentence id"))
                })
            })
            .collect(),
        Some(other) => Err(EngineError::InvalidState(format!(
            "said is {other}, not a list"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::addressed_to;

    #[test]
    fn the_question_follows_the_name() {
        assert_eq!(
            addressed_to("abc", "Do you like football?"),
            "$abc, do you like football?"
        );
        assert_eq!(
            addressed_to("abc", "I love pizza, and you?"),
            "$abc, I love pizza, and you?"
        );
        assert_eq!(
            addressed_to("abc", "NBA or Serie A?"),
            "$abc, NBA or Serie A?"
        );
        assert_eq!(
            addressed_to("abc", "Ti piace il calcio?"),
            "$abc, ti piace il calcio?"
        );
        assert_eq!(
            addressed_to("abc", "D'estate fai il bagno al mare?"),
            "$abc, d'estate fai il bagno al mare?"
        );
        assert_eq!(
            addressed_to("abc", "I was asking you: do you?"),
            "$abc, I was asking you: do you?"
        );
        assert_eq!(addressed_to("abc", "TV or books?"), "$abc, TV or books?");
    }
}
