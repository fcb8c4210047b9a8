//! A simulated Pepper client: speaks to the Hub exactly as the 2023 CAIR multi-party
//! client does, so tests, the group-conversation simulator and `cair client` exercise the
//! server as a robot would.
//!
//! Like the real client it keeps the speakers' names and genders, updates the dialogue
//! statistics itself before each PUT (once at least [`ClientConfig::min_speakers`] are
//! registered), sends the turn XML and `prev_speaker_info` zlib-compressed with no content
//! type, carries the dialogue state and statistics from answer to request, replaces
//! `$<profile_id>` by names and `ə` by the speaker's gender ending, splits the plan into
//! its items, and says `plan_sentence`, then runs the plan, then says the dialogue sentence.
//!
//! With [`Protocol::Client2024`] it behaves as the current public client (2024,
//! `CAIRclient_multiparty`): it never names its language, keeps `conversation_history`,
//! counts turns once one speaker is registered, sends `speakers_info` (gender and age, no
//! names) and `dense_cap_result`, and, with its shipped `openai = True`, asks each turn in
//! two requests (`req_type` 1, then 2 with the state carrying the reply) and says the
//! first answer's sentence, then the second answer's `dialogue_sentence[1:]`. It stops on
//! "stop talking" and repeats on "ripeti" without asking the server, as the real one does.
//!
//! It owns no server logic; it is a client library (HTTP through reqwest).

pub mod sockets;

use std::io::{Read, Write};

use dialogue_state::{
    DialogueError, DialogueState, DialogueStatistics, GENERIC_SPEAKER, StatisticsConfig, Turn,
};
use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use service_api::SentencePiece;

/// Grammatical gender, for the Italian `ə` endings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Gender {
    #[serde(rename = "f")]
    Female,
    #[serde(rename = "m")]
    Male,
    #[serde(rename = "nb")]
    NonBinary,
}

impl Gender {
    /// Parses the registration codes `f`, `m`, `nb`.
    pub fn from_code(code: &str) -> Option<Gender> {
        match code.trim().to_lowercase().as_str() {
            "f" => Some(Gender::Female),
            "m" => Some(Gender::Male),
            "nb" => Some(Gender::NonBinary),
            _ => None,
        }
    }

    /// What `ə` becomes for this speaker: `a` for f, `o` for m; kept for nb.
    fn schwa(self) -> &'static str {
        match self {
            Gender::Female => "a",
            Gender::Male => "o",
            Gender::NonBinary => "ə",
        }
    }
}

/// A registered participant, as the client remembers them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Speaker {
    pub profile_id: String,
    pub name: String,
    pub gender: Gender,
}

/// Which public client to behave as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// The 2023 multi-party client: one request a turn, `GET /CAIR_hub/start` with its language.
    #[default]
    Client2023,
    /// The 2024 client (`CAIRclient_multiparty`); `openai` as its shipped flag (true: two
    /// requests a turn).
    Client2024 { openai: bool },
}

/// The 2024 client's exit phrases (checked as substrings of the first piece).
pub const EXIT_KEYWORDS: [&str; 4] = [
    "stop talking",
    "esci dallapp",
    "esci dallapplicazione",
    "quit the application",
];
/// The 2024 client's repeat phrases (the whole first piece).
pub const REPEAT_KEYWORDS: [&str; 6] = [
    "repeat",
    "can you repeat",
    "say it again",
    "puoi ripetere",
    "ripeti",
    "non ho capito",
];
/// Entries of `conversation_history` the 2024 client keeps.
pub const MAX_HISTORY_TURNS: usize = 6;

/// How the client behaves.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// Which public client to behave as.
    pub protocol: Protocol,
    /// The Hub's base URL.
    pub hub_url: String,
    /// `en-US`, `it-IT`, ...
    pub language: String,
    /// The session's policy, sent to `/CAIR_hub/start` (`None`: the server's default).
    pub policy: Option<String>,
    /// Seeds the session's random choices (`None`: the server picks).
    pub seed: Option<u64>,
    /// The session's policy parameters, sent to `/CAIR_hub/start`: a preset (`paper`,
    /// `deployment`; `None`: the server's) and fields over it (`{"max_asks": 5}`).
    pub preset: Option<String>,
    pub policy_params: Option<Value>,
    /// Marks the session as simulated (its log says so); the group-conversation simulator
    /// sets it, a real robot never does.
    pub simulated: bool,
    /// The 2023 client counts turns into the statistics only once this many speakers are
    /// registered.
    pub min_speakers: usize,
    pub statistics: StatisticsConfig,
    /// How long one request may take.
    pub timeout: std::time::Duration,
}

