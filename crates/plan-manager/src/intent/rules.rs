//! How the rules of the request files build their parameters (`params = "..."`), and what
//! the robot says when it does an action. The rules themselves, their phrases and word
//! lists are data: `ontology/plan-requests.{en,it}.toml`, read by [`super::data`].

use super::{Action, Build, Found, Language, Params, Token};

/// The parameter rule a request file names.
pub(super) fn builder(name: &str) -> Option<Build> {
    let build: Build = match name {
        "none" => none,
        "louder" => louder,
        "quieter" => quieter,
        "faster" => faster,
        "slower" => slower,
        "volume_level" => volume_level,
        "speed_level" => speed_level,
        "weather" => weather,
        "named" => named,
        "song" => song,
        "listen" => listen,
        "query" => query,
        "word" => word,
        "translate" => translate,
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

// The levels are the words the robot's `utility/volume` and `utility/voice_speed` behaviours
// accept (they take no numbers): a step (`louder`, `quieter`; `faster`, `slower`) or a
// setting (`high`, `normal`, `low`).

fn louder(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "louder"))
}

fn quieter(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "quieter"))
}

fn faster(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "faster"))
}

fn slower(_: &Found<'_>) -> Option<Params> {
    Some(p("level", "slower"))
}

fn number(found: &Found<'_>, range: std::ops::RangeInclusive<u32>) -> Option<u32> {
    let tokens = found.tokens("n")?;
    let n: u32 = tokens.first()?.key.parse().ok()?;
    range.contains(&n).then_some(n)
}

/// Volume in percent, as the nearest of the behaviour's settings (high 100, normal 60, low 45).
fn volume_level(found: &Found<'_>) -> Option<Params> {
    let level = match number(found, 0..=100)? {
        80.. => "high",
        53..80 => "normal",
        _ => "low",
    };
    Some(p("level", level))
}

/// Voice speed in percent of normal (NAOqi's range 50-400), as the behaviour's settings.
fn speed_level(found: &Found<'_>) -> Option<Params> {
    let level = match number(found, 50..=400)? {
        101.. => "high",
        100 => "normal",
        _ => "low",
    };
    Some(p("level", level))
}

/// The city is required: the client reads `city=` for every weather plan (and raises without
/// it), and its behaviour knows no default city, so a request naming none is no plan.
fn weather(found: &Found<'_>) -> Option<Params> {
    let city = found.tokens("city")?;
    if starts_with_any(city, &found.rules.refuse.not_cities) {
        return None;
    }
    Some(p("city", super::join_raw(city)))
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
    free_text(found, "query", "what")
}

fn word(found: &Found<'_>) -> Option<Params> {
    free_text(found, "word", "what")
}

/// `language=` first (one word: the client reads `language=(\w+)`; its translator wants the
/// language's English name), then the free `what=`.
fn translate(found: &Found<'_>) -> Option<Params> {
    let code = found.value("lang")?;
    let name = LANGUAGES.iter().find(|(c, _, _)| *c == code)?.1;
    let text = found.text("text")?;
    Some(vec![("language", name.to_lowercase()), ("what", text)])
}

/// `forward`, `back`, `left` or `right`: the words the robot's move and go behaviours know.
fn direction(found: &Found<'_>) -> Option<Params> {
    Some(p("where", found.value("dir")?))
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
    Some(p("where", super::join_raw(tokens)))
}

fn exercise(found: &Found<'_>) -> Option<Params> {
    let tokens = found.tokens("name")?;
    if is_any(tokens, &found.rules.refuse.generic_exercises) {
        return None;
    }
    Some(p("what", super::join_raw(tokens)))
}

// ---------------------------------------------------------------------------------------
// What the robot says.

