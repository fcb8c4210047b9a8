//! `cair client`: chat with a running server from a terminal, as a Pepper would. Typed
//! lines stand in for speech, each said by a chosen speaker.
//!
//! Lines:
//! - `NAME: words` — NAME says the words (one piece; `NAME: a | OTHER: b` for several
//!   pieces in one turn); a bare line is said by the current speaker;
//! - `/register NAME GENDER` — registers a participant (`f`, `m` or `nb`), as the
//!   registration plan would;
//! - `/speakers`, `/state`, `/quit`.
//!
//! Speaking time is estimated from the words (0.4 s a word), as typed text has none.

use std::io::{BufRead, Write};

use anyhow::{Context, bail};
use dialogue_state::{GENERIC_SPEAKER, Piece, Turn};
use pepper_client::{ClientConfig, Gender, PepperClient, RobotAnswer};

/// Seconds of speech per typed word.
const SECONDS_PER_WORD: f64 = 0.4;

/// Runs a session over `input`, writing the conversation to `output`.
pub async fn run(
    config: ClientConfig,
    input: impl BufRead,
    mut output: impl Write,
) -> anyhow::Result<()> {
    let (mut client, first) = PepperClient::connect(config)
        .await
        .context("connecting to the hub")?;
    writeln!(output, "robot: {first}")?;
    let mut current: Option<String> = None;
    for line in input.lines() {
        let line = line?;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(command) = line.strip_prefix('/') {
            let words: Vec<&str> = command.split_whitespace().collect();
            match words.as_slice() {
                ["quit"] | ["exit"] => break,
                ["register", name, gender] => {
                    let gender = Gender::from_code(gender)
                        .with_context(|| format!("gender {gender:?}: use f, m or nb"))?;
                    let id = client.register_new(name, gender)?;
                    current.get_or_insert_with(|| (*name).to_owned());
                    writeln!(output, "({name} registered as {id})")?;
                }
                ["speakers"] => {
                    for s in client.speakers() {
                        writeln!(output, "({} {:?} {})", s.name, s.gender, s.profile_id)?;
                    }
                }
                ["state"] => writeln!(
                    output,
                    "{}",
                    serde_json::to_string_pretty(client.dialogue_state())?
                )?,
                _ => writeln!(
                    output,
                    "(unknown command: /{command}; try /register NAME f|m|nb, /speakers, /state, /quit)"
                )?,
            }
            continue;
        }
        let turn = match parse_turn(&client, line, &mut current) {
            Ok(turn) => turn,
            Err(error) => {
                writeln!(output, "({error:#})")?;
                continue;
            }
        };
        for piece in &turn.pieces {
            let who = client
                .speaker(&piece.profile_id)
                .map_or("someone", |s| s.name.as_str());
            writeln!(output, "{who}: {}", piece.text)?;
        }
        match client.say(&turn).await {
            Ok(answer) => show(&client, &answer, &mut output)?,
            Err(pepper_client::ClientError::SessionEnded) => {
                writeln!(output, "(the server ended the session)")?;
                break;
            }
            Err(error) => writeln!(output, "(error: {error})")?,
        }
    }
    Ok(())
}

fn show(
    client: &PepperClient,
    answer: &RobotAnswer,
    output: &mut impl Write,
) -> anyhow::Result<()> {
    if !answer.plan_sentence.is_empty() {
        writeln!(output, "robot: {}", answer.plan_sentence)?;
    }
    for item in &answer.plan {
        writeln!(
            output,
            "(robot runs #action={} {})",
            item.action, item.parameters
        )?;
        if item.action == "registration" {
            writeln!(
                output,
                "(register the new participant with /register NAME f|m|nb)"
            )?;
        }
    }
    let addressed = client
        .speaker(&answer.addressed_speaker)
        .map(|s| format!(" [to {}]", s.name))
        .unwrap_or_default();
    writeln!(output, "robot{addressed}: {}", answer.dialogue_text)?;
    Ok(())
}

/// `NAME: words | NAME: words`, or bare words by the current speaker.
fn parse_turn(
    client: &PepperClient,
    line: &str,
    current: &mut Option<String>,
) -> anyhow::Result<Turn> {
    let mut pieces = Vec::new();
    for part in line.split('|') {
        let (name, text) = match part.split_once(':') {
            Some((name, text)) => (Some(name.trim().to_owned()), text.trim()),
            None => (current.clone(), part.trim()),
        };
        let profile_id = match &name {
            Some(name) => client
                .speakers()
                .iter()
                .find(|s| s.name.eq_ignore_ascii_case(name))
                .map(|s| s.profile_id.clone())
                .with_context(|| format!("{name} is not registered: /register {name} f|m|nb"))?,
            None => GENERIC_SPEAKER.to_owned(),
        };
        if let Some(name) = name {
            *current = Some(name);
        }
        let text = normalise(text);
        if text.is_empty() {
            continue;
        }
        let seconds = text.split_whitespace().count() as f64 * SECONDS_PER_WORD;
        pieces.push(Piece::from_seconds(profile_id, text, seconds)?);
    }
    if pieces.is_empty() {
        bail!("nothing to say");
    }
    Turn { pieces }.merge_consecutive().map_err(Into::into)
}

/// What speech-to-text would give: lower case, no punctuation.
fn normalise(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '\'' {
                c.to_lowercase().next().unwrap_or(c)
            } else {
                ' '
            }
        })
        .collect::<String>()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}