impl ClientConfig {
    pub fn new(hub_url: impl Into<String>) -> Self {
        Self {
            protocol: Protocol::Client2023,
            hub_url: hub_url.into(),
            language: "en-US".into(),
            policy: None,
            seed: None,
            preset: None,
            policy_params: None,
            simulated: false,
            min_speakers: 4,
            statistics: StatisticsConfig::default(),
            timeout: std::time::Duration::from_secs(30),
        }
    }
}

/// Everything that can go wrong on the client side.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("HTTP: {0}")]
    Http(#[from] reqwest::Error),
    #[error("the hub answered {status}: {body}")]
    Status { status: u16, body: String },
    #[error("the hub's answer is not what the client expects: {0}")]
    BadAnswer(String),
    #[error("{0}")]
    Dialogue(#[from] DialogueError),
    #[error("unknown speaker {0}: register them first")]
    UnknownSpeaker(String),
    #[error("the hub ended the session (empty answer)")]
    SessionEnded,
}

/// One item of a plan: `#action=NAME key=value ...`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanItem {
    pub action: String,
    /// The item's text after `action=NAME`, where the parameters are.
    pub parameters: String,
}

impl PlanItem {
    /// A parameter as the client reads it: `key=(\w+)`, or with `free_text` `key=(.*)`.
    pub fn parameter(&self, key: &str, free_text: bool) -> Option<String> {
        let needle = format!("{key}=");
        let start = self.parameters.find(&needle)? + needle.len();
        let rest = &self.parameters[start..];
        let value: String = if free_text {
            rest.trim_end().to_owned()
        } else {
            rest.chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        };
        (!value.is_empty()).then_some(value)
    }
}

/// Splits a plan string into its items, as the client does (on `#`).
pub fn parse_plan(plan: &str) -> Vec<PlanItem> {
    plan.split('#')
        .map(str::trim)
        .filter(|item| !item.is_empty())
        .filter_map(|item| {
            let rest = item.strip_prefix("action=")?;
            let (action, parameters) = match rest.find(char::is_whitespace) {
                Some(i) => (&rest[..i], rest[i..].trim()),
                None => (rest, ""),
            };
            Some(PlanItem {
                action: action.to_owned(),
                parameters: parameters.to_owned(),
            })
        })
        .collect()
}

/// What the robot does with one answer, in the client's order.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotAnswer {
    /// Said first (names and endings replaced).
    pub plan_sentence: String,
    /// Run second.
    pub plan: Vec<PlanItem>,
    /// Said last: the dialogue pieces joined with single spaces, names and endings replaced.
    pub dialogue_text: String,
    /// The pieces as the Hub sent them.
    pub pieces: Vec<SentencePiece>,
    /// Whom the robot addressed (`""`: nobody in particular).
    pub addressed_speaker: String,
    /// The topic the conversation is on.
    pub topic: String,
    /// HTTP requests this turn took (0: handled by the client alone, 2: a 2024 two-part turn).
    pub requests: usize,
    /// The client stopped the session ("stop talking").
    pub ended: bool,
}

