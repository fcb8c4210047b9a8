//! The rule tables: which sentences ask for which action, per language, and what the
//! robot says when it does it. Pattern syntax: see [`super::pattern`].
//!
//! Order matters: the first rule that matches wins, so specific rules come before
//! general ones (karaoke and movie before song; directions before places; "go to
//! sleep" before "go to {place}").

use super::pattern::{Pattern, PatternError, Vocabulary};
use super::{Action, Build, Found, Language, Params, Token};

// ---------------------------------------------------------------------------------------
// Fillers around the request.

type Phrases = &'static [&'static [&'static str]];

/// Words stripped from the start and the end of an utterance before matching: addressing
/// the robot and asking politely do not change what is asked.
pub(super) fn fillers(language: Language) -> (Phrases, Phrases) {
    match language {
        Language::English => (EN_LEADING, EN_TRAILING),
        Language::Italian => (IT_LEADING, IT_TRAILING),
    }
}

const EN_LEADING: Phrases = &[
    &["i", "would", "like", "you", "to"],
    &["id", "like", "you", "to"],
    &["i", "want", "you", "to"],
    &["i", "need", "you", "to"],
    &["go", "ahead", "and"],
    &["can", "you"],
    &["could", "you"],
    &["would", "you"],
    &["will", "you"],
    &["can", "u"],
    &["hey", "there"],
    &["ok"],
    &["okay"],
    &["hey"],
    &["hi"],
    &["hello"],
    &["oh"],
    &["pepper"],
    &["robot"],
    &["please"],
    &["kindly"],
    &["just"],
    &["so"],
    &["well"],
    &["now"],
    &["and"],
    &["then"],
];

const EN_TRAILING: Phrases = &[
    &["if", "you", "can"],
    &["if", "you", "please"],
    &["a", "little", "bit"],
    &["a", "little"],
    &["a", "bit"],
    &["thank", "you"],
    &["for", "me"],
    &["for", "us"],
    &["thanks"],
    &["please"],
    &["pepper"],
    &["robot"],
];

const IT_LEADING: Phrases = &[
    &["ti", "prego", "di"],
    &["ti", "prego"],
    &["per", "favore"],
    &["per", "piacere"],
    &["per", "cortesia"],
    &["riesci", "a"],
    &["mi", "puoi"],
    &["ci", "puoi"],
    &["mi", "potresti"],
    &["ci", "potresti"],
    &["puoi"],
    &["potresti"],
    &["vuoi"],
    &["ok"],
    &["okay"],
    &["ehi"],
    &["hey"],
    &["ciao"],
    &["senti"],
    &["scusa"],
    &["pepper"],
    &["robot"],
    &["dai"],
    &["allora"],
    &["ora"],
    &["adesso"],
    &["poi"],
    &["e"],
];

const IT_TRAILING: Phrases = &[
    &["se", "puoi"],
    &["per", "favore"],
    &["per", "piacere"],
    &["per", "cortesia"],
    &["un", "pochino"],
    &["un", "poco"],
    &["un", "po"],
    &["per", "me"],
    &["per", "noi"],
    &["grazie"],
    &["pepper"],
    &["robot"],
    &["dai"],
];

// ---------------------------------------------------------------------------------------
// Groups and vocabularies.

fn group(language: Language, name: &str) -> Option<&'static str> {
    let found = match (language, name) {
        (Language::English, "want") => {
            "i_want_to|i_would_like_to|id_like_to|i_wanna|i_wish_to|i_need_to|i_would_love_to|id_love_to|we_want_to|we_would_like_to"
        }
        (Language::English, "tellme") => {
            "tell_me|tell_us|do_you_know|let_me_know|check|i_want_to_know|id_like_to_know|i_would_like_to_know"
        }
        (Language::English, "whatis") => "what_is|whats",
        (Language::English, "showme") => {
            "show_me|show_us|show|give_me|give_us|teach_me|teach_us|display"
        }
        (Language::English, "bit") => "a_bit|a_little|a_little_bit|much|a_lot|slightly",
        (Language::English, "when") => {
            "today|tomorrow|tonight|this_week|this_weekend|now|right_now|outside|this_afternoon|this_evening|this_morning"
        }
        (Language::English, "vol") => "the_volume|your_volume|volume|the_sound|the_audio",
        (Language::English, "speed") => {
            "your_voice_speed|the_voice_speed|voice_speed|your_speech_speed|the_speech_speed|speech_speed|your_speaking_speed|speaking_speed|the_speaking_speed|your_speech_rate|speech_rate|the_speed_of_your_voice|the_speed_of_your_speech|your_talking_speed"
        }
        (Language::Italian, "want") => {
            "voglio|vorrei|desidero|mi_piacerebbe|ho_voglia_di|vogliamo|vorremmo"
        }
        (Language::Italian, "tellme") => {
            "dimmi|dicci|dirmi|dirci|mi_dici|ci_dici|sai|sapete|sapresti|sai_dirmi|sapresti_dirmi|mi_sai_dire|ci_sai_dire|vorrei_sapere|voglio_sapere|controlla|guarda"
        }
        (Language::Italian, "showme") => {
            "mostrami|mostraci|mostrare|mostrarmi|mostrarci|fammi_vedere|facci_vedere|farmi_vedere|farci_vedere|dammi|dacci|darmi"
        }
        (Language::Italian, "bit") => "un_po|un_poco|un_pochino|ancora|di_piu|molto",
        (Language::Italian, "when") => {
            "oggi|domani|stasera|stanotte|domattina|questa_settimana|nel_weekend|fuori|qui|qua|adesso|ora|in_questo_momento|oggi_pomeriggio|questo_pomeriggio"
        }
        (Language::Italian, "incity") => "a|ad|in|per|su|sul|sulla|nel|nella|dalle_parti_di",
        (Language::Italian, "speed") => {
            "la_velocita_della_voce|la_velocita_della_tua_voce|la_velocita_di_voce|la_velocita_della_parlata|la_velocita_del_parlato|la_velocita"
        }
        _ => return None,
    };
    Some(found)
}

const EN_DIRECTIONS: Vocabulary = &[
    ("forward", "forward"),
    ("forwards", "forward"),
    ("straight_ahead", "forward"),
    ("straight_on", "forward"),
    ("straight", "forward"),
    ("back", "backward"),
    ("backward", "backward"),
    ("backwards", "backward"),
    ("left", "left"),
    ("to_the_left", "left"),
    ("to_your_left", "left"),
    ("on_the_left", "left"),
    ("right", "right"),
    ("to_the_right", "right"),
    ("to_your_right", "right"),
    ("on_the_right", "right"),
];

const EN_TURNS: Vocabulary = &[
    ("left", "left"),
    ("to_the_left", "left"),
    ("to_your_left", "left"),
    ("right", "right"),
    ("to_the_right", "right"),
    ("to_your_right", "right"),
    ("around", "around"),
    ("round", "around"),
];

// No bare `avanti`: "vai avanti" means "go on (talking)" as often as "walk forward".
const IT_DIRECTIONS: Vocabulary = &[
    ("in_avanti", "forward"),
    ("avanti_dritto", "forward"),
    ("dritto", "forward"),
    ("diritto", "forward"),
    ("indietro", "backward"),
    ("all_indietro", "backward"),
    ("a_sinistra", "left"),
    ("verso_sinistra", "left"),
    ("sulla_sinistra", "left"),
    ("sinistra", "left"),
    ("a_destra", "right"),
    ("verso_destra", "right"),
    ("sulla_destra", "right"),
    ("destra", "right"),
];

