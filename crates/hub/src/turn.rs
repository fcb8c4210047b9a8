//! One turn through the Hub, whatever API it came from: count it when the client does not,
//! ask the Dialogue Manager and the Plan Manager at the same time, update the topic
//! distance, merge.

use dialogue_state::{DialogueState, DialogueStatistics, GENERIC_SPEAKER, Turn};
use serde_json::Value;
use service_api::SentencePiece;
use service_api::dialogue::{TurnRequest, UserPiece};
use service_api::plan::{PlanRequest, Utterance};

use crate::session_log::{self, LoggedTurn, SessionInfo};
use crate::{AppState, HubError, upstream};

/// The dialogue-state field by which the Hub remembers that it counts this session's turns.
pub const STATISTICS_OWNER_FIELD: &str = "statistics_owner";

/// Who counts the turn into the statistics.
///
/// How the Hub tells clients apart (documented in ARCHITECTURE.md):
/// - a `client_sentence` that is plain text, not an XML turn: a single-user client, which
///   keeps no statistics ([`Counting::NoStatistics`]);
/// - an XML turn with `dialogue_statistics`, and no `statistics_owner: "hub"` in the
///   dialogue state: the 2023 client, which has already counted the turn
///   ([`Counting::ByClient`]); the Hub must not count it again;
/// - an XML turn without `dialogue_statistics`, or with a dialogue state the Hub marked
///   `statistics_owner: "hub"` on an earlier answer, or our JSON API with
///   `update_statistics: true`: a thin client ([`Counting::ByHub`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Counting {
    NoStatistics,
    ByClient,
    ByHub,
}

/// A turn as the Hub receives it, from either API.
#[derive(Debug, Clone)]
pub struct TurnInput {
    pub turn: Turn,
    pub counting: Counting,
    pub dialogue_state: DialogueState,
    pub statistics: Option<DialogueStatistics>,
    /// The last speaker of the previous turn, `None` on the first turn.
    pub prev_speaker: Option<String>,
    /// The topic of the previous turn.
    pub prev_topic: Option<String>,
}

/// The merged answer.
#[derive(Debug, Clone)]
pub struct TurnOutput {
    pub dialogue_sentence: Vec<SentencePiece>,
    pub dialogue_state: DialogueState,
    pub statistics: Option<DialogueStatistics>,
    pub plan: String,
    pub plan_sentence: String,
}

/// Whether the dialogue state says the Hub counts this session's turns.
pub fn hub_counts(state: &DialogueState) -> bool {
    state
        .extra
        .get(STATISTICS_OWNER_FIELD)
        .and_then(Value::as_str)
        == Some("hub")
}

/// The session's language, as the Dialogue Manager wrote it into the state at start.
fn language_of(state: &AppState, dialogue_state: &DialogueState) -> String {
    dialogue_state
        .extra
        .get("language")
        .and_then(Value::as_str)
        .map(str::to_owned)
        .unwrap_or_else(|| state.config.default_language.clone())
}

/// Checks and counts the turn into the statistics, as `input.counting` says.
fn prepare_statistics(
    state: &AppState,
    input: &mut TurnInput,
) -> Result<Option<DialogueStatistics>, HubError> {
    let prev = input.prev_speaker.as_deref().filter(|p| !p.is_empty());
    match input.counting {
        Counting::NoStatistics => Ok(input.statistics.take()),
        Counting::ByClient => {
            let stats = input.statistics.take().ok_or_else(|| {
                HubError::MissingOrInvalidField("missing field `dialogue_statistics`".into())
            })?;
            stats.validate()?;
            for id in input
                .turn
                .pieces
                .iter()
                .map(|p| p.profile_id.as_str())
                .chain(prev)
            {
                if stats.speaker_index(id).is_none() {
                    return Err(dialogue_state::DialogueError::UnknownSpeaker(id.to_owned()).into());
                }
            }
            Ok(Some(stats))
        }
        Counting::ByHub => {
            let mut stats = match input.statistics.take() {
                Some(stats) => stats,
                None => DialogueStatistics::new::<&str>(&[])?,
            };
            stats.validate()?;
            // A thin client has no registration of its own: a new voice joins the statistics
            // the first time it speaks.
            for piece in &input.turn.pieces {
                if piece.profile_id != GENERIC_SPEAKER
                    && stats.speaker_index(&piece.profile_id).is_none()
                {
                    stats.add_speaker(&piece.profile_id)?;
                }
            }
            stats.update(&input.turn, prev, &state.config.statistics)?;
            input
                .dialogue_state
                .extra
                .insert(STATISTICS_OWNER_FIELD.into(), Value::from("hub"));
            Ok(Some(stats))
        }
    }
}

/// Runs one turn end to end.
pub async fn process(state: &AppState, mut input: TurnInput) -> Result<TurnOutput, HubError> {
    if input.turn.pieces.is_empty() {
        return Err(dialogue_state::DialogueError::EmptyTurn.into());
    }
    let mut statistics = prepare_statistics(state, &mut input)?;
    let language = language_of(state, &input.dialogue_state);

    let pieces = input
        .turn
        .pieces
        .iter()
        .map(|p| {
            Ok(UserPiece {
                profile_id: p.profile_id.clone(),
                text: p.text.clone(),
                speaking_time: p.seconds()?,
            })
        })
        .collect::<Result<Vec<_>, dialogue_state::DialogueError>>()?;
    let plan_request = PlanRequest {
        language,
        utterances: pieces
            .iter()
            .map(|p| Utterance {
                profile_id: p.profile_id.clone(),
                text: p.text.clone(),
            })
            .collect(),
    };
    let dialogue_request = TurnRequest {
        pieces,
        dialogue_state: input.dialogue_state,
        dialogue_statistics: statistics.clone(),
        prev_topic: input.prev_topic.clone().filter(|t| !t.is_empty()),
    };
    let (dialogue, plan) = tokio::join!(
        upstream::dialogue_turn(state, &dialogue_request),
        upstream::plan(state, &plan_request)
    );
    let dialogue = dialogue?;

    if let (Some(stats), Some(prev), Some(distance), Some(current)) = (
        statistics.as_mut(),
        input.prev_speaker.as_deref().filter(|p| !p.is_empty()),
        dialogue.topic_distance,
        input.turn.first_speaker(),
    ) {
        stats.update_average_topic_distance(prev, current, distance)?;
    }

    let mut dialogue_state = dialogue.dialogue_state;
    if let (Some(dir), Some(stats)) = (&state.config.session_log_dir, &statistics) {
        let mut info =
            SessionInfo::load(&dialogue_state).unwrap_or_else(|| SessionInfo::new(false, None));
        info.turns += 1;
        let logged = LoggedTurn {
            turn: &input.turn,
            statistics: stats,
            answer_state: &dialogue_state,
            answer: &dialogue.dialogue_sentence,
            language: &plan_request.language,
            moving_window_s: state.config.statistics.moving_window_s,
        };
        let records = session_log::records(&info, &logged);
        let (dir, id) = (dir.clone(), info.id.clone());
        let written =
            tokio::task::spawn_blocking(move || session_log::append(&dir, &id, &records)).await;
        match written {
            Ok(Ok(_)) => {}
            Ok(Err(error)) => {
                tracing::error!(%error, session = %info.id, "cannot write the session log")
            }
            Err(error) => tracing::error!(%error, "session log task failed"),
        }
        info.store(&mut dialogue_state);
    }

    Ok(TurnOutput {
        dialogue_sentence: dialogue.dialogue_sentence,
        dialogue_state,
        statistics,
        plan: plan.plan,
        plan_sentence: plan.plan_sentence,
    })
}
