//! What a spoken registration answer means: a name, a gender, an age (English and Italian), and
//! the fitting of every answer into the robot's one `recv(256)`.
//!
//! Pure functions: no I/O.

/// The most bytes the robot reads per registration answer (`recv(256)` in the client).
pub const MAX_ANSWER_BYTES: usize = 256;

pub use dialogue_state::Language;

/// The gender code of the profile (`f`, `m`, `nb`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gender {
    /// She / her.
    Female,
    /// He / him.
    Male,
    /// Neither: the robot avoids gendered endings.
    Neutral,
}

impl Gender {
    /// The code the Registration service and the Hub use.
    pub fn code(self) -> &'static str {
        match self {
            Gender::Female => "f",
            Gender::Male => "m",
            Gender::Neutral => "nb",
        }
    }

    /// The word the bridge answers. The robot client maps the answer itself by looking for
    /// `female`/`femminile`/... *inside* it (`"female" in answer`), so the bare codes would all
    /// become `nb` there; these words map back to the same code in the client.
    pub fn answer(self, language: Language) -> &'static str {
        match (self, language) {
            (Gender::Female, Language::En) => "female",
            (Gender::Male, Language::En) => "male",
            (Gender::Neutral, Language::En) => "neutral",
            (Gender::Female, Language::It) => "femminile",
            (Gender::Male, Language::It) => "maschile",
            (Gender::Neutral, Language::It) => "neutro",
        }
    }
}

/// Lower case, Italian accents folded (`è` → `e`), punctuation to spaces.
fn fold(text: &str) -> String {
    text.chars()
        .flat_map(char::to_lowercase)
        .map(|c| match c {
            'à' | 'á' => 'a',
            'è' | 'é' => 'e',
            'ì' | 'í' => 'i',
            'ò' | 'ó' => 'o',
            'ù' | 'ú' => 'u',
            '\'' | '’' => ' ',
            c if c.is_alphanumeric() => c,
            _ => ' ',
        })
        .collect()
}

const FEMALE_WORDS: &[&str] = &[
    "female",
    "feminine",
    "woman",
    "girl",
    "femmina",
    "femminile",
    "donna",
    "ragazza",
    "bambina",
];
const MALE_WORDS: &[&str] = &[
    "male",
    "masculine",
    "man",
    "boy",
    "maschio",
    "maschile",
    "uomo",
    "ragazzo",
    "bambino",
];

/// The gender a spoken answer asks for: whole words in English or Italian ("female", "i am a
/// man", "femminile", "maschio", "neutro", ...); anything else is [`Gender::Neutral`].
pub fn gender_from_words(text: &str) -> Gender {
    let folded = fold(text);
    let words: Vec<&str> = folded.split_whitespace().collect();
    // Whole words, so "female" is not read as "male" and "neutral" is not "uomo" or "man".
    if words.iter().any(|w| FEMALE_WORDS.contains(w)) {
        Gender::Female
    } else if words.iter().any(|w| MALE_WORDS.contains(w)) {
        Gender::Male
    } else {
        Gender::Neutral
    }
}

/// The oldest age believed.
pub const MAX_AGE: u32 = 130;