const IT_TURNS: Vocabulary = &[
    ("a_sinistra", "left"),
    ("verso_sinistra", "left"),
    ("sinistra", "left"),
    ("a_destra", "right"),
    ("verso_destra", "right"),
    ("destra", "right"),
    ("indietro", "around"),
    ("dall_altra_parte", "around"),
    ("su_te_stesso", "around"),
];

/// Target languages of `translate`, as ISO 639-1 codes (single words, so `key=(\w+)`
/// reads them whole).
const EN_LANGUAGES: Vocabulary = &[
    ("english", "en"),
    ("italian", "it"),
    ("french", "fr"),
    ("spanish", "es"),
    ("german", "de"),
    ("japanese", "ja"),
    ("chinese", "zh"),
    ("mandarin", "zh"),
    ("portuguese", "pt"),
    ("russian", "ru"),
    ("arabic", "ar"),
    ("hindi", "hi"),
    ("dutch", "nl"),
    ("greek", "el"),
    ("korean", "ko"),
    ("turkish", "tr"),
    ("polish", "pl"),
    ("swedish", "sv"),
];

const IT_LANGUAGES: Vocabulary = &[
    ("inglese", "en"),
    ("italiano", "it"),
    ("francese", "fr"),
    ("spagnolo", "es"),
    ("tedesco", "de"),
    ("giapponese", "ja"),
    ("cinese", "zh"),
    ("portoghese", "pt"),
    ("russo", "ru"),
    ("arabo", "ar"),
    ("hindi", "hi"),
    ("olandese", "nl"),
    ("greco", "el"),
    ("coreano", "ko"),
    ("turco", "tr"),
    ("polacco", "pl"),
    ("svedese", "sv"),
];

/// Italian prepositions before a place; `a`/`ad` can also start an infinitive ("vai a
/// prendere"), which [`place`] refuses.
const IT_PLACE_PREPOSITIONS: Vocabulary = &[
    ("fino_alla", "fino"),
    ("fino_al", "fino"),
    ("fino_a", "fino"),
    ("verso_il", "verso"),
    ("verso_la", "verso"),
    ("verso_l", "verso"),
    ("verso", "verso"),
    ("ad", "a"),
    ("a", "a"),
    ("in", "in"),
    ("al", "al"),
    ("allo", "al"),
    ("alla", "al"),
    ("all", "al"),
    ("ai", "al"),
    ("agli", "al"),
    ("alle", "al"),
    ("nel", "in"),
    ("nello", "in"),
    ("nella", "in"),
    ("nell", "in"),
    ("nei", "in"),
    ("negli", "in"),
    ("nelle", "in"),
    ("dal", "da"),
    ("dalla", "da"),
    ("da", "da"),
];

fn vocabulary(language: Language, kind: &str) -> Option<Vocabulary> {
    match (language, kind) {
        (Language::English, "direction") => Some(EN_DIRECTIONS),
        (Language::English, "turn") => Some(EN_TURNS),
        (Language::English, "language") => Some(EN_LANGUAGES),
        (Language::Italian, "direction") => Some(IT_DIRECTIONS),
        (Language::Italian, "turn") => Some(IT_TURNS),
        (Language::Italian, "language") => Some(IT_LANGUAGES),
        (Language::Italian, "prep") => Some(IT_PLACE_PREPOSITIONS),
        _ => None,
    }
}

/// Words of time that may end a request ("what time is it now", "wake up now"). They are
/// not stripped as fillers, because they also end titles ("play don't stop me now"):
/// they are an optional end of the patterns that have no free text instead.
fn tail(language: Language) -> &'static str {
    match language {
        Language::English => "now|right_now|again",
        Language::Italian => "ora|adesso|subito|ancora",
    }
}

pub(super) fn compile(source: &'static str, language: Language) -> Result<Pattern, PatternError> {
    let mut pattern = Pattern::compile(
        source,
        |name| group(language, name),
        |kind| vocabulary(language, kind),
    )?;
    if !pattern.has_free_text() {
        pattern.push_optional(tail(language));
    }
    Ok(pattern)
}

// ---------------------------------------------------------------------------------------
// Parameter builders.

/// Articles, determiners and prepositions: a free-text slot made only of them is empty.
pub(super) fn function_words(language: Language) -> &'static [&'static str] {
    match language {
        Language::English => &[
            "a", "an", "the", "some", "my", "your", "our", "his", "her", "their", "this", "that",
            "of", "to", "in", "on", "at", "for", "with", "and", "by", "from",
        ],
        Language::Italian => &[
            "il", "lo", "la", "l", "i", "gli", "le", "un", "uno", "una", "di", "a", "ad", "da",
            "in", "con", "su", "per", "tra", "fra", "del", "della", "dello", "dei", "degli",
            "delle", "al", "allo", "alla", "ai", "agli", "alle", "e", "mio", "mia", "tuo", "tua",
            "questo", "questa",
        ],
    }
}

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

/// What follows "the weather in" when it is a time, not a place.
const EN_NOT_CITIES: &[&str] = &[
    "here",
    "there",
    "outside",
    "summer",
    "winter",
    "spring",
    "autumn",
    "fall",
    "general",
    "the_summer",
    "the_winter",
    "the_spring",
    "the_autumn",
    "the_fall",
    "the_morning",
    "the_evening",
    "the_afternoon",
    "the_past",
    "the_future",
    "january",
    "february",
    "march",
    "april",
    "may",
    "june",
    "july",
    "august",
    "september",
    "october",
    "november",
    "december",
    "your_country",
    "your_city",
    "my_dreams",
];

const IT_NOT_CITIES: &[&str] = &[
    "qui",
    "qua",
    "li",
    "la",
    "fuori",
    "casa",
    "estate",
    "inverno",
    "primavera",
    "autunno",
    "genere",
    "generale",
    "solito",
    "questo_periodo",
    "quel_periodo",
    "gennaio",
    "febbraio",
    "marzo",
    "aprile",
    "maggio",
    "giugno",
    "luglio",
    "agosto",
    "settembre",
    "ottobre",
    "novembre",
    "dicembre",
    "vacanza",
];