impl RobotAnswer {
    /// Everything the robot says, in order.
    pub fn spoken(&self) -> String {
        [self.plan_sentence.as_str(), self.dialogue_text.as_str()]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// The simulated client: one session with one Hub.
pub struct PepperClient {
    config: ClientConfig,
    http: reqwest::Client,
    speakers: Vec<Speaker>,
    dialogue_state: DialogueState,
    statistics: DialogueStatistics,
    /// The last speaker of the previous turn, `""` before the first.
    prev_speaker: String,
    /// The topic of the previous turn, `""` before the first.
    prev_topic: String,
    /// Ages of the registered speakers (2024 client), as heard.
    ages: std::collections::HashMap<String, String>,
    /// What the robot said last, for "repeat".
    previous_sentence: String,
}

impl PepperClient {
    /// Starts a session (`GET /CAIR_hub/start` with the language, and our optional policy,
    /// seed and policy parameters) and returns the client with the robot's first sentence.
    pub async fn connect(config: ClientConfig) -> Result<(Self, String), ClientError> {
        let http = reqwest::Client::builder().timeout(config.timeout).build()?;
        if let Protocol::Client2024 { .. } = config.protocol {
            return Self::connect_2024(config, http).await;
        }
        let mut body = json!({"language": config.language});
        if let Some(policy) = &config.policy {
            body["policy"] = Value::from(policy.as_str());
        }
        if let Some(seed) = config.seed {
            body["seed"] = Value::from(seed);
        }
        if config.simulated {
            body["simulated"] = Value::from(true);
        }
        if let Some(preset) = &config.preset {
            body["preset"] = Value::from(preset.as_str());
        }
        if let Some(params) = &config.policy_params {
            body["policy_params"] = params.clone();
        }
        let response = http
            .get(format!("{}/CAIR_hub/start", config.hub_url))
            .body(serde_json::to_vec(&body).map_err(|e| ClientError::BadAnswer(e.to_string()))?)
            .send()
            .await?;
        let value = read_json(response).await?;
        let first_sentence = value
            .get("first_sentence")
            .and_then(Value::as_str)
            .ok_or_else(|| ClientError::BadAnswer("no first_sentence".into()))?
            .to_owned();
        let dialogue_state: DialogueState =
            serde_json::from_value(value.get("dialogue_state").cloned().unwrap_or(Value::Null))
                .map_err(|e| ClientError::BadAnswer(format!("dialogue_state: {e}")))?;
        let statistics = DialogueStatistics::new::<&str>(&[])?;
        let client = Self {
            config,
            http,
            speakers: Vec::new(),
            dialogue_state,
            statistics,
            prev_speaker: String::new(),
            prev_topic: String::new(),
            ages: Default::default(),
            previous_sentence: String::new(),
        };
        let first = client.render(&first_sentence, GENERIC_SPEAKER);
        Ok((client, first))
    }

    /// The 2024 client's start (`acquire_initial_state`): `GET /CAIR_hub` with no language,
    /// then the welcome goes into `conversation_history` and `prev_dialogue_sentence`, and
    /// the nuance vectors into `dialogue_nuances`.
    async fn connect_2024(
        config: ClientConfig,
        http: reqwest::Client,
    ) -> Result<(Self, String), ClientError> {
        let response = http
            .get(format!("{}/CAIR_hub", config.hub_url))
            .send()
            .await?;
        let value = read_json(response).await?;
        let first_sentence = value
            .get("first_sentence")
            .and_then(Value::as_str)
            .ok_or_else(|| ClientError::BadAnswer("no first_sentence".into()))?
            .to_owned();
        let mut state = value
            .get("dialogue_state")
            .and_then(Value::as_object)
            .cloned()
            .ok_or_else(|| ClientError::BadAnswer("no dialogue_state object".into()))?;
        // What the client's own code does next; a missing field would crash it here.
        state.insert(
            "dialogue_nuances".into(),
            json!({"flags": {"tone": [1, 0]}, "values": {"tone": ["neutral"]}}),
        );
        state
            .get_mut("conversation_history")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| ClientError::BadAnswer("no conversation_history list".into()))?
            .push(json!({"role": "assistant", "content": first_sentence}));
        state.insert(
            "prev_dialogue_sentence".into(),
            json!([["s", first_sentence]]),
        );
        let dialogue_state: DialogueState = serde_json::from_value(Value::Object(state))
            .map_err(|e| ClientError::BadAnswer(format!("dialogue_state: {e}")))?;
        let client = Self {
            config,
            http,
            speakers: Vec::new(),
            dialogue_state,
            statistics: DialogueStatistics::new::<&str>(&[])?,
            prev_speaker: String::new(),
            prev_topic: String::new(),
            ages: Default::default(),
            previous_sentence: first_sentence.clone(),
        };
        Ok((client, first_sentence))
    }

    /// Registers a participant with the age the 2024 client's registration heard.
    pub fn register_with_age(&mut self, speaker: Speaker, age: &str) -> Result<(), ClientError> {
        self.ages.insert(speaker.profile_id.clone(), age.to_owned());
        self.register(speaker)
    }

    /// Registers a participant: the client remembers their name and gender and grows the
    /// statistics by one speaker.
    pub fn register(&mut self, speaker: Speaker) -> Result<(), ClientError> {
        self.statistics.add_speaker(&speaker.profile_id)?;
        self.speakers.push(speaker);
        Ok(())
    }

    /// Registers a new participant under a fresh profile id (what the registration
    /// service's `new_profile_id` gives) and returns the id.
    pub fn register_new(&mut self, name: &str, gender: Gender) -> Result<String, ClientError> {
        let profile_id = uuid::Uuid::new_v4().to_string();
        self.register(Speaker {
            profile_id: profile_id.clone(),
            name: name.to_owned(),
            gender,
        })?;
        Ok(profile_id)
    }

    pub fn speakers(&self) -> &[Speaker] {
        &self.speakers
    }

    pub fn speaker(&self, profile_id: &str) -> Option<&Speaker> {
        self.speakers.iter().find(|s| s.profile_id == profile_id)
    }

    pub fn dialogue_state(&self) -> &DialogueState {
        &self.dialogue_state
    }

    pub fn statistics(&self) -> &DialogueStatistics {
        &self.statistics
    }

    /// The robot's text as the client says it: `$<profile_id>` → name, `ə` → the
    /// gender ending of the piece's speaker.
    pub fn render(&self, text: &str, profile_id: &str) -> String {
        let mut out = text.to_owned();
        for speaker in &self.speakers {
            out = out.replace(&format!("${}", speaker.profile_id), &speaker.name);
        }
        let gender = self.speaker(profile_id).map(|s| s.gender);
        let ending = match (self.config.protocol, gender) {
            (_, Some(Gender::Female)) => "a",
            (_, Some(Gender::Male)) => "o",
            // The 2024 client drops the ending for nb and the generic speaker.
            (Protocol::Client2024 { .. }, _) => "",
            // The 2023 one keeps it for nb and defaults the generic speaker to masculine.
            (Protocol::Client2023, Some(g)) => g.schwa(),
            (Protocol::Client2023, None) => Gender::Male.schwa(),
        };
        out.replace('ə', ending)
    }

    /// One turn: counts it into the statistics (as the 2023 client does), sends it, and
    /// carries the answer's state. Pieces of unregistered speakers must be sent as the
    /// generic speaker, as the recorder does.
    pub async fn say(&mut self, turn: &Turn) -> Result<RobotAnswer, ClientError> {
        for piece in &turn.pieces {
            if piece.profile_id != GENERIC_SPEAKER && self.speaker(&piece.profile_id).is_none() {
                return Err(ClientError::UnknownSpeaker(piece.profile_id.clone()));
            }
        }
        if let Protocol::Client2024 { openai } = self.config.protocol {
            return self.say_2024(turn, openai).await;
        }
        let mut statistics = self.statistics.clone();
        if self.speakers.len() >= self.config.min_speakers {
            let prev = (!self.prev_speaker.is_empty()).then_some(self.prev_speaker.as_str());
            statistics.update(turn, prev, &self.config.statistics)?;
        }
        let request = json!({
            "client_sentence": turn.to_xml(),
            "dialogue_state": self.dialogue_state,
            "dialogue_statistics": statistics,
            "prev_speaker_info": {"id": self.prev_speaker, "topic": self.prev_topic},
        });
        let answer = self.put(&request).await?;
        self.statistics = answer.dialogue_statistics.unwrap_or(statistics);
        self.prev_topic = answer.dialogue_state.topic.clone();
        self.dialogue_state = answer.dialogue_state;
        if let Some(last) = turn.last_speaker() {
            self.prev_speaker = last.to_owned();
        }
        let dialogue_text = self.render_pieces(&answer.dialogue_sentence);
        Ok(RobotAnswer {
            plan_sentence: self.render(&answer.plan_sentence, GENERIC_SPEAKER),
            plan: parse_plan(&answer.plan),
            dialogue_text,
            pieces: answer.dialogue_sentence,
            addressed_speaker: self.dialogue_state.addressed_speaker.clone(),
            topic: self.dialogue_state.topic.clone(),
            requests: 1,
            ended: false,
        })
    }

    /// What the 2024 client says for a turn it handles alone.
    fn local_answer(&self, text: String, ended: bool) -> RobotAnswer {
        RobotAnswer {
            plan_sentence: String::new(),
            plan: Vec::new(),
            dialogue_text: text,
            pieces: Vec::new(),
            addressed_speaker: self.dialogue_state.addressed_speaker.clone(),
            topic: self.dialogue_state.topic.clone(),
            requests: 0,
            ended,
        }
    }

    fn italian(&self) -> bool {
        // The 2024 client's own phrases follow its `language` setting.
        self.config.language.to_ascii_lowercase().starts_with("it")
    }

    fn push_history(&mut self, role: &str, content: &str) -> Result<(), ClientError> {
        let history = self
            .dialogue_state
            .extra
            .get_mut("conversation_history")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| {
                ClientError::BadAnswer("conversation_history is missing or not a list".into())
            })?;
        if history.len() >= MAX_HISTORY_TURNS {
            history.remove(0);
        }
        history.push(json!({"role": role, "content": content}));
        Ok(())
    }