/// An age in a spoken answer: digits (`"34"`, `"12 anni"`), English number words (`"I am
/// twelve"`, `"thirty-four"`, `"one hundred and five"`) or Italian ones (`"dodici anni"`,
/// `"ventitré"`, `"centoventi"`, `"cento e venti"`). `None` when there is no age up to
/// [`MAX_AGE`].
pub fn age_from_words(text: &str) -> Option<u32> {
    let folded = fold(text);
    let tokens: Vec<&str> = folded
        .split(|c: char| c.is_whitespace() || c == '-')
        .filter(|t| !t.is_empty())
        .collect();
    if let Some(n) = tokens.iter().find_map(|t| {
        let digits: String = t.chars().take_while(char::is_ascii_digit).collect();
        (!digits.is_empty() && digits.len() <= 3).then(|| digits.parse::<u32>().ok())?
    }) {
        return (n <= MAX_AGE).then_some(n);
    }
    let mut total: Option<u32> = None;
    for token in tokens {
        let value = english_number(token).or_else(|| italian_number(token));
        match (value, total) {
            (Some(v), None) => total = Some(v),
            // "one hundred": a multiplier before "hundred".
            (Some(100), Some(t)) if (1..10).contains(&t) => total = Some(t * 100),
            // "cento venti", "thirty four", "hundred and five".
            (Some(v), Some(t)) if v < 100 && (t % 100 == 0 || (t % 10 == 0 && v < 10)) => {
                total = Some(t + v)
            }
            (Some(_), Some(_)) => break,
            (None, Some(_)) if matches!(token, "and" | "e" | "ed") => {}
            (None, Some(_)) => break,
            (None, None) => {}
        }
    }
    total.filter(|&n| n <= MAX_AGE)
}

const EN_UNITS: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];
const EN_TENS: [&str; 8] = [
    "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety",
];

fn english_number(word: &str) -> Option<u32> {
    if let Some(u) = EN_UNITS.iter().position(|x| *x == word) {
        return Some(u as u32);
    }
    if let Some(t) = EN_TENS.iter().position(|x| *x == word) {
        return Some(20 + 10 * t as u32);
    }
    (word == "hundred").then_some(100)
}

const IT_UNITS: [&str; 10] = [
    "zero", "uno", "due", "tre", "quattro", "cinque", "sei", "sette", "otto", "nove",
];
const IT_TEENS: [&str; 10] = [
    "dieci",
    "undici",
    "dodici",
    "tredici",
    "quattordici",
    "quindici",
    "sedici",
    "diciassette",
    "diciotto",
    "diciannove",
];
/// Tens with their elided form (before `uno` and `otto`: `ventuno`, `trentotto`).
const IT_TENS: [(&str, &str); 8] = [
    ("venti", "vent"),
    ("trenta", "trent"),
    ("quaranta", "quarant"),
    ("cinquanta", "cinquant"),
    ("sessanta", "sessant"),
    ("settanta", "settant"),
    ("ottanta", "ottant"),
    ("novanta", "novant"),
];

fn italian_unit(word: &str) -> Option<u32> {
    match word {
        "un" | "una" => Some(1),
        w => IT_UNITS.iter().position(|x| *x == w).map(|u| u as u32),
    }
}

/// 0-99 written as one Italian word.
fn italian_below_hundred(word: &str) -> Option<u32> {
    if let Some(u) = italian_unit(word) {
        return Some(u);
    }
    if let Some(t) = IT_TEENS.iter().position(|x| *x == word) {
        return Some(10 + t as u32);
    }
    for (k, (full, elided)) in IT_TENS.iter().enumerate() {
        let tens = 20 + 10 * k as u32;
        if let Some(rest) = word.strip_prefix(full) {
            if rest.is_empty() {
                return Some(tens);
            }
            if let Some(u) = italian_unit(rest).filter(|u| (1..10).contains(u)) {
                return Some(tens + u);
            }
        }
        if let Some(rest) = word.strip_prefix(elided)
            && (rest == "uno" || rest == "un" || rest == "otto")
        {
            return Some(tens + italian_unit(rest)?);
        }
    }
    None
}

/// 0-999 written as one Italian word (`dodici`, `ventitre`, `centoventi`, `duecento`).
fn italian_number(word: &str) -> Option<u32> {
    if let Some(at) = word.find("cent") {
        let (before, after) = (&word[..at], &word[at + 4..]);
        let hundreds = if before.is_empty() {
            1
        } else {
            italian_unit(before).filter(|u| (2..10).contains(u))?
        };
        // `cento`, `centouno`, `centotto` (cento + otto), `centoventi`.
        let rest = match after {
            "o" => 0,
            "otto" | "tto" => 8,
            a => italian_below_hundred(a.strip_prefix('o').unwrap_or(a))?,
        };
        return Some(hundreds * 100 + rest);
    }
    italian_below_hundred(word)
}

