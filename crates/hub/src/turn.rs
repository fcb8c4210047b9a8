//! One turn through the Hub, whatever API it came from: count it when the client does not,
//! ask the Dialogue Manager and the Plan Manager at the same time, update the topic
//! distance, merge.

use std::collections::BTreeMap;

use dialogue_state::{
    DialogueState, DialogueStatistics, GENERIC_SPEAKER, Language, Turn, detect_language,
};
use serde_json::Value;
use service_api::dialogue::{ContinueRequest, TurnRequest, UserPiece};
use service_api::plan::{PlanRequest, Utterance};
use service_api::{SentencePiece, SpeakerTraits, state_keys};

use crate::dashboard::LiveTurn;
use service_kit::auth::Principal;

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
    /// A 2024 client that asks the rest of the turn with `req_type` 2.
    pub two_part: bool,
    /// What the client says of its speakers (2024 client: gender, age).
    pub speakers: BTreeMap<String, SpeakerTraits>,
}

/// The rest of a two-request turn.
#[derive(Debug, Clone)]
pub struct ContinuationOutput {
    pub dialogue_sentence: Vec<SentencePiece>,
    pub dialogue_state: DialogueState,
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
fn language_of(state: &AppState, dialogue_state: &DialogueState) -> Language {
    dialogue_state
        .extra
        .get(state_keys::LANGUAGE)
        .and_then(Value::as_str)
        .and_then(Language::from_tag)
        .unwrap_or(state.config.default_language)
}

/// Turns whose words may still change a session's default language.
const LANGUAGE_CHECK_TURNS: u64 = 3;

/// For a session whose client named no language (`language_source: "default"`), the
/// first turns' words decide it: the first one clearly Italian or English sets the
/// session's language (`language_source: "detected"`); after [`LANGUAGE_CHECK_TURNS`]
/// turns the default stays.
fn settle_language(state: &AppState, dialogue_state: &mut DialogueState, turn: &Turn) {
    let extra = &mut dialogue_state.extra;
    if extra
        .get(state_keys::LANGUAGE_SOURCE)
        .and_then(Value::as_str)
        != Some("default")
    {
        return;
    }
    let checks = extra
        .get(state_keys::LANGUAGE_CHECKS)
        .and_then(Value::as_u64)
        .unwrap_or(0);
    if checks >= LANGUAGE_CHECK_TURNS {
        return;
    }
    let words = turn
        .pieces
        .iter()
        .map(|p| p.text.as_str())
        .collect::<Vec<_>>()
        .join(" ");
    extra.insert(state_keys::LANGUAGE_CHECKS.into(), Value::from(checks + 1));
    if let Some(language) = detect_language(&words) {
        let before = extra
            .get(state_keys::LANGUAGE)
            .and_then(Value::as_str)
            .and_then(Language::from_tag)
            .unwrap_or(state.config.default_language);
        extra.insert(state_keys::LANGUAGE.into(), Value::from(language.code()));
        extra.insert(state_keys::LANGUAGE_SOURCE.into(), Value::from("detected"));
        tracing::info!(from = %before, to = %language, "session language detected from the words");
    }
}

/// Puts the Italian gender endings in where the client told the speaker's gender (`ə` →
/// `a` for f, `o` for m), and both forms for anyone else (`bravə` → `bravo o brava`: a
/// non-binary speaker, or the group): the 2024 client would drop the `ə` of those ("brav").
/// A piece for a speaker the client does not know goes to the generic speaker: the 2024
/// client looks every piece's speaker up and would stop on an unknown one. A client that
/// tells no speakers (2023) puts the endings in itself.
fn fit_to_speakers(pieces: &mut [SentencePiece], speakers: &BTreeMap<String, SpeakerTraits>) {
    if speakers.is_empty() {
        return;
    }
    for piece in pieces {
        let known = speakers.get(piece.profile_id());
        if known.is_none() && piece.profile_id() != GENERIC_SPEAKER {
            piece.2 = GENERIC_SPEAKER.into();
        }
        piece.1 = with_endings(&piece.1, known.map(|t| t.gender.as_str()));
    }
}

/// `text` with each `ə` ending for `gender`: `a` (f), `o` (m), else both forms of the word.
fn with_endings(text: &str, gender: Option<&str>) -> String {
    if !text.contains('ə') {
        return text.to_owned();
    }
    match gender {
        Some("f") => text.replace('ə', "a"),
        Some("m") => text.replace('ə', "o"),
        _ => both_endings(text),
    }
}

/// Every word with `ə` said in both forms, masculine first: `Sei bravə?` → `Sei bravo o brava?`.
fn both_endings(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        if word.contains('ə') {
            out.push_str(&word.replace('ə', "o"));
            out.push_str(" o ");
            // The second form is mid-sentence: "Bravə!" → "Bravo o brava!".
            let mut chars = word.chars();
            if let Some(first) = chars.next() {
                out.extend(first.to_lowercase());
                out.push_str(&chars.as_str().replace('ə', "a"));
            }
        } else {
            out.push_str(word);
        }
        word.clear();
    };
    for c in text.chars() {
        if c.is_alphabetic() {
            word.push(c);
        } else {
            flush(&mut word, &mut out);
            out.push(c);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// A whole turn in the shape of a second answer, the reply (an empty piece when there is none)
/// first, at least two pieces: the 2024 client without `openai` repeats a turn ("ripeti") by
/// saying `previous_sentence[1]`, which raises on an answer of fewer than two pieces.
pub fn shape_as_second_answer(pieces: &mut Vec<SentencePiece>) {
    let empty = || SentencePiece::new("s", "", GENERIC_SPEAKER);
    if pieces.first().is_none_or(|p| p.sentence_type() != "s") {
        pieces.insert(0, empty());
    }
    while pieces.len() < 2 {
        pieces.push(empty());
    }
}

/// What a single-user client (plain text) gets of a turn: the plan, its sentence and the
/// dialogue as one string. It has no registration, so it is promised none, and it knows no
/// genders, so it would say the `ə`: both forms instead ("Sei bravo o brava?").
pub fn for_single_user(output: &TurnOutput) -> (String, String, String) {
    let (plan, plan_sentence) = if output.plan.starts_with("#action=registration") {
        (String::new(), String::new())
    } else {
        (output.plan.clone(), both_endings(&output.plan_sentence))
    };
    let sentence = both_endings(&service_api::join_texts(&output.dialogue_sentence));
    (plan, plan_sentence, sentence)
}

/// `plan_sentence` must never hold `ə`: the 2024 client would look up the gender of an
/// XML element and stop. The requester's gender decides, else both forms are said.
fn fit_plan_sentence(
    sentence: &str,
    speaker: Option<&str>,
    speakers: &BTreeMap<String, SpeakerTraits>,
) -> String {
    let gender = speaker
        .and_then(|s| speakers.get(s))
        .map(|t| t.gender.as_str());
    with_endings(sentence, gender)
}

fn triples(pieces: &[SentencePiece]) -> Vec<Vec<String>> {
    pieces
        .iter()
        .map(|p| vec![p.0.clone(), p.1.clone(), p.2.clone()])
        .collect()
}

/// The rest of a two-request turn (`req_type` 2): nothing is counted or logged.
pub async fn continuation(
    state: &AppState,
    dialogue_state: DialogueState,
    speakers: BTreeMap<String, SpeakerTraits>,
) -> Result<ContinuationOutput, HubError> {
    if speakers.len() > state.config.limits.max_speakers_info {
        return Err(HubError::LimitExceeded {
            limit: "max_speakers_info",
            detail: format!("speakers_info has {} entries", speakers.len()),
        });
    }
    let request = ContinueRequest {
        dialogue_state,
        speakers,
    };
    let mut answer = upstream::continue_turn(state, &request).await?;
    fit_to_speakers(&mut answer.dialogue_sentence, &request.speakers);
    let mut dialogue_state = answer.dialogue_state;
    if !request.speakers.is_empty() {
        let mut said: Vec<SentencePiece> = dialogue_state
            .dialogue_sentence
            .iter()
            .filter_map(|p| match p.as_slice() {
                [kind, text, id] => Some(SentencePiece::new(kind, text, id)),
                _ => None,
            })
            .collect();
        fit_to_speakers(&mut said, &request.speakers);
        dialogue_state.dialogue_sentence = triples(&said);
    }
    crate::limits::check_answer(&state.config.limits, &dialogue_state, None)?;
    Ok(ContinuationOutput {
        dialogue_sentence: answer.dialogue_sentence,
        dialogue_state,
    })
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
            // Never answer statistics the next turn would refuse for their size.
            crate::limits::check_new_speakers(
                &state.config.limits,
                &stats,
                input.turn.pieces.iter().map(|p| p.profile_id.as_str()),
            )?;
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

/// The session a turn belongs to, checked before any work: its seal must be this site's
/// (else 403, nothing written), and the site must be under its caps. A state without a
/// session (a client that never called `GET /CAIR_hub`) starts a new sealed one.
async fn own_session(
    state: &AppState,
    caller: &Principal,
    dialogue_state: &DialogueState,
    log_dir: Option<&std::path::Path>,
) -> Result<SessionInfo, HubError> {
    let site = &*caller.site;
    let info = match SessionInfo::load(dialogue_state) {
        Some(info) if state.session_key.verify(site, &info) => info,
        Some(info) if log_dir.is_some() => return Err(HubError::SessionNotYours(info.id)),
        // Logs off: nothing is written, so an unsealed session simply gets a fresh id.
        _ => SessionInfo::sealed(false, None, &state.session_key, site),
    };
    if let Some(dir) = log_dir {
        check_site_quota(state, dir, site, info.turns == 0).await?;
    }
    Ok(info)
}

/// Refuses a turn (or, `new_session`, a session) of a site at its caps of session logs. The
/// site's usage is counted once (a directory scan, off the async threads) and then kept.
pub(crate) async fn check_site_quota(
    state: &AppState,
    dir: &std::path::Path,
    site: &str,
    new_session: bool,
) -> Result<(), HubError> {
    // Counted once per site: only the first count scans the folder, off the async threads.
    let usage = match state.usage.cached(site) {
        Some(usage) => usage,
        None => {
            let (usage, dir, s) = (state.usage.clone(), dir.to_owned(), site.to_owned());
            tokio::task::spawn_blocking(move || usage.get(&dir, &s))
                .await
                .map_err(|e| HubError::Internal(e.to_string()))?
        }
    };
    session_log::check_quota(usage, state.config.limits_of(site), site, new_session)
}

/// Runs one turn end to end.
pub async fn process(
    state: &AppState,
    caller: &Principal,
    mut input: TurnInput,
) -> Result<TurnOutput, HubError> {
    if input.turn.pieces.is_empty() {
        return Err(dialogue_state::DialogueError::EmptyTurn.into());
    }
    crate::limits::check_turn(&state.config.limits, &input)?;
    // Single-user clients (no statistics) are never logged, so never checked.
    let log_dir = state
        .log_dir(&caller.site)
        .filter(|_| input.counting != Counting::NoStatistics);
    let session = own_session(state, caller, &input.dialogue_state, log_dir.as_deref()).await?;
    let mut statistics = prepare_statistics(state, &mut input)?;
    settle_language(state, &mut input.dialogue_state, &input.turn);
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
        language: language.bcp47().to_owned(),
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
        two_part: input.two_part,
        speakers: input.speakers.clone(),
    };
    let (dialogue, plan) = tokio::join!(
        upstream::dialogue_turn(state, &dialogue_request),
        upstream::plan(state, &plan_request)
    );
    let mut dialogue = dialogue?;
    fit_to_speakers(&mut dialogue.dialogue_sentence, &input.speakers);
    if !input.speakers.is_empty() {
        dialogue.dialogue_state.dialogue_sentence = triples(&dialogue.dialogue_sentence);
    }

    if let (Some(stats), Some(prev), Some(distance), Some(current)) = (
        statistics.as_mut(),
        input.prev_speaker.as_deref().filter(|p| !p.is_empty()),
        dialogue.topic_distance,
        input.turn.first_speaker(),
    ) {
        stats.update_average_topic_distance(prev, current, distance)?;
    }

    let mut dialogue_state = dialogue.dialogue_state;
    crate::limits::check_answer(&state.config.limits, &dialogue_state, statistics.as_ref())?;
    let logging = log_dir.is_some();
    if let (true, Some(stats)) = (logging || state.live.watched(), &statistics) {
        let mut info = session;
        info.turns += 1;
        let logged = LoggedTurn {
            turn: &input.turn,
            statistics: stats,
            answer_state: &dialogue_state,
            answer: &dialogue.dialogue_sentence,
            language: language.bcp47(),
            moving_window_s: state.config.statistics.moving_window_s,
        };
        let records = session_log::records(&info, &logged);
        // Published after the log is written: a page that subscribes and then reads the log
        // misses no turn.
        let live = LiveTurn {
            site: caller.site.clone(),
            session_id: info.id.clone(),
            records: records
                .iter()
                .filter_map(|r| serde_json::to_value(r).ok())
                .collect(),
        };
        if let Some(dir) = log_dir {
            let id = info.id.clone();
            let written =
                tokio::task::spawn_blocking(move || session_log::append(&dir, &id, &records)).await;
            match written {
                Ok(Ok(appended)) => {
                    state
                        .usage
                        .add(&caller.site, appended.new_file, appended.bytes);
                }
                Ok(Err(error)) => {
                    tracing::error!(%error, session = %info.id, "cannot write the session log")
                }
                Err(error) => tracing::error!(%error, "session log task failed"),
            }
        }
        state.live.publish(live);
        info.store(&mut dialogue_state);
    }

    let plan_sentence = fit_plan_sentence(
        &plan.plan_sentence,
        plan.profile_id.as_deref().or(input.turn.first_speaker()),
        &input.speakers,
    );
    Ok(TurnOutput {
        dialogue_sentence: dialogue.dialogue_sentence,
        dialogue_state,
        statistics,
        plan: plan.plan,
        plan_sentence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traits(gender: &str) -> SpeakerTraits {
        SpeakerTraits {
            gender: gender.into(),
            ..SpeakerTraits::default()
        }
    }

    #[test]
    fn a_whole_turn_leads_with_its_reply_in_two_pieces_at_least() {
        let q = SentencePiece::new("q", "Ti piace?", "anna");
        let s = SentencePiece::new("s", "Bello!", "anna");
        let empty = SentencePiece::new("s", "", GENERIC_SPEAKER);
        for (mut pieces, shaped) in [
            (vec![q.clone()], vec![empty.clone(), q.clone()]),
            (vec![s.clone(), q.clone()], vec![s.clone(), q.clone()]),
            (vec![s.clone()], vec![s.clone(), empty.clone()]),
            (vec![], vec![empty.clone(), empty.clone()]),
        ] {
            shape_as_second_answer(&mut pieces);
            assert_eq!(pieces, shaped);
        }
    }

    #[test]
    fn each_speaker_gets_the_ending_the_client_would_not_drop() {
        let speakers: BTreeMap<String, SpeakerTraits> = [
            ("anna".to_owned(), traits("f")),
            ("bruno".to_owned(), traits("m")),
            ("alex".to_owned(), traits("nb")),
        ]
        .into();
        let question = "Sei mai statə all'estero?";
        let mut pieces: Vec<SentencePiece> = ["anna", "bruno", "alex", GENERIC_SPEAKER, "stranger"]
            .iter()
            .map(|id| SentencePiece::new("q", question, *id))
            .collect();
        fit_to_speakers(&mut pieces, &speakers);
        let texts: Vec<&str> = pieces.iter().map(|p| p.1.as_str()).collect();
        assert_eq!(
            texts,
            [
                "Sei mai stata all'estero?",
                "Sei mai stato all'estero?",
                "Sei mai stato o stata all'estero?",
                "Sei mai stato o stata all'estero?",
                "Sei mai stato o stata all'estero?",
            ]
        );
        assert_eq!(pieces[4].profile_id(), GENERIC_SPEAKER);
        assert_eq!(
            both_endings("Bravə! Sei golosə?"),
            "Bravo o brava! Sei goloso o golosa?"
        );
        assert_eq!(
            fit_plan_sentence("Certo, sei bravə.", Some("alex"), &speakers),
            "Certo, sei bravo o brava."
        );
        assert_eq!(
            fit_plan_sentence("Certo, sei bravə.", Some("anna"), &speakers),
            "Certo, sei brava."
        );
    }
}