    /// `speakers_info` without names, as the 2024 client sends it.
    fn speakers_info(&self) -> Value {
        let mut info = serde_json::Map::new();
        info.insert(GENERIC_SPEAKER.into(), json!({"gender": "nb", "age": "nd"}));
        for speaker in &self.speakers {
            let gender = match speaker.gender {
                Gender::Female => "f",
                Gender::Male => "m",
                Gender::NonBinary => "nb",
            };
            let age = self
                .ages
                .get(&speaker.profile_id)
                .map_or("nd", String::as_str);
            info.insert(
                speaker.profile_id.clone(),
                json!({"gender": gender, "age": age}),
            );
        }
        Value::Object(info)
    }

    async fn put(&self, request: &Value) -> Result<HubAnswer, ClientError> {
        let body = compress(
            &serde_json::to_vec(request).map_err(|e| ClientError::BadAnswer(e.to_string()))?,
        );
        let response = self
            .http
            .put(format!("{}/CAIR_hub", self.config.hub_url))
            .body(body)
            .send()
            .await?;
        let answer = read_json(response).await?;
        let answer: HubAnswer =
            serde_json::from_value(answer).map_err(|e| ClientError::BadAnswer(e.to_string()))?;
        for piece in &answer.dialogue_sentence {
            let known =
                piece.profile_id() == GENERIC_SPEAKER || self.speaker(piece.profile_id()).is_some();
            if !known {
                // The real client's `speakers_info[elem[2]]` would raise KeyError here.
                return Err(ClientError::BadAnswer(format!(
                    "a sentence piece names profile id {} the client does not know",
                    piece.profile_id()
                )));
            }
        }
        Ok(answer)
    }