/// Words said before a name ("my name is John", "mi chiamo Giulia").
const NAME_LEAD_INS: &[&str] = &[
    "my name is",
    "my names",
    "i am called",
    "call me",
    "i am",
    "i m",
    "it is",
    "it s",
    "this is",
    "il mio nome e",
    "mi chiamo",
    "io mi chiamo",
    // as speech-to-text sometimes writes it, in one word
    "michiamo",
    "io michiamo",
    "io sono",
    "sono",
    "chiamami",
];

/// The name in a spoken answer: the words after a lead-in such as "my name is" or "mi chiamo",
/// each capitalised; `None` when nothing is left.
pub fn name_from_words(text: &str) -> Option<String> {
    let folded_words: Vec<String> = fold(text).split_whitespace().map(str::to_owned).collect();
    let original: Vec<&str> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '\'' || c == '-'))
        .filter(|w| !w.is_empty())
        .collect();
    let joined = folded_words.join(" ");
    let mut skip = 0;
    for lead in NAME_LEAD_INS {
        if joined == *lead {
            return None;
        }
        if joined.starts_with(&format!("{lead} ")) {
            skip = lead.split_whitespace().count();
            break;
        }
    }
    // When folding split a word ("i'm" → "i m"), fall back to the folded words.
    let words: Vec<String> = if original.len() == folded_words.len() {
        original.iter().map(|w| (*w).to_owned()).collect()
    } else {
        folded_words
    };
    let name: Vec<String> = words
        .iter()
        .skip(skip)
        .map(|w| {
            let mut cs = w.chars();
            match cs.next() {
                Some(first) => first.to_uppercase().chain(cs).collect(),
                None => String::new(),
            }
        })
        .filter(|w| !w.is_empty())
        .collect();
    (!name.is_empty()).then(|| name.join(" "))
}