fn param<'a>(parameters: &'a [(&'static str, String)], key: &str) -> &'a str {
    parameters
        .iter()
        .find(|(k, _)| *k == key)
        .map_or("", |(_, v)| v.as_str())
}

/// The languages a translation may be asked into: code (the request files' vocabulary), English
/// name, Italian name.
const LANGUAGES: &[(&str, &str, &str)] = &[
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

/// A language's name in `language`, from its English name in lower case (the plan's value).
fn language_name(english: &str, language: Language) -> &str {
    LANGUAGES
        .iter()
        .find(|(_, en, _)| en.eq_ignore_ascii_case(english))
        .map_or(english, |(_, en, it)| match language {
            Language::En => en,
            Language::It => it,
        })
}

fn direction_words(direction: &str, language: Language) -> &'static str {
    match (language, direction) {
        (Language::En, "forward") => "forward",
        (Language::En, "back") => "back",
        (Language::En, "left") => "to the left",
        (Language::En, "right") => "to the right",
        (Language::It, "forward") => "in avanti",
        (Language::It, "back") => "indietro",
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
            "louder" => "Sure, I'm turning the volume up.".to_owned(),
            "quieter" => "Sure, I'm turning the volume down.".to_owned(),
            level => format!("Sure, I'm setting the volume to {level}."),
        },
        (Volume, It) => match get("level") {
            "louder" => "Certo, alzo il volume.".to_owned(),
            "quieter" => "Certo, abbasso il volume.".to_owned(),
            "high" => "Certo, imposto il volume alto.".to_owned(),
            "low" => "Certo, imposto il volume basso.".to_owned(),
            _ => "Certo, imposto il volume normale.".to_owned(),
        },
        (VoiceSpeed, En) => match get("level") {
            "faster" => "Sure, I'll speak faster.".to_owned(),
            "slower" => "Sure, I'll speak more slowly.".to_owned(),
            level => format!("Sure, I'm setting my voice speed to {level}."),
        },
        (VoiceSpeed, It) => match get("level") {
            "faster" => "Certo, parlerò più velocemente.".to_owned(),
            "slower" => "Certo, parlerò più lentamente.".to_owned(),
            "high" => "Certo, imposto la velocità della mia voce alta.".to_owned(),
            "low" => "Certo, imposto la velocità della mia voce bassa.".to_owned(),
            _ => "Certo, imposto la velocità della mia voce normale.".to_owned(),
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
        (Weather, En) => format!("Let me check the weather in {}.", get("city")),
        (Weather, It) => format!("Vediamo che tempo fa a {}.", get("city")),
        (PlaySong, En) => format!("Sure, I'm playing {}.", get("title")),
        (PlaySong, It) => format!("Certo, metto {}.", get("title")),
        (PlayKaraoke, En) => format!("Sure, let's sing {} together.", get("title")),
        (PlayKaraoke, It) => format!("Certo, cantiamo insieme {}.", get("title")),
        (WikiSearch, En) => format!("Let me look up {} on Wikipedia.", get("what")),
        (WikiSearch, It) => format!("Cerco {} su Wikipedia.", get("what")),
        (Translate, En) => format!(
            "Let me translate {} into {}.",
            get("what"),
            language_name(get("language"), En)
        ),
        (Translate, It) => format!(
            "Traduco {} in {}.",
            get("what"),
            language_name(get("language"), It)
        ),
        (Dictionary, En) => format!("Let me look up the meaning of {}.", get("what")),
        (Dictionary, It) => format!("Cerco il significato di {}.", get("what")),
        (Move, En) => format!("Sure, I'm moving {}.", direction_words(get("where"), En)),
        (Move, It) => format!("Certo, mi sposto {}.", direction_words(get("where"), It)),
        (Go, En) => format!("Sure, I'm going {}.", direction_words(get("where"), En)),
        (Go, It) => format!("Certo, vado {}.", direction_words(get("where"), It)),
        (LearnPlace, En) => format!("Sure, I'll remember this place as {}.", get("where")),
        (LearnPlace, It) => format!("Certo, memorizzo questo posto come {}.", get("where")),
        (SetPosition, En) => format!("Sure, I'm setting my position to {}.", get("where")),
        (SetPosition, It) => format!("Certo, imposto la mia posizione su {}.", get("where")),
        (GoTo, En) => format!("Sure, I'm going to {}.", get("where")),
        (GoTo, It) => format!("Certo, raggiungo il posto {}.", get("where")),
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
        (ShowExercise, En) => format!("Sure, here is the exercise {}.", get("what")),
        (ShowExercise, It) => format!("Certo, ecco l'esercizio {}.", get("what")),
        (Registration, En) => "Sure, let's register you.".to_owned(),
        (Registration, It) => "Certo, procediamo con la registrazione.".to_owned(),
    }
}