    fn render_pieces(&self, pieces: &[SentencePiece]) -> String {
        pieces
            .iter()
            .map(|p| self.render(p.text(), p.profile_id()))
            .filter(|t| !t.is_empty())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// One turn as the 2024 client takes it (the box's main loop, robot calls left out).
    async fn say_2024(&mut self, turn: &Turn, openai: bool) -> Result<RobotAnswer, ClientError> {
        // It counts the turn once one speaker is registered (`len(mapping) > 1`).
        if !self.speakers.is_empty() {
            let prev = (!self.prev_speaker.is_empty()).then_some(self.prev_speaker.as_str());
            self.statistics
                .update(turn, prev, &self.config.statistics)?;
        }
        let first = turn
            .pieces
            .first()
            .map(|p| p.text.trim_matches(['.', ',', '!', '?']).replace('.', ""))
            .unwrap_or_default();
        if EXIT_KEYWORDS.iter().any(|k| first.contains(k)) {
            let goodbye = if self.italian() {
                "Ok, è stato bello passare del tempo insieme! A presto!"
            } else {
                "Ok, it was a pleasure talking with you! Goodbye."
            };
            return Ok(self.local_answer(goodbye.into(), true));
        }
        if REPEAT_KEYWORDS.contains(&first.to_lowercase().as_str()) {
            let lead = if self.italian() {
                "Certamente. Ho detto:"
            } else {
                "Sure! I said:"
            };
            return Ok(self.local_answer(format!("{lead} {}", self.previous_sentence), false));
        }
        self.push_history("user", &first)?;
        self.dialogue_state.extra.insert(
            "prev_topic".into(),
            Value::from(self.dialogue_state.topic.clone()),
        );
        let mut request = json!({
            "req_type": 1,
            "client_sentence": turn.to_xml(),
            "dialogue_state": self.dialogue_state,
            "dialogue_statistics": self.statistics,
            "speakers_info": self.speakers_info(),
            "prev_speaker_info": {"id": self.prev_speaker, "topic": self.prev_topic},
            "dense_cap_result": [],
        });
        if let Some(last) = turn.last_speaker() {
            self.prev_speaker = last.to_owned();
        }
        self.prev_topic = self.dialogue_state.topic.clone();
        let first_answer = self.put(&request).await?;
        if first_answer.plan_sentence.contains('ə') {
            // `replace_schwa_in_string` would look up an XML element's gender and raise.
            return Err(ClientError::BadAnswer(
                "plan_sentence holds ə: the 2024 client would stop".into(),
            ));
        }
        self.dialogue_state = first_answer.dialogue_state.clone();
        if let Some(stats) = &first_answer.dialogue_statistics {
            self.statistics = stats.clone();
        }
        let mut current = first_answer.dialogue_sentence.clone();
        let sentence1 = self.render_pieces(&current);
        self.push_history("assistant", &sentence1)?;
        let mut requests = 1;
        if openai {
            request["req_type"] = Value::from(2);
            request["dialogue_state"] = serde_json::to_value(&self.dialogue_state)
                .map_err(|e| ClientError::BadAnswer(e.to_string()))?;
            let second = self.put(&request).await?;
            requests = 2;
            self.dialogue_state = second.dialogue_state;
            current = second.dialogue_sentence;
        }
        // With openai, `dialogue_sentence[1:]` of the second answer; without it the client says
        // the first answer alone (its `dialogue_sentence2_history = ""`).
        let rest: Vec<SentencePiece> = if openai {
            current.iter().skip(1).cloned().collect()
        } else {
            Vec::new()
        };
        let sentence2 = self.render_pieces(&rest);
        let history = self
            .dialogue_state
            .extra
            .get_mut("conversation_history")
            .and_then(Value::as_array_mut)
            .ok_or_else(|| ClientError::BadAnswer("conversation_history lost".into()))?;
        history.pop();
        history.push(json!({"role": "assistant", "content": format!("{sentence1} {sentence2}")}));
        self.dialogue_state.extra.insert(
            "prev_dialogue_sentence".into(),
            serde_json::to_value(&current).map_err(|e| ClientError::BadAnswer(e.to_string()))?,
        );
        let spoken = [sentence1, sentence2]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        self.previous_sentence = spoken.clone();
        let mut pieces = first_answer.dialogue_sentence;
        pieces.extend(rest);
        Ok(RobotAnswer {
            plan_sentence: first_answer.plan_sentence,
            plan: parse_plan(&first_answer.plan),
            dialogue_text: spoken,
            pieces,
            addressed_speaker: self.dialogue_state.addressed_speaker.clone(),
            topic: self.dialogue_state.topic.clone(),
            requests,
            ended: false,
        })
    }
}

#[derive(Debug, Deserialize)]
struct HubAnswer {
    dialogue_state: DialogueState,
    #[serde(default)]
    dialogue_statistics: Option<DialogueStatistics>,
    #[serde(default)]
    plan_sentence: String,
    #[serde(default)]
    plan: String,
    dialogue_sentence: Vec<SentencePiece>,
}

/// zlib, as Python's `zlib.compress` writes it.
pub fn compress(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = ZlibEncoder::new(Vec::new(), Compression::default());
    // Writing into a Vec cannot fail.
    let _ = encoder.write_all(bytes);
    encoder.finish().unwrap_or_default()
}

/// The inverse of [`compress`].
pub fn decompress(bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    ZlibDecoder::new(bytes).read_to_end(&mut out)?;
    Ok(out)
}

async fn read_json(response: reqwest::Response) -> Result<Value, ClientError> {
    let status = response.status();
    let bytes = response.bytes().await?;
    if !status.is_success() {
        return Err(ClientError::Status {
            status: status.as_u16(),
            body: String::from_utf8_lossy(&bytes).into_owned(),
        });
    }
    if bytes.is_empty() {
        return Err(ClientError::SessionEnded);
    }
    serde_json::from_slice(&bytes).map_err(|e| ClientError::BadAnswer(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_split_as_the_client_reads_them() {
        let items = parse_plan("#action=volume level=up#action=playsong title=let it be");
        assert_eq!(items.len(), 2);
        assert_eq!(items[0].action, "volume");
        assert_eq!(items[0].parameter("level", false).as_deref(), Some("up"));
        assert_eq!(
            items[1].parameter("title", true).as_deref(),
            Some("let it be")
        );
        assert_eq!(items[1].parameter("title", false).as_deref(), Some("let"));
        assert!(parse_plan("").is_empty());
    }

    #[test]
    fn zlib_round_trip() {
        let data = br#"{"client_sentence": "x"}"#;
        assert_eq!(decompress(&compress(data)).unwrap(), data);
    }
}
