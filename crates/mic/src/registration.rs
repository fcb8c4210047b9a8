//! Port 9091: one registration per connection, as the robot client's `registration_procedure`
//! drives it. Every answer is non-empty and fits the client's `recv(256)`.

use std::sync::Arc;
use std::time::Duration;

use serde_json::json;
use tokio::net::TcpStream;

use crate::words::{Language, age_from_words, fit_answer, gender_from_words, name_from_words};
use crate::{Bridge, MicError, Slot, closed_to_make_room, command_text, read_some, send};

/// The commands the robot sends.
pub const COMMANDS: [&str; 5] = [
    "new_profile_id",
    "new_profile_name",
    "new_profile_gender",
    "new_profile_age",
    "new_profile_enrollment",
];
/// The answer to `new_profile_enrollment` once the profile holds enough speech.
pub const ENROLLMENT_COMPLETED: &str = "enrollment_completed";
/// The answer when the rounds ran out (or the audio did) before there was enough speech.
pub const ENROLLMENT_INCOMPLETE: &str = "enrollment_incomplete";
/// The answer to anything else.
pub const UNKNOWN_COMMAND: &str = "unknown_command";
/// The longest command taken.
const MAX_COMMAND_CHARS: usize = 64;
/// How long the rest of a command split across reads may take.
const REST_OF_COMMAND: Duration = Duration::from_secs(3);
/// Utterances listened to for one answer before the fallback (the original listened until it
/// heard something).
const HEARING_ATTEMPTS: usize = 3;

/// Serves one registration connection.
pub async fn serve(
    bridge: Arc<Bridge>,
    mut stream: TcpStream,
    slot: &Slot,
) -> Result<(), MicError> {
    stream.set_nodelay(true)?;
    let idle = bridge.config.registration_idle_timeout;
    let mut profile: Option<String> = None;
    loop {
        let Some(command) = slot
            .waiting_for_client(read_command(&mut stream, idle))
            .await
            .unwrap_or_else(closed_to_make_room)?
        else {
            return Ok(());
        };
        tracing::info!(command, "registration command");
        let answer = match command.as_str() {
            "new_profile_id" => {
                let id = bridge.new_profile().await?;
                profile = Some(id.clone());
                id
            }
            "new_profile_name" | "new_profile_gender" | "new_profile_age" => {
                let id = current_profile(&bridge, &mut profile).await?;
                let Some((text, heard_in)) = hear(&bridge, &command).await? else {
                    tracing::info!("registration: the audio is used up; closing the connection");
                    return Ok(());
                };
                // The answer is in the language the person spoke.
                let language = heard_in.unwrap_or(bridge.config.language.fallback());
                match command.as_str() {
                    "new_profile_name" => {
                        let fallback = match language {
                            Language::En => "User",
                            Language::It => "Utente",
                        };
                        let name =
                            fit_answer(&name_from_words(&text).unwrap_or_default(), fallback);
                        bridge.patch_profile(&id, json!({"name": name})).await?;
                        name
                    }
                    "new_profile_gender" => {
                        let gender = gender_from_words(&text);
                        bridge
                            .patch_profile(&id, json!({"gender": gender.code()}))
                            .await?;
                        gender.answer(language).to_owned()
                    }
                    _ => match age_from_words(&text) {
                        Some(age) => {
                            bridge.patch_profile(&id, json!({"age": age})).await?;
                            age.to_string()
                        }
                        None => {
                            tracing::warn!("registration: no age heard");
                            tracing::debug!(heard = %text, "registration: heard instead of an age");
                            // The client's own "not defined".
                            "nd".to_owned()
                        }
                    },
                }
            }
            "new_profile_enrollment" => {
                let id = current_profile(&bridge, &mut profile).await?;
                let e = bridge.enroll(&id).await?;
                if e.enough {
                    tracing::debug!(
                        profile_id = id,
                        speech_seconds = e.speech_seconds,
                        rounds = e.rounds,
                        "enrollment completed"
                    );
                    ENROLLMENT_COMPLETED.to_owned()
                } else {
                    tracing::warn!(
                        speech_seconds = e.speech_seconds,
                        rounds = e.rounds,
                        "enrollment incomplete: not enough speech for this profile"
                    );
                    ENROLLMENT_INCOMPLETE.to_owned()
                }
            }
            other => {
                tracing::warn!(command = other, "unknown registration command");
                UNKNOWN_COMMAND.to_owned()
            }
        };
        send(&mut stream, &fit_answer(&answer, UNKNOWN_COMMAND)).await?;
    }
}

async fn current_profile(
    bridge: &Bridge,
    profile: &mut Option<String>,
) -> Result<String, MicError> {
    match profile {
        Some(id) => Ok(id.clone()),
        None => {
            let id = bridge.new_profile().await?;
            *profile = Some(id.clone());
            Ok(id)
        }
    }
}

/// Listens until something is said (at most [`HEARING_ATTEMPTS`] utterances): the words heard
/// (`""` if none) and their language, `None` when the audio is used up.
async fn hear(bridge: &Bridge, what: &str) -> Result<Option<(String, Option<Language>)>, MicError> {
    for attempt in 1..=HEARING_ATTEMPTS {
        let Some(turn) = bridge.record_turn(None).await? else {
            return Ok(None);
        };
        let text = turn.text().trim().to_owned();
        tracing::debug!(what, attempt, heard = %text, "registration: heard");
        if !text.is_empty() {
            return Ok(Some((text, turn.language())));
        }
    }
    Ok(Some((String::new(), None)))
}

/// The next command; `None` when the client closed. A read that is the start of a command
/// waits briefly for the rest (TCP may split a send).
async fn read_command(stream: &mut TcpStream, idle: Duration) -> Result<Option<String>, MicError> {
    let Some(bytes) = tokio::time::timeout(idle, read_some(stream))
        .await
        .map_err(|_| MicError::Timeout(idle))??
    else {
        return Ok(None);
    };
    let mut raw = bytes;
    loop {
        let text = command_text(&raw)?;
        if text.chars().count() > MAX_COMMAND_CHARS {
            return Err(MicError::BadInput(format!(
                "a command of {} bytes",
                raw.len()
            )));
        }
        let partial = !text.is_empty()
            && COMMANDS
                .iter()
                .any(|c| c.len() > text.len() && c.starts_with(&text));
        if !partial {
            return Ok(Some(text));
        }
        match tokio::time::timeout(REST_OF_COMMAND, read_some(stream)).await {
            Ok(Ok(Some(more))) => raw.extend(more),
            // Closed or silent: what came is the command (answered as unknown).
            Ok(Ok(None)) | Err(_) => return Ok(Some(text)),
            Ok(Err(e)) => return Err(e),
        }
    }
}