/// `text` as one answer the robot can read in one `recv(256)`: control characters removed,
/// cut at a character boundary to at most [`MAX_ANSWER_BYTES`] bytes of UTF-8, `fallback` when
/// nothing is left (an empty send would leave the robot waiting forever).
pub fn fit_answer(text: &str, fallback: &str) -> String {
    let clean: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    let clean = clean.trim();
    let source = if clean.is_empty() {
        fallback.trim()
    } else {
        clean
    };
    let mut end = source.len().min(MAX_ANSWER_BYTES);
    while !source.is_char_boundary(end) {
        end -= 1;
    }
    let cut = source[..end].trim_end();
    if cut.is_empty() {
        "?".to_owned()
    } else {
        cut.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gender_words_in_english_and_italian() {
        for (text, g) in [
            ("female", Gender::Female),
            ("I am a woman", Gender::Female),
            ("Femminile.", Gender::Female),
            ("femmina", Gender::Female),
            ("donna", Gender::Female),
            ("male", Gender::Male),
            ("i am a male", Gender::Male),
            ("maschile", Gender::Male),
            ("Maschio!", Gender::Male),
            ("uomo", Gender::Male),
            ("neutral please", Gender::Neutral),
            ("neutro", Gender::Neutral),
            ("", Gender::Neutral),
        ] {
            assert_eq!(gender_from_words(text), g, "{text}");
        }
    }

    #[test]
    fn the_answered_gender_word_maps_back_in_the_client() {
        // The client's own rule (female_list checked first, then male_list, by substring),
        // as the simulated client implements it.
        let client = pepper_client::sockets::client_gender;
        for g in [Gender::Female, Gender::Male, Gender::Neutral] {
            for l in [Language::En, Language::It] {
                assert_eq!(client(g.answer(l)), g.code(), "{g:?} {l:?}");
            }
        }
    }

    #[test]
    fn ages_in_digits_english_and_italian() {
        for (text, age) in [
            ("I am 34", Some(34)),
            ("12 anni", Some(12)),
            ("thirty four", Some(34)),
            ("twenty-one years", Some(21)),
            ("one hundred and five", Some(105)),
            ("I am twelve", Some(12)),
            ("seven", Some(7)),
            ("dodici anni", Some(12)),
            ("ho dodici anni", Some(12)),
            ("ventitré", Some(23)),
            ("ventuno", Some(21)),
            ("trentotto anni", Some(38)),
            ("quarantadue", Some(42)),
            ("novantanove", Some(99)),
            ("cento", Some(100)),
            ("centoventi", Some(120)),
            ("cento e venti", Some(120)),
            ("centotto", Some(108)),
            ("cento venti", Some(120)),
            ("diciannove", Some(19)),
            ("no idea", None),
            ("non lo so", None),
            ("999", None),
            ("duecento", None),
        ] {
            assert_eq!(age_from_words(text), age, "{text}");
        }
    }

    #[test]
    fn every_italian_age_word_up_to_120_is_read() {
        let units = [
            "", "uno", "due", "tre", "quattro", "cinque", "sei", "sette", "otto", "nove",
        ];
        for n in 1..=120u32 {
            let below = |k: u32| -> String {
                match k {
                    0 => String::new(),
                    1..=9 => units[k as usize].to_owned(),
                    10..=19 => IT_TEENS[(k - 10) as usize].to_owned(),
                    _ => {
                        let (full, elided) = IT_TENS[(k / 10 - 2) as usize];
                        match k % 10 {
                            0 => full.to_owned(),
                            1 | 8 => format!("{elided}{}", units[(k % 10) as usize]),
                            u => format!("{full}{}", units[u as usize]),
                        }
                    }
                }
            };
            let word = if n >= 100 {
                match n - 100 {
                    8 => "centotto".to_owned(),
                    r => format!("cento{}", below(r)),
                }
            } else {
                below(n)
            };
            assert_eq!(age_from_words(&word), Some(n), "{word}");
        }
    }

    #[test]
    fn names_without_their_lead_in() {
        assert_eq!(name_from_words("john").as_deref(), Some("John"));
        assert_eq!(name_from_words("my name is john").as_deref(), Some("John"));
        assert_eq!(
            name_from_words("mi chiamo Giulia").as_deref(),
            Some("Giulia")
        );
        assert_eq!(
            name_from_words("sono maria rossi").as_deref(),
            Some("Maria Rossi")
        );
        assert_eq!(name_from_words("mi chiamo"), None);
        assert_eq!(name_from_words("michiamo alex").as_deref(), Some("Alex"));
        assert_eq!(name_from_words("  "), None);
    }

    #[test]
    fn answers_fit_in_one_recv_of_256_bytes() {
        let long = "è".repeat(200); // 400 bytes
        let fitted = fit_answer(&long, "x");
        assert!(fitted.len() <= MAX_ANSWER_BYTES);
        assert_eq!(fitted.len(), 256);
        assert!(fitted.chars().all(|c| c == 'è'));
        assert_eq!(fit_answer("  \n\t", "Utente"), "Utente");
        assert_eq!(fit_answer("", ""), "?");
        assert_eq!(fit_answer("a\u{0}b", "x"), "a b");
    }

    #[test]
    fn languages_in_every_spelling() {
        for t in ["it", "it-IT", "it_IT.UTF-8", "IT"] {
            assert_eq!(Language::from_tag(t), Some(Language::It), "{t}");
        }
        for t in ["en", "en-US", "en_GB"] {
            assert_eq!(Language::from_tag(t), Some(Language::En), "{t}");
        }
        assert_eq!(Language::from_tag("fr"), None);
    }
}