fn weather(found: &Found<'_>) -> Option<Params> {
    match found.tokens("city") {
        None => Some(Vec::new()),
        Some(city) => {
            let refused = match found.language {
                Language::English => EN_NOT_CITIES,
                Language::Italian => IT_NOT_CITIES,
            };
            if starts_with_any(city, refused) {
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

/// Titles that name no song, movie or exercise in particular.
const EN_GENERIC: &[&str] = &[
    "song",
    "a_song",
    "some_song",
    "songs",
    "some_songs",
    "a_few_songs",
    "music",
    "some_music",
    "a_tune",
    "some_tunes",
    "something",
    "anything",
    "it",
    "that",
    "this",
    "again",
    "it_again",
    "that_again",
    "this_song",
    "that_song",
    "the_song",
    "the_music",
    "me_a_song",
    "us_a_song",
    "more",
    "some_more",
    "a_movie",
    "a_film",
    "the_movie",
    "the_film",
    "a_video",
    "movie",
    "film",
    "video",
    "one",
    "another_one",
    "something_else",
    "a_song_together",
    "along",
    "together",
];

const IT_GENERIC: &[&str] = &[
    "canzone",
    "una_canzone",
    "la_canzone",
    "canzoni",
    "delle_canzoni",
    "qualche_canzone",
    "musica",
    "la_musica",
    "un_po_di_musica",
    "della_musica",
    "qualcosa",
    "qualcos_altro",
    "un_brano",
    "il_brano",
    "un_pezzo",
    "questo",
    "questa",
    "quello",
    "quella",
    "ancora",
    "di_nuovo",
    "un_film",
    "il_film",
    "film",
    "un_video",
    "il_video",
    "video",
    "una_canzone_insieme",
    "insieme",
];

/// What follows "play" when it is not a song: games, sports, instruments, roles.
const EN_NOT_SONGS: &[&str] = &[
    "football",
    "soccer",
    "tennis",
    "basketball",
    "baseball",
    "volleyball",
    "golf",
    "hockey",
    "rugby",
    "cricket",
    "chess",
    "checkers",
    "cards",
    "card",
    "poker",
    "bingo",
    "a_game",
    "the_game",
    "games",
    "game",
    "some_games",
    "a_match",
    "with",
    "together",
    "outside",
    "inside",
    "hide_and_seek",
    "hide",
    "tag",
    "video_games",
    "videogames",
    "videogame",
    "sport",
    "sports",
    "a_sport",
    "piano",
    "the_piano",
    "guitar",
    "the_guitar",
    "drums",
    "the_drums",
    "violin",
    "the_violin",
    "an_instrument",
    "the_role",
    "a_role",
    "a_part",
    "dead",
    "nice",
    "fair",
    "catch",
    "ball",
    "a_trick",
    "tricks",
    "a_joke",
    "jokes",
    "a_prank",
    "pranks",
    "by_ear",
    "around",
    "it_safe",
    "it_cool",
    "online",
    "on",
    "at",
    "in",
    "for",
    "against",
    "dumb",
    "hard",
    "the_fool",
    "lego",
    "dolls",
    "board_games",
    "a_board_game",
    "rock_paper_scissors",
    "pretend",
    "house",
    "the_lottery",
    "lottery",
    "truth_or_dare",
    "twenty_questions",
    "a_quiz",
    "quiz",
    "trivia",
];

/// What follows "suona" when it is not a song: instruments, bells, horns.
const IT_NOT_SONGS: &[&str] = &[
    "la_chitarra",
    "chitarra",
    "il_piano",
    "il_pianoforte",
    "piano",
    "pianoforte",
    "la_batteria",
    "batteria",
    "il_violino",
    "violino",
    "la_tromba",
    "tromba",
    "il_flauto",
    "flauto",
    "uno_strumento",
    "il_campanello",
    "campanello",
    "il_clacson",
    "clacson",
    "la_campana",
    "le_campane",
    "il_basso",
    "la_fisarmonica",
    "il_sassofono",
    "il_sax",
];

/// What follows "i want to hear" when it is not music.
const EN_NOT_MUSIC: &[&str] = &[
    "about",
    "from",
    "more",
    "what",
    "how",
    "why",
    "who",
    "when",
    "where",
    "you",
    "your",
    "the_news",
    "news",
    "a_story",
    "stories",
    "a_joke",
    "jokes",
    "the_answer",
    "the_truth",
    "that",
    "it",
    "everything",
    "everyone",
    "him",
    "her",
    "them",
    "us",
    "me",
    "myself",
    "yourself",
    "the_rest",
    "the_end",
];

const IT_NOT_MUSIC: &[&str] = &[
    "cosa",
    "come",
    "che",
    "di",
    "da",
    "perche",
    "quando",
    "dove",
    "chi",
    "te",
    "voi",
    "lui",
    "lei",
    "loro",
    "tutto",
    "tutti",
    "la_tua",
    "il_tuo",
    "le_tue",
    "i_tuoi",
    "le_notizie",
    "notizie",
    "il_telegiornale",
    "una_storia",
    "storie",
    "una_barzelletta",
    "barzellette",
    "un_racconto",
    "la_risposta",
    "la_verita",
    "parlare",
    "questo",
    "quello",
    "il_resto",
    "la_fine",
    "me",
    "noi",
];

fn title(found: &Found<'_>, refused_prefixes: &[&str]) -> Option<Params> {
    let tokens = found.tokens("title")?;
    let generic = match found.language {
        Language::English => EN_GENERIC,
        Language::Italian => IT_GENERIC,
    };
    if is_any(tokens, generic) || starts_with_any(tokens, refused_prefixes) {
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
    match found.language {
        Language::English => title(found, EN_NOT_SONGS),
        Language::Italian => title(found, IT_NOT_SONGS),
    }
}

/// A title after "i want to hear" / "voglio sentire": talk about talk is refused.
fn listen(found: &Found<'_>) -> Option<Params> {
    match found.language {
        Language::English => title(found, EN_NOT_MUSIC),
        Language::Italian => title(found, IT_NOT_MUSIC),
    }
}

/// Words that refer back to the conversation, never a search term or a dictionary word.
const EN_DEICTIC: &[&str] = &[
    "it", "that", "this", "these", "those", "he", "she", "they", "we", "you", "i", "them", "him",
    "her", "us", "me", "my", "your", "his", "our", "their", "what", "which", "so",
];

const IT_DEICTIC: &[&str] = &[
    "questo", "questa", "quello", "quella", "questi", "quelle", "quelli", "cio", "lui", "lei",
    "tu", "io", "noi", "voi", "loro", "il_tuo", "la_tua", "il_mio", "la_mia", "tuo", "tua", "mio",
    "mia", "che", "cosa", "per_te", "per_voi", "per_me", "per_noi", "per_lui", "per_lei", "essere",
    "avere",
];

fn free_text(found: &Found<'_>, slot: &str, key: &'static str) -> Option<Params> {
    let tokens = found.tokens(slot)?;
    let deictic = match found.language {
        Language::English => EN_DEICTIC,
        Language::Italian => IT_DEICTIC,
    };
    if starts_with_any(tokens, deictic) {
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

/// What follows "go to" when it is an errand or an idiom, not a place.
const EN_NOT_PLACES: &[&str] = &[
    "hell",
    "sleep",
    "bed",
    "get",
    "see",
    "eat",
    "buy",
    "take",
    "fetch",
    "pick",
    "find",
    "play",
    "work",
    "school",
    "visit",
    "meet",
    "sit",
    "do",
    "have",
    "make",
    "bring",
    "check",
    "talk",
    "speak",
    "stand",
    "the_point",
    "waste",
    "pieces",
    "war",
    "court",
    "jail",
    "prison",
    "church",
    "it",
    "that",
    "this",
    "them",
    "him",
    "her",
    "me",
    "you",
];

const IT_NOT_PLACES: &[&str] = &[
    "quel_paese",
    "letto",
    "nanna",
    "fare",
    "scuola",
    "lavoro",
    "lavorare",
    "questo",
    "quello",
    "lui",
    "lei",
    "me",
    "te",
];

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
    let refused = match found.language {
        Language::English => EN_NOT_PLACES,
        Language::Italian => IT_NOT_PLACES,
    };
    if starts_with_any(tokens, refused) {
        return None;
    }
    if found.language == Language::Italian
        && found.value("prep") == Some("a")
        && looks_infinitive(&tokens[0].key)
    {
        return None;
    }
    Some(p("place", super::join_raw(tokens)))
}

fn exercise(found: &Found<'_>) -> Option<Params> {
    let tokens = found.tokens("name")?;
    let generic = match found.language {
        Language::English => &["one", "something", "it", "that", "this", "some", "more"][..],
        Language::Italian => &["uno", "qualcosa", "questo", "quello", "altro"][..],
    };
    if is_any(tokens, generic) {
        return None;
    }
    Some(p("name", super::join_raw(tokens)))
}

// ---------------------------------------------------------------------------------------
// The tables.

type Table = &'static [(Action, &'static str, Build)];

pub(super) fn table(language: Language) -> Table {
    match language {
        Language::English => ENGLISH,
        Language::Italian => ITALIAN,
    }
}

use Action::*;

const ENGLISH: Table = &[
    // registration
    (Registration, "register|enroll|enrol me|us|myself?", none),
    (
        Registration,
        "@want register|enroll|enrol|sign_up|be_registered|get_registered|register_myself|enroll_myself",
        none,
    ),
    (Registration, "sign_me_up|sign_us_up|sign_up", none),
    (
        Registration,
        "register|add|enroll|enrol a new user|person|participant|speaker|member|friend|voice",
        none,
    ),
    (
        Registration,
        "register|enroll|enrol my_friend|him|her|them|this_person|my_voice",
        none,
    ),
    (
        Registration,
        "can|could|may i|we register|sign_up|be_registered|enroll",
        none,
    ),
    (
        Registration,
        "how can|do i|we register|sign_up|enroll",
        none,
    ),
    (
        Registration,
        "learn|remember|memorize my|our voice|voices",
        none,
    ),
    (Registration, "start the? registration", none),
    // time and date
    (
        Time,
        "@tellme? what_time_is_it|what_time_it_is|whats_the_time|what_is_the_time|what_time_do_you_have",
        none,
    ),
    (Time, "@tellme the_time|the_current_time", none),
    (
        Date,
        "@tellme? what_day_is_it|what_day_is_today|what_day_it_is|whats_the_date|what_is_the_date|what_date_is_it|whats_todays_date|what_is_todays_date|what_is_today|whats_today|what_day_of_the_week_is_it|what_is_the_day|whats_the_day today?",
        none,
    ),
    (
        Date,
        "@tellme the_date|todays_date|the_day|what_day_it_is today?",
        none,
    ),
    // weather
    (
        Weather,
        "@tellme? @whatis|hows|how_is|what_about|how_will_be the weather|weather_forecast|forecast going_to_be|gonna_be|like? @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? @whatis|hows|how_is|what_about the weather|weather_forecast|forecast going_to_be|gonna_be|like? @when? in|at|for {city} like? @when?",
        weather,
    ),
    (
        Weather,
        "@tellme the weather|weather_forecast|forecast @when?",
        weather,
    ),
    (
        Weather,
        "@tellme the weather|weather_forecast|forecast @when? in|at|for {city} @when?",
        weather,
    ),
    (
        Weather,
        "weather|weather_forecast|forecast in|at|for {city} @when?",
        weather,
    ),
    (Weather, "weather_forecast|the_weather_forecast", weather),
    (
        Weather,
        "will_it|is_it_going_to|is_it_gonna rain|snow|be_sunny|be_cold|be_hot|be_warm @when?",
        weather,
    ),
    (
        Weather,
        "will_it|is_it_going_to|is_it_gonna rain|snow|be_sunny|be_cold|be_hot|be_warm @when? in|at {city} @when?",
        weather,
    ),
    (
        Weather,
        "do|will|should i|we need an|my|our? umbrella @when?",
        weather,
    ),
    // volume
    (
        Volume,
        "set|put|turn|change|adjust|bring @vol to|at? {n:num} percent|%?",
        volume_level,
    ),
    (
        Volume,
        "turn|put|bring|crank @vol up|down to {n:num} percent|%?",
        volume_level,
    ),
    (Volume, "volume to|at? {n:num} percent|%?", volume_level),
    (Volume, "turn|put|crank|pump|bring @vol up", up),
    (Volume, "turn|put|bring @vol down", down),
    (Volume, "turn|crank|pump up @vol", up),
    (Volume, "turn down @vol", down),
    (Volume, "raise|increase|boost @vol", up),
    (Volume, "lower|decrease|reduce|drop @vol", down),
    (
        Volume,
        "volume_up|more_volume|louder|be_louder|speak_up|talk_louder",
        up,
    ),
    (
        Volume,
        "volume_down|less_volume|quieter|be_quieter|not_so_loud|softer",
        down,
    ),
    (Volume, "speak|talk @bit? louder|more_loudly|up|loud", up),
    (
        Volume,
        "speak|talk @bit? more_quietly|more_softly|quieter|softer|quietly|softly|lower|less_loudly",
        down,
    ),
    // voice speed
    (
        VoiceSpeed,
        "set|put|change|adjust @speed to|at? {n:num} percent|%?",
        speed_level,
    ),
    (
        VoiceSpeed,
        "speak|talk @bit? faster|quicker|more_quickly|more_rapidly|quickly|fast",
        up,
    ),
    (
        VoiceSpeed,
        "speak|talk @bit? slower|more_slowly|slowly|less_quickly|less_fast",
        down,
    ),
    (VoiceSpeed, "increase|raise|speed_up @speed", up),
    (VoiceSpeed, "decrease|lower|reduce|slow_down @speed", down),
    // greetings: the Japanese and Indian ones before the plain one
    (
        Konnichiwa,
        "say|do|make? konnichiwa|konichiwa|konnichi_wa",
        none,
    ),
    (
        Konnichiwa,
        "greet|salute me|us|everyone|everybody|them? in_japanese|the_japanese_way|in_the_japanese_way|japanese_style|in_japanese_style|like_in_japan|like_the_japanese",
        none,
    ),
    (Konnichiwa, "say hello|hi in japanese", none),
    (Namaste, "say|do|make? namaste", none),
    (
        Namaste,
        "greet|salute me|us|everyone|everybody|them? in_hindi|the_indian_way|in_the_indian_way|indian_style|in_indian_style|like_in_india|like_the_indians",
        none,
    ),
    (Namaste, "say hello|hi in hindi|indian", none),
    (Hello, "say hello|hi|hey", none),
    (Hello, "say hello|hi|hey to {who}", none),
    (
        Hello,
        "wave|wave_hello|wave_hi|wave_your_hand|wave_your_hands",
        none,
    ),
    (
        Hello,
        "wave|wave_hello|wave_hi|wave_your_hand to|at {who}",
        none,
    ),
    (
        Hello,
        "greet me|us|everyone|everybody|them|him|her|all|the_group|my_friend|my_friends|our_guests|the_guests|the_children|the_kids",
        none,
    ),
    // translation and the dictionary: translation first ("what does X mean in french")
    (
        Translate,
        "translate {text} into|in|to {lang:language}",
        translate,
    ),
    (
        Translate,
        "translate into|in|to {lang:language} {text}",
        translate,
    ),
    (
        Translate,
        "how do|would|can|should you|i|we say {text} in {lang:language}",
        translate,
    ),
    (
        Translate,
        "how_is|hows {text} said in {lang:language}",
        translate,
    ),
    (
        Translate,
        "what_is|whats|what_does the {lang:language} word|term? for {text}",
        translate,
    ),
    (
        Translate,
        "what_is|whats {text} in {lang:language}",
        translate,
    ),
    (
        Translate,
        "what_does {text} mean in {lang:language}",
        translate,
    ),
    (Translate, "say {text} in {lang:language}", translate),
    (
        Dictionary,
        "what does|do the_word|the_term? {word} mean",
        word,
    ),
    (
        Dictionary,
        "@tellme? @whatis the meaning|definition|meanings|definitions of the_word|the_term? {word}",
        word,
    ),
    (
        Dictionary,
        "@tellme the meaning|definition of the_word|the_term? {word}",
        word,
    ),
    (Dictionary, "define the_word|the_term? {word}", word),
    (
        Dictionary,
        "look_up|check|find|search the_word? {word} in the|a|your dictionary",
        word,
    ),
    (Dictionary, "look {word} up in the|a|your dictionary", word),
    // wikipedia
    (
        WikiSearch,
        "search|look_up|check|find {query} on|in wikipedia",
        query,
    ),
    (WikiSearch, "look {query} up on|in wikipedia", query),
    (
        WikiSearch,
        "search|look_up|check|search_on|look_on|look_in|search_in wikipedia for|about? {query}",
        query,
    ),
    (
        WikiSearch,
        "what does wikipedia say about|on {query}",
        query,
    ),
    (
        WikiSearch,
        "@tellme what wikipedia says about|on {query}",
        query,
    ),
    (
        WikiSearch,
        "search|look|look_up|find|get information|info about|on|for {query}",
        query,
    ),
    (
        WikiSearch,
        "search_for|look_for|find information|info about|on {query}",
        query,
    ),
    (WikiSearch, "wikipedia {query}", query),
    // movies before songs ("play the movie X")
    (
        PlayMovie,
        "play|show|put_on|start|watch me|us? the|a? movie|film|video|movie_called|film_called {title}",
        named,
    ),
    (
        PlayMovie,
        "show me|us the|a? movie|film|video {title}",
        named,
    ),
    (
        PlayMovie,
        "lets|let_us|can_we|could_we watch the|a? movie|film|video {title}",
        named,
    ),
    (
        PlayMovie,
        "@want watch|see the|a? movie|film|video {title}",
        named,
    ),
    (
        PlayMovie,
        "play|show|put_on|start the? {title} movie|film",
        named,
    ),
    // karaoke before songs ("play karaoke X", "let's sing X")
    (PlayKaraoke, "karaoke of|with|for|on? {title}", named),
    (
        PlayKaraoke,
        "play|start|do|put_on|lets_do|let_us_do|lets_play|can_we_do the|a|some? karaoke of|with|for|on|to? {title}",
        named,
    ),
    (
        PlayKaraoke,
        "sing_along|lets_sing_along to|with? {title}",
        named,
    ),
    (
        PlayKaraoke,
        "lets|let_us|can_we|shall_we sing {title} together|karaoke?",
        named,
    ),
    (PlayKaraoke, "sing {title} with me|us|together", named),
    (PlayKaraoke, "@want sing {title}", named),
    // songs
    (
        PlaySong,
        "play|put_on|sing me|us? the|a|some? song|track|tune|songs|music by|of|called? {title}",
        named,
    ),
    (PlaySong, "play me|us? {title}", song),
    (PlaySong, "sing me|us? {title}", song),
    (
        PlaySong,
        "@want listen_to|hear the|a? song|track {title}",
        named,
    ),
    (PlaySong, "@want listen_to|hear {title}", listen),
    (
        PlaySong,
        "can|could|may i|we listen_to|hear {title}",
        listen,
    ),
    (PlaySong, "lets|let_us listen_to {title}", listen),
    // body
    (Hug, "hug|cuddle me|us|everyone|everybody?", none),
    (Hug, "give me|us a big? hug|cuddle", none),
    (Hug, "can|could|may i|we have|get a big? hug", none),
    (
        Hug,
        "i want|need|would_like|would_love|wanna|id_like|id_love a big? hug",
        none,
    ),
    (Hug, "lets|let_us hug", none),
    (Handshake, "shake my|our hand|hands", none),
    (Handshake, "shake hands|hands_with_me|hands_with_us", none),
    (Handshake, "lets|let_us shake hands", none),
    (Handshake, "can|could|may we|i shake hands|your_hand", none),
    (Handshake, "give me your hand|a_handshake", none),
    (Handshake, "do|lets_do a handshake", none),
    (FollowMe, "follow me|us around?", none),
    (FollowMe, "come with|along_with me|us", none),
    (Rest, "go to sleep|rest|bed|sleep_mode|rest_mode", none),
    (Rest, "rest|sleep", none),
    (Rest, "take|have|get a|some? rest|break|nap|sleep", none),
    (
        Rest,
        "you can rest|sleep|go_to_sleep|take_a_break|take_a_rest",
        none,
    ),
    (Rest, "its|it_is time to rest|sleep|go_to_sleep", none),
    (
        WakeUp,
        "wake_up|wakeup|get_up|stand_up|rise_and_shine",
        none,
    ),
    (WakeUp, "its|it_is time to wake_up|get_up", none),
    // moving: directions before places ("go to the left" is a direction)
    (Move, "move|step @bit? {dir:direction}", direction),
    (
        Move,
        "take|make a step|small_step {dir:direction}",
        direction,
    ),
    (Go, "go|walk|drive @bit? {dir:direction}", direction),
    (Go, "turn @bit? {dir:turn}", direction),
    (
        LearnPlace,
        "learn|remember|memorize|memorise|save|store|mark this|that|the|the_current|your_current place|spot|position|location|room as|with_the_name|called|named the|a? {place}",
        place,
    ),
    (
        LearnPlace,
        "this place|spot|room|location is called|named the|a? {place}",
        place,
    ),
    (
        LearnPlace,
        "call|name this place|spot|room|location the|a? {place}",
        place,
    ),
    (
        LearnPlace,
        "learn|remember|memorize|memorise|save a|this|the? new place|location|spot called|named the|a? {place}",
        place,
    ),
    (
        SetPosition,
        "set|update|change|reset your|the? position|location|current_position|current_location to|as|at the|a? {place}",
        place,
    ),
    (
        SetPosition,
        "your current? position|location is the|at_the|in_the? {place}",
        place,
    ),
    (
        GoTo,
        "go|walk|move|drive|head|run|come|go_back back? to|into|towards|over_to the|a|my|your? {place}",
        place,
    ),
    (
        GoTo,
        "take|lead|guide|bring me|us to|into|towards the|a|my|your? {place}",
        place,
    ),
    (
        ForgetMap,
        "forget|delete|erase|clear|reset|wipe the|your|this? map|maps",
        none,
    ),
    (
        ForgetMap,
        "forget|delete|erase|clear all_the|all|every|the? places|place|locations|location you_know|you_learned|you_have_learned?",
        none,
    ),
    // explanations
    (
        Privacy,
        "privacy|privacy_policy|privacy_information|privacy_notice",
        none,
    ),
    (
        Privacy,
        "@tellme|@showme|read_me|explain|talk_about about? the|your|my? privacy policy|information|notice|rules|settings?",
        none,
    ),
    (Privacy, "what_about|how_about my|our privacy", none),
    (
        Privacy,
        "what do you do with my|our data|personal_data",
        none,
    ),
    (
        Privacy,
        "how do you handle|use|store|protect|treat my|our data|personal_data|privacy",
        none,
    ),
    (Privacy, "what happens to my|our data|personal_data", none),
    (
        ShowInstructions,
        "@showme|read_me|read_us the|your? instructions|user_guide|manual",
        none,
    ),
    (
        ShowInstructions,
        "instructions|the_instructions|what_are_the_instructions|what_are_your_instructions",
        none,
    ),
    (ShowInstructions, "how do|can|should i|we use you", none),
    (
        ShowExercise,
        "@showme an|the|some|a? exercise|exercises for|called|named? the|my|your|our? {name}",
        exercise,
    ),
    (
        ShowExercise,
        "@showme the|an|a? {name} exercise|exercises",
        exercise,
    ),
    (
        ShowExercise,
        "lets|let_us|can_we do the|an|some? exercise|exercises for|called|named? the|my|our? {name}",
        exercise,
    ),
    (
        ShowExercise,
        "lets|let_us|can_we do the|an|some? {name} exercise|exercises",
        exercise,
    ),
];

const ITALIAN: Table = &[
    // registrazione
    (
        Registration,
        "registrami|iscrivimi|registraci|iscrivici",
        none,
    ),
    (
        Registration,
        "registrarmi|iscrivermi|registrarci|iscriverci",
        none,
    ),
    (
        Registration,
        "@want registrarmi|iscrivermi|registrarci|iscriverci|essere_registrato|essere_registrata|essere_registrati",
        none,
    ),
    (Registration, "mi|ci @want registrare|iscrivere", none),
    (
        Registration,
        "mi|ci registri|iscrivi|registreresti|iscriveresti",
        none,
    ),
    (
        Registration,
        "posso|possiamo registrarmi|iscrivermi|registrarci|iscriverci",
        none,
    ),
    (
        Registration,
        "come posso|possiamo registrarmi|iscrivermi|registrarci|iscriverci",
        none,
    ),
    (
        Registration,
        "come mi|ci registro|iscrivo|registriamo|iscriviamo",
        none,
    ),
    (
        Registration,
        "registra|registrare|iscrivi|iscrivere|aggiungi|aggiungere anche? me|noi",
        none,
    ),
    (
        Registration,
        "registra|registrare|iscrivi|iscrivere|aggiungi|aggiungere un|una nuovo|nuova utente|partecipante|amico|amica|persona|membro|voce",
        none,
    ),
    (
        Registration,
        "registra|registrare|iscrivi|iscrivere il_mio_amico|la_mia_amica|lui|lei|questa_persona|la_mia_voce",
        none,
    ),
    (
        Registration,
        "impara|imparare|memorizza|memorizzare|ricorda|ricordare la_mia_voce|le_nostre_voci",
        none,
    ),
    (
        Registration,
        "@want? fare|iniziare|cominciare|avviare|facciamo|iniziamo la registrazione",
        none,
    ),
    (Registration, "avvia|inizia la registrazione", none),
    // ora e data
    (
        Time,
        "@tellme? che_ore_sono|che_ora_e|che_ora_sono|che_ora_abbiamo|che_ore_abbiamo|che_ora_fai",
        none,
    ),
    (Time, "@tellme l_ora|l_ora_esatta|che_ora_e", none),
    (
        Date,
        "@tellme? che_giorno_e|che_data_e|qual_e_la_data|qual_e_la_data_di|che_giorno_abbiamo|quanti_ne_abbiamo|in_che_giorno_siamo|che_giorno_della_settimana_e oggi?",
        none,
    ),
    (
        Date,
        "@tellme la_data|la_data_di_oggi|il_giorno|che_giorno_e|la_data_odierna oggi?",
        none,
    ),
    // meteo
    (
        Weather,
        "@tellme? che tempo fa|fara|ci_sara|c_e @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? che tempo fa|fara|ci_sara|c_e @when? @incity {city} @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? com_e|come_e|come_sara|com_sara|come_e_stato il? tempo @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? com_e|come_e|come_sara|com_sara il? tempo @when? @incity {city} @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? le? previsioni del_tempo|meteo? @when?",
        weather,
    ),
    (
        Weather,
        "@tellme? le? previsioni del_tempo|meteo? @when? @incity {city} @when?",
        weather,
    ),
    (Weather, "@tellme? il? meteo|tempo_meteo @when?", weather),
    (
        Weather,
        "@tellme? il? meteo @when? @incity|di {city} @when?",
        weather,
    ),
    (
        Weather,
        "piovera|nevichera|fara_caldo|fara_freddo|ci_sara_il_sole|ci_sara_brutto_tempo|ci_sara_bel_tempo|e_previsto_pioggia @when?",
        weather,
    ),
    (
        Weather,
        "piovera|nevichera|fara_caldo|fara_freddo|ci_sara_il_sole|ci_sara_brutto_tempo|ci_sara_bel_tempo @when? @incity {city} @when?",
        weather,
    ),
    (
        Weather,
        "devo|dobbiamo|serve|mi_serve|ci_serve prendere|portare? l_ombrello @when?",
        weather,
    ),
    // volume
    (
        Volume,
        "metti|mettere|imposta|impostare|porta|portare|regola|regolare|alza|alzare|abbassa|abbassare il? volume a|al|allo|fino_a|fino_al {n:num} per_cento|percento|%?",
        volume_level,
    ),
    (
        Volume,
        "volume a|al {n:num} per_cento|percento|%?",
        volume_level,
    ),
    (
        Volume,
        "alza|alzare|aumenta|aumentare|alzi|aumenti @bit? il? volume",
        up,
    ),
    (
        Volume,
        "abbassa|abbassare|diminuisci|diminuire|riduci|ridurre|abbassi|diminuisca @bit? il? volume",
        down,
    ),
    (Volume, "volume piu_alto|su|in_su|piu_forte", up),
    (Volume, "volume piu_basso|giu|in_giu|piu_piano", down),
    (
        Volume,
        "piu_volume|piu_forte|alza_la_voce|alzare_la_voce",
        up,
    ),
    (
        Volume,
        "meno_volume|piu_piano|abbassa_la_voce|abbassare_la_voce",
        down,
    ),
    (
        Volume,
        "parla|parlare|parli @bit? piu_forte|piu_ad_alta_voce|ad_alta_voce|piu_alto|forte",
        up,
    ),
    (
        Volume,
        "parla|parlare|parli @bit? piu_piano|piu_sottovoce|sottovoce|a_bassa_voce|piu_basso|piano",
        down,
    ),
    // velocità della voce
    (
        VoiceSpeed,
        "metti|mettere|imposta|impostare|porta|portare|regola|regolare @speed a|al {n:num} per_cento|percento|%?",
        speed_level,
    ),
    (
        VoiceSpeed,
        "parla|parlare|parli @bit? piu_veloce|piu_velocemente|piu_in_fretta|piu_rapidamente|velocemente|veloce|in_fretta",
        up,
    ),
    (
        VoiceSpeed,
        "parla|parlare|parli @bit? piu_lentamente|piu_lento|lentamente|lento|piu_adagio|adagio|meno_veloce|meno_velocemente",
        down,
    ),
    (VoiceSpeed, "aumenta|aumentare|alza|alzare @speed", up),
    (
        VoiceSpeed,
        "diminuisci|diminuire|riduci|ridurre|abbassa|abbassare @speed",
        down,
    ),
    // saluti: i due speciali prima di quello normale
    (
        Konnichiwa,
        "fai|fare|di|dire|fa? konnichiwa|konichiwa|konnichi_wa",
        none,
    ),
    (
        Konnichiwa,
        "saluta|salutare|salutaci|salutami|salutarci|salutarmi|saluti tutti? alla_giapponese|in_giapponese|come_in_giappone|come_i_giapponesi",
        none,
    ),
    (Konnichiwa, "di|dire ciao in giapponese", none),
    (Namaste, "fai|fare|di|dire|fa? namaste", none),
    (
        Namaste,
        "saluta|salutare|salutaci|salutami|salutarci|salutarmi|saluti tutti? all_indiana|alla_indiana|in_indiano|in_hindi|come_in_india|come_gli_indiani|con_namaste",
        none,
    ),
    (Namaste, "di|dire ciao in indiano|hindi", none),
    (
        Hello,
        "saluta|salutare|salutaci|salutami|salutali|salutarci|salutarmi|salutate|saluti",
        none,
    ),
    (Hello, "saluta|salutare|saluti {who}", none),
    (Hello, "fai|fare|fa|fammi ciao con_la_mano?", none),
    (Hello, "di|dire ciao|buongiorno|salve a? {who}", none),
    // traduzione e dizionario
    (
        Translate,
        "traduci|tradurre|traduca|traducimi {text} in {lang:language}",
        translate,
    ),
    (
        Translate,
        "traduci|tradurre|traduca|traducimi in {lang:language} {text}",
        translate,
    ),
    (
        Translate,
        "come si dice|scrive|pronuncia {text} in {lang:language}",
        translate,
    ),
    (
        Translate,
        "come dico|diresti|diciamo|dici|si_dice {text} in {lang:language}",
        translate,
    ),
    (
        Translate,
        "cosa|che_cosa|che significa|vuol_dire|vuole_dire {text} in {lang:language}",
        translate,
    ),
    (Translate, "di|dire {text} in {lang:language}", translate),
    (
        Dictionary,
        "cosa|che_cosa|che significa|vuol_dire|vuole_dire la_parola|il_termine? {word}",
        word,
    ),
    (
        Dictionary,
        "@tellme? qual_e|quale_e|qual_e_il_vero il? significato di|della_parola|del_termine {word}",
        word,
    ),
    (
        Dictionary,
        "@tellme il significato|la_definizione di|della_parola|del_termine {word}",
        word,
    ),
    (Dictionary, "cerca|cercare {word} nel|sul dizionario", word),
    (
        Dictionary,
        "cerca|cercare nel|sul dizionario la_parola? {word}",
        word,
    ),
    (Dictionary, "definisci|definire la_parola? {word}", word),
    // wikipedia
    (
        WikiSearch,
        "cerca|cercare|guarda|guardare {query} su|in wikipedia",
        query,
    ),
    (
        WikiSearch,
        "cerca|cercare|guarda|guardare su|in wikipedia {query}",
        query,
    ),
    (
        WikiSearch,
        "cosa|che_cosa dice wikipedia su|di|a_proposito_di|riguardo_a {query}",
        query,
    ),
    (WikiSearch, "wikipedia {query}", query),
    (
        WikiSearch,
        "cerca|cercare|trova|trovare|dammi|dimmi informazioni|notizie|qualcosa su|riguardo|riguardo_a|sul|sulla|sullo|sui|sugli|sulle|di {query}",
        query,
    ),
    // film prima delle canzoni
    (
        PlayMovie,
        "metti|mettere|mostrami|mostraci|fai_partire|avvia|avviare|proietta|proiettare|riproduci|riprodurre|guarda|guardare il|un film|video {title}",
        named,
    ),
    (
        PlayMovie,
        "fammi|facci|farmi|farci vedere il|un film|video {title}",
        named,
    ),
    (
        PlayMovie,
        "guardiamo|vediamo|possiamo_vedere|possiamo_guardare il|un? film {title}",
        named,
    ),
    (
        PlayMovie,
        "@want guardare|vedere il|un? film {title}",
        named,
    ),
    // karaoke prima delle canzoni
    (PlayKaraoke, "karaoke di|con|su? {title}", named),
    (
        PlayKaraoke,
        "fai|facciamo|fare|avvia|avviare|metti|mettere|iniziamo|inizia|possiamo_fare il|un karaoke di|con|su|della|del|sulla? {title}",
        named,
    ),
    (
        PlayKaraoke,
        "cantiamo|cantiamo_insieme|possiamo_cantare {title} insieme?",
        named,
    ),
    (PlayKaraoke, "canta|cantare {title} con me|noi", named),
    (PlayKaraoke, "@want cantare {title}", named),
    // canzoni
    (
        PlaySong,
        "metti|mettere|metti_su|mettere_su|suona|suonare|suoni|metta|riproduci|riprodurre|fai_partire|fammi_sentire|facci_sentire|fammi_ascoltare|facci_ascoltare|farmi_sentire|farci_sentire|farmi_ascoltare|canta|cantare|cantami|cantaci la_canzone|una_canzone|il_brano|un_brano|il_pezzo|la_musica|le_canzoni|la_musica_di|le_canzoni_di|qualcosa_di|un_brano_di|un_pezzo_di|una_canzone_di|un_po_di_musica_di {title}",
        named,
    ),
    (
        PlaySong,
        "suona|suonare|suoni|riproduci|riprodurre|fammi_sentire|facci_sentire|fammi_ascoltare|facci_ascoltare|metti_su|mettere_su|canta|cantare|cantami|cantaci {title}",
        song,
    ),
    (
        PlaySong,
        "@want ascoltare|sentire la_canzone|il_brano|il_pezzo {title}",
        named,
    ),
    (PlaySong, "@want ascoltare|sentire {title}", listen),
    (PlaySong, "possiamo|posso ascoltare|sentire {title}", listen),
    (PlaySong, "ascoltiamo|sentiamo {title}", listen),
    // corpo
    (
        Hug,
        "abbracciami|abbracciaci|abbracciarmi|abbracciarci|abbracciamoci|abbracciali|abbraccia_tutti|abbraccia_me|abbracciare",
        none,
    ),
    (
        Hug,
        "dammi|dacci|darmi|darci|fammi|farmi|facci|fai|fare|mi_dai|mi_fai|ci_dai|ci_fai|mi_daresti un abbraccio|abbraccino|abbraccione|bell_abbraccio|grande_abbraccio",
        none,
    ),
    (Hug, "mi|ci abbracci|abbracceresti", none),
    (
        Hug,
        "@want|ho_bisogno_di|abbiamo_bisogno_di un abbraccio|abbraccino|abbraccione",
        none,
    ),
    (Hug, "posso|possiamo avere un abbraccio", none),
    (
        Handshake,
        "dammi|darmi|dacci|mi_dai|mi_daresti|ci_dai la mano|manina",
        none,
    ),
    (
        Handshake,
        "stringimi|stringermi|stringiamoci|stringere|stringiamo|stringi|ci_stringiamo la|le mano|mani",
        none,
    ),
    (Handshake, "facciamo|fare|fai una stretta_di_mano", none),
    (Handshake, "stretta_di_mano", none),
    (
        FollowMe,
        "seguimi|seguici|seguirmi|seguirci|seguitemi|seguire_me|segui_me|segui_noi",
        none,
    ),
    (FollowMe, "vieni|venire|venite con me|noi", none),
    (
        Rest,
        "riposati|riposa|riposare|riposarti|dormi|dormire|riposo",
        none,
    ),
    (
        Rest,
        "vai|andare|va a dormire|riposare|riposarti|letto|nanna",
        none,
    ),
    (Rest, "mettiti|metterti|mettersi a riposo", none),
    (
        Rest,
        "fai|fare|fatti|farti un|una pisolino|pausa|dormita|riposino",
        none,
    ),
    (
        Rest,
        "e_ora_di|e_il_momento_di dormire|riposare|riposarsi|andare_a_dormire",
        none,
    ),
    (
        WakeUp,
        "svegliati|sveglia|svegliarti|svegliatevi|risvegliati|alzati|alzarti|sveglia_sveglia",
        none,
    ),
    (
        WakeUp,
        "e_ora_di|e_il_momento_di svegliarsi|svegliarti|alzarsi",
        none,
    ),
    // movimento: direzioni prima dei posti
    (
        Move,
        "spostati|muoviti|spostarti|muoverti|sposta|muovi|fai_un_passo|fare_un_passo|fai_qualche_passo|fai_due_passi @bit? {dir:direction}",
        direction,
    ),
    (
        Go,
        "vai|andare|va|cammina|camminare|procedi|procedere|avanza|avanzare|torna|tornare @bit? {dir:direction}",
        direction,
    ),
    (
        Go,
        "gira|girati|girare|girarti|voltati|voltarti|ruota|ruotare @bit? {dir:turn}",
        direction,
    ),
    (
        Go,
        "girati|voltati|fai_dietrofront|fai_un_giro_su_te_stesso|gira_su_te_stesso",
        around,
    ),
    (
        LearnPlace,
        "impara|imparare|ricorda|ricordare|ricordati|memorizza|memorizzare|salva|salvare|registra|registrare questo|questa|il|la? posto|luogo|punto|posizione|stanza come|con_il_nome|col_nome|chiamato|chiamata|con_nome? il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        LearnPlace,
        "questo|questa posto|luogo|stanza|punto si_chiama il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        LearnPlace,
        "chiama questo|questa posto|luogo|stanza|punto il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        LearnPlace,
        "impara|imparare|ricorda|ricordare|memorizza|memorizzare|salva|salvare un|una nuovo|nuova posto|luogo|stanza chiamato|chiamata|di_nome il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        SetPosition,
        "imposta|impostare|aggiorna|aggiornare|cambia|cambiare|setta|settare la posizione|posizione_attuale|tua_posizione|tua_posizione_attuale a|su|come|in|al|alla|nel|nella? il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        SetPosition,
        "la tua? posizione|posizione_attuale e in|a|il|la|l|nel|nella|al|alla? {place}",
        place,
    ),
    (
        GoTo,
        "vai|andare|va|torna|tornare|dirigiti|dirigerti|spostati|spostarti|muoviti|muoverti|cammina|camminare|portami|portaci|portarmi|portarci|accompagnami|accompagnaci|accompagnarmi|accompagnarci {prep:prep} {place}",
        place,
    ),
    (
        GoTo,
        "raggiungi|raggiungere il|lo|la|l|i|le? {place}",
        place,
    ),
    (
        ForgetMap,
        "dimentica|dimenticare|dimenticati|cancella|cancellare|elimina|eliminare|resetta|resettare|azzera|azzerare la|la_tua|questa? mappa|mappe",
        none,
    ),
    (
        ForgetMap,
        "dimentica|dimenticare|dimenticati|cancella|cancellare|elimina|eliminare tutti_i_posti|tutti_i_luoghi|tutte_le_posizioni|i_posti|i_luoghi|le_posizioni che_conosci|che_hai_imparato|memorizzati|che_sai?",
        none,
    ),
    // spiegazioni
    (
        Privacy,
        "privacy|la_privacy|informativa_sulla_privacy|l_informativa_sulla_privacy|l_informativa",
        none,
    ),
    (
        Privacy,
        "parlami|parlaci|dimmi|dicci|spiegami|spiegaci|mostrami|mostraci|leggimi|leggici della|sulla|la? privacy|informativa|informativa_sulla_privacy",
        none,
    ),
    (
        Privacy,
        "parlami|parlaci|dimmi|dicci|spiegami|spiegaci|mostrami|mostraci|leggimi|leggici l_informativa sulla_privacy?",
        none,
    ),
    (Privacy, "la mia|nostra privacy", none),
    (
        Privacy,
        "cosa|che_cosa|che fai con i miei|nostri dati",
        none,
    ),
    (
        Privacy,
        "come usi|tratti|gestisci|conservi|proteggi|utilizzi i miei|nostri dati|dati_personali",
        none,
    ),
    (
        ShowInstructions,
        "@showme|leggimi|leggici|leggi le|tue? istruzioni",
        none,
    ),
    (
        ShowInstructions,
        "istruzioni|le_istruzioni|quali_sono_le_istruzioni|quali_sono_le_tue_istruzioni",
        none,
    ),
    (ShowInstructions, "come ti|si uso|usa|usiamo|utilizza", none),
    (
        ShowInstructions,
        "@want|posso|possiamo vedere|leggere le istruzioni",
        none,
    ),
    (
        ShowExercise,
        "@showme|facciamo|fare|fai|proviamo|insegnami|insegnaci l|un|lo|gli|degli|qualche esercizio|esercizi per|di|chiamato|sul|sulla|sulle|sui|sugli|della|del|delle|dei|degli? il|lo|la|l|i|gli|le? {name}",
        exercise,
    ),
];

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
            Language::English => en,
            Language::Italian => it,
        })
}

fn direction_words(direction: &str, language: Language) -> &'static str {
    match (language, direction) {
        (Language::English, "forward") => "forward",
        (Language::English, "backward") => "back",
        (Language::English, "left") => "to the left",
        (Language::English, "right") => "to the right",
        (Language::Italian, "forward") => "in avanti",
        (Language::Italian, "backward") => "indietro",
        (Language::Italian, "left") => "a sinistra",
        (Language::Italian, "right") => "a destra",
        _ => "",
    }
}

/// The `plan_sentence` for a recognised request.
pub(super) fn sentence(
    action: Action,
    language: Language,
    parameters: &[(&'static str, String)],
) -> String {
    use Language::{English as En, Italian as It};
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
