//! How the rules of the request files build their parameters (`params = "..."`), and what
//! the robot says when it does an action. The rules themselves, their phrases and word
//! lists are data: `ontology/plan-requests.{en,it}.toml`, read by [`super::data`].

use super::{Action, Build, Found, Language, Params, Token};

/// The parameter rule a request file names.
pub(super) fn builder(name: &str) -> Option<Build> {
    let build: Build = match name {
        "none" => none,
        "up" => up,
        "down" => down,
        "volume_level" => volume_level,
        "speed_level" => speed_level,
        "weather" => weather,
        "named" => named,
        "song" => song,
        "listen" => listen,
        "query" => query,
        "word" => word,
        "translate" => translate,
        "around" => around,
        "direction" => direction,
        "place" => place,
        "exercise" => exercise,
        _ => return None,
    };
    Some(build)
}

// ---------------------------------------------------------------------------------------
// Parameter builders.

fn p(key: &'static str, value: impl Into<String>) -> Params {
    vec![(key, value.into())]
}

fn none(_: &Found<'_>) -> Option<Params> {
    Some(Vec::new())
}

fn up(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "up"))
}

fn down(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "down"))
}

fn number(found: &Found<'_>, range: std::ops::RangeInclusive<u32>) -> Option<Params> {
    let tokens = found.tokens("n")?;
    let n: u32 = tokens.first()?.key.parse().ok()?;
    range.contains(&n).then(|| p("level", n.to_string()))
}

/// Volume in percent.
fn volume_level(found: &Found<'_>) -> Option<Params> {
    number(found, 0..=100)
}

/// Voice speed in percent of normal, the range NAOqi's text-to-speech accepts.
fn speed_level(found: &Found<'_>) -> Option<Params> {
    number(found, 50..=400)
}

fn weather(found: &Found<'_>) -> Option<Params> {
    match found.tokens("city") {
        None => Some(Vec::new()),
        Some(city) => {
            if starts_with_any(city, &found.rules.refuse.not_cities) {
                return None;
            }
            Some(p("city", super::join_raw(city)))
        }
    }
}

/// Whether the keys of `tokens` start with one of `phrases` (`_` joins words).
fn starts_with_any(tokens: &[Token], phrases: &[&str]) -> bool {
    phrases.iter().any(|phrase| {
        let words: Vec<&str> = phrase.split('_').collect();
        super::keys_start_with(tokens, &words)
    })
}

/// Whether the keys of `tokens` are exactly one of `phrases`.
fn is_any(tokens: &[Token], phrases: &[&str]) -> bool {
    phrases.iter().any(|phrase| {
        let words: Vec<&str> = phrase.split('_').collect();
        words.len() == tokens.len() && super::keys_start_with(tokens, &words)
    })
}

fn title(found: &Found<'_>, refused_prefixes: &[&str]) -> Option<Params> {
    let tokens = found.tokens("title")?;
    if is_any(tokens, &found.rules.refuse.generic_titles)
        || starts_with_any(tokens, refused_prefixes)
    {
        return None;
    }
    Some(p("title", super::join_raw(tokens)))
}

/// A title after a word that says it is one ("the song ...", "il film ...").
fn named(found: &Found<'_>) -> Option<Params> {
    title(found, &[])
}

/// A title after bare "play" / "suona" / "sing": games and instruments are refused.
fn song(found: &Found<'_>) -> Option<Params> {
    title(found, &found.rules.refuse.not_songs)
}

/// A title after "i want to hear" / "voglio sentire": talk about talk is refused.
fn listen(found: &Found<'_>) -> Option<Params> {
    title(found, &found.rules.refuse.not_music)
}

fn free_text(found: &Found<'_>, slot: &str, key: &'static str) -> Option<Params> {
    let tokens = found.tokens(slot)?;
    if starts_with_any(tokens, &found.rules.refuse.deictic) {
        return None;
    }
    Some(p(key, super::join_raw(tokens)))
}

fn query(found: &Found<'_>) -> Option<Params> {
    free_text(found, "query", "query")
}

fn word(found: &Found<'_>) -> Option<Params> {
    free_text(found, "word", "word")
}

/// `language=` (a code) first, then the free `text=`.
fn translate(found: &Found<'_>) -> Option<Params> {
    let language = found.value("lang")?;
    let text = found.text("text")?;
    Some(vec![("language", language.to_owned()), ("text", text)])
}

fn around(_: &Found<'_>) -> Option<Params> {
    Some(p("direction", "around"))
}

fn direction(found: &Found<'_>) -> Option<Params> {
    Some(p("direction", found.value("dir")?))
}

/// Whether an Italian word looks like an infinitive ("prendere", "dormire"), so "vai a
/// prendere il caffè" is an errand, not a place.
fn looks_infinitive(word: &str) -> bool {
    word.chars().count() > 4
        && ["are", "ere", "ire", "rre"]
            .iter()
            .any(|e| word.ends_with(e))
}

fn place(found: &Found<'_>) -> Option<Params> {
    let tokens = found.tokens("place")?;
    if starts_with_any(tokens, &found.rules.refuse.not_places) {
        return None;
    }
    if found.language == Language::It
        && found.value("prep") == Some("a")
        && looks_infinitive(&tokens[0].key)
    {
        return None;
    }
    Some(p("place", super::join_raw(tokens)))
}

fn exercise(found: &Found<'_>) -> Option<Params> {
    let tokens = found.tokens("name")?;
    if is_any(tokens, &found.rules.refuse.generic_exercises) {
        return None;
    }
    Some(p("name", super::join_raw(tokens)))
}

// ---------------------------------------------------------------------------------------
// What the robot says.

fn param<'a>(parameters: &'a [(&'static str, String)], key: &str) -> &'a str {
    parameters
        .iter()
        .find(|(k, _)| *k == key)
        .map_or("", |(_, v)| v.as_str())
}

fn language_name(code: &str, language: Language) -> &str {
    const NAMES: &[(&str, &str, &str)] = &[
        ("en", "English", "inglese"),
        ("it", "Italian", "italiano"),
        ("fr", "French", "francese"),
        ("es", "Spanish", "spagnolo"),
        ("de", "German", "tedesco"),
        ("ja", "Japanese", "giapponese"),
        ("zh", "Chinese", "cinese"),
        ("pt", "Portuguese", "portoghese"),
        ("ru", "Russian", "russo"),
        ("ar", "Arabic", "arabo"),
        ("hi", "Hindi", "hindi"),
        ("nl", "Dutch", "olandese"),
        ("el", "Greek", "greco"),
        ("ko", "Korean", "coreano"),
        ("tr", "Turkish", "turco"),
        ("pl", "Polish", "polacco"),
        ("sv", "Swedish", "svedese"),
    ];
    NAMES
        .iter()
        .find(|(c, _, _)| *c == code)
        .map_or(code, |(_, en, it)| match language {
            Language::En => en,
            Language::It => it,
        })
}

fn direction_words(direction: &str, language: Language) -> &'static str {
    match (language, direction) {
        (Language::En, "forward") => "forward",
        (Language::En, "backward") => "back",
        (Language::En, "left") => "to the left",
        (Language::En, "right") => "to the right",
        (Language::It, "forward") => "in avanti",
        (Language::It, "backward") => "indietro",
        (Language::It, "left") => "a sinistra",
        (Language::It, "right") => "a destra",
        _ => "",
    }
}

/// The `plan_sentence` for a recognised request.
pub(super) fn sentence(
    action: Action,
    language: Language,
    parameters: &[(&'static str, String)],
) -> String {
    use Action::*;
    use Language::{En, It};
    let get = |key| param(parameters, key);
    match (action, language) {
        (Volume, En) => match get("level") {
            "up" => "Sure, I'm turning the volume up.".to_owned(),
            "down" => "Sure, I'm turning the volume down.".to_owned(),
            n => format!("Sure, I'm setting the volume to {n}."),
        },
        (Volume, It) => match get("level") {
            "up" => "Certo, alzo il volume.".to_owned(),
            "down" => "Certo, abbasso il volume.".to_owned(),
            n => format!("Certo, imposto il volume a {n}."),
        },
        (VoiceSpeed, En) => match get("level") {
            "up" => "Sure, I'll speak faster.".to_owned(),
            "down" => "Sure, I'll speak more slowly.".to_owned(),
            n => format!("Sure, I'm setting my voice speed to {n}."),
        },
        (VoiceSpeed, It) => match get("level") {
            "up" => "Certo, parlerò più velocemente.".to_owned(),
            "down" => "Certo, parlerò più lentamente.".to_owned(),
            n => format!("Certo, imposto la velocità della mia voce a {n}."),
        },
        (Hello, En) => "Sure, hello everyone!".to_owned(),
        (Hello, It) => "Certo, ciao a tutti!".to_owned(),
        (Namaste, En) => "Sure: namaste!".to_owned(),
        (Namaste, It) => "Certo: namaste!".to_owned(),
        (Konnichiwa, En) => "Sure: konnichiwa!".to_owned(),
        (Konnichiwa, It) => "Certo: konnichiwa!".to_owned(),
        (Time, En) => "Let me check the time.".to_owned(),
        (Time, It) => "Vediamo che ore sono.".to_owned(),
        (Date, En) => "Let me check today's date.".to_owned(),
        (Date, It) => "Vediamo che giorno è oggi.".to_owned(),
        (Weather, En) => match get("city") {
            "" => "Let me check the weather.".to_owned(),
            city => format!("Let me check the weather in {city}."),
        },
        (Weather, It) => match get("city") {
            "" => "Vediamo che tempo fa.".to_owned(),
            city => format!("Vediamo che tempo fa a {city}."),
        },
        (PlaySong, En) => format!("Sure, I'm playing {}.", get("title")),
        (PlaySong, It) => format!("Certo, metto {}.", get("title")),
        (PlayKaraoke, En) => format!("Sure, let's sing {} together.", get("title")),
        (PlayKaraoke, It) => format!("Certo, cantiamo insieme {}.", get("title")),
        (WikiSearch, En) => format!("Let me look up {} on Wikipedia.", get("query")),
        (WikiSearch, It) => format!("Cerco {} su Wikipedia.", get("query")),
        (Translate, En) => format!(
            "Let me translate {} into {}.",
            get("text"),
            language_name(get("language"), En)
        ),
        (Translate, It) => format!(
            "Traduco {} in {}.",
            get("text"),
            language_name(get("language"), It)
        ),
        (Dictionary, En) => format!("Let me look up the meaning of {}.", get("word")),
        (Dictionary, It) => format!("Cerco il significato di {}.", get("word")),
        (Move, En) => format!(
            "Sure, I'm moving {}.",
            direction_words(get("direction"), En)
        ),
        (Move, It) => format!(
            "Certo, mi sposto {}.",
            direction_words(get("direction"), It)
        ),
        (Go, En) => match get("direction") {
            "around" => "Sure, I'm turning around.".to_owned(),
            "left" => "Sure, I'm turning left.".to_owned(),
            "right" => "Sure, I'm turning right.".to_owned(),
            d => format!("Sure, I'm going {}.", direction_words(d, En)),
        },
        (Go, It) => match get("direction") {
            "around" => "Certo, mi giro.".to_owned(),
            d => format!("Certo, vado {}.", direction_words(d, It)),
        },
        (LearnPlace, En) => format!("Sure, I'll remember this place as {}.", get("place")),
        (LearnPlace, It) => format!("Certo, memorizzo questo posto come {}.", get("place")),
        (SetPosition, En) => format!("Sure, I'm setting my position to {}.", get("place")),
        (SetPosition, It) => format!("Certo, imposto la mia posizione su {}.", get("place")),
        (GoTo, En) => format!("Sure, I'm going to {}.", get("place")),
        (GoTo, It) => format!("Certo, raggiungo il posto {}.", get("place")),
        (Rest, En) => "Sure, I'll take a rest.".to_owned(),
        (Rest, It) => "Certo, mi riposo un po'.".to_owned(),
        (WakeUp, En) => "Here I am, I'm awake!".to_owned(),
        (WakeUp, It) => "Eccomi, sono sveglio!".to_owned(),
        (ForgetMap, En) => "Sure, I'm forgetting the map.".to_owned(),
        (ForgetMap, It) => "Certo, dimentico la mappa.".to_owned(),
        (Hug, En) => "Sure, come here for a hug.".to_owned(),
        (Hug, It) => "Certo, vieni qui che ti abbraccio.".to_owned(),
        (Handshake, En) => "Sure, let's shake hands.".to_owned(),
        (Handshake, It) => "Certo, stringiamoci la mano.".to_owned(),
        (Privacy, En) => "Here is how I handle your privacy.".to_owned(),
        (Privacy, It) => "Ecco come tratto la tua privacy.".to_owned(),
        (FollowMe, En) => "Sure, I'll follow you.".to_owned(),
        (FollowMe, It) => "Certo, ti seguo.".to_owned(),
        (PlayMovie, En) => format!("Sure, I'm playing the movie {}.", get("title")),
        (PlayMovie, It) => format!("Certo, metto il film {}.", get("title")),
        (ShowInstructions, En) => "Sure, here are the instructions.".to_owned(),
        (ShowInstructions, It) => "Certo, ecco le istruzioni.".to_owned(),
        (ShowExercise, En) => format!("Sure, here is the exercise {}.", get("name")),
        (ShowExercise, It) => format!("Certo, ecco l'esercizio {}.", get("name")),
        (Registration, En) => "Sure, let's register you.".to_owned(),
        (Registration, It) => "Certo, procediamo con la registrazione.".to_owned(),
    }
}
