use super::*;

use Language::{En, It};

/// Recognises `input` and compares the plan item (`None`: no request).
fn check(input: (&str, Language), expected: Option<&str>) {
    let (text, language) = input;
    let found = recognize(text, language);
    assert_eq!(
        found.as_ref().map(|r| r.plan.as_str()),
        expected,
        "{language:?} {text:?} gave {found:#?}"
    );
    if let Some(request) = found {
        assert!(
            !request.plan_sentence.is_empty(),
            "no plan sentence for {text:?}"
        );
        // The plan item says the action and the parameters in order.
        let mut rebuilt = format!("#action={}", request.action.name());
        for (key, value) in &request.parameters {
            rebuilt.push_str(&format!(" {key}={value}"));
        }
        if request.action == Action::ShowInstructions {
            rebuilt.push_str(" what=");
        }
        assert_eq!(rebuilt, request.plan);
    }
}

/// Every action in both languages, the negative cases, and the decisions documented in
/// the crate header.
const TABLE: &[(&str, Language, Option<&str>)] = &[
    // registration
    ("i want to register", En, Some("#action=registration")),
    ("register me", En, Some("#action=registration")),
    ("can you register me", En, Some("#action=registration")),
    (
        "could you please register me pepper",
        En,
        Some("#action=registration"),
    ),
    ("i'd like to sign up", En, Some("#action=registration")),
    ("register a new user", En, Some("#action=registration")),
    ("how do i register", En, Some("#action=registration")),
    ("i registered for the course yesterday", En, None),
    ("i want to register my car", En, None),
    ("registrami", It, Some("#action=registration")),
    ("voglio registrarmi", It, Some("#action=registration")),
    (
        "puoi registrarmi per favore",
        It,
        Some("#action=registration"),
    ),
    ("mi vorrei registrare", It, Some("#action=registration")),
    ("registra un nuovo utente", It, Some("#action=registration")),
    ("mi registri la partita", It, None),
    // actions not in the client's list
    ("dance", En, None),
    ("can you dance", En, None),
    ("balla", It, None),
    // time and date
    ("what time is it", En, Some("#action=time")),
    ("What time is it?", En, Some("#action=time")),
    ("pepper what's the time now", En, Some("#action=time")),
    ("can you tell me the time", En, Some("#action=time")),
    ("i had a great time", En, None),
    ("che ore sono", It, Some("#action=time")),
    ("mi sai dire che ore sono", It, Some("#action=time")),
    ("dimmi l'ora", It, Some("#action=time")),
    ("che ora è", It, Some("#action=time")),
    ("non ho mai ore libere", It, None),
    ("what day is it today", En, Some("#action=date")),
    ("what's today's date", En, Some("#action=date")),
    ("che giorno è oggi", It, Some("#action=date")),
    ("qual è la data di oggi", It, Some("#action=date")),
    // weather
    (
        "what's the weather in genoa",
        En,
        Some("#action=weather city=genoa"),
    ),
    (
        "what's the weather like in new york today",
        En,
        Some("#action=weather city=new york"),
    ),
    // No city, no plan: the client needs `city=` and its behaviour has no default.
    ("how is the weather", En, None),
    (
        "will it rain tomorrow in london",
        En,
        Some("#action=weather city=london"),
    ),
    ("the weather was nice on holiday", En, None),
    ("i hate this weather", En, None),
    (
        "che tempo fa a genova",
        It,
        Some("#action=weather city=genova"),
    ),
    (
        "che tempo farà domani a roma",
        It,
        Some("#action=weather city=roma"),
    ),
    (
        "com'è il tempo a milano",
        It,
        Some("#action=weather city=milano"),
    ),
    ("pioverà domani", It, None),
    ("il tempo era bello in vacanza", It, None),
    ("che tempo fa in estate", It, None),
    ("what's the weather like in summer", En, None),
    (
        "dimmi il meteo di torino",
        It,
        Some("#action=weather city=torino"),
    ),
    // volume
    (
        "turn the volume up",
        En,
        Some("#action=volume level=louder"),
    ),
    (
        "turn up the volume please",
        En,
        Some("#action=volume level=louder"),
    ),
    ("lower the volume", En, Some("#action=volume level=quieter")),
    ("speak louder", En, Some("#action=volume level=louder")),
    ("set the volume to 50", En, Some("#action=volume level=low")),
    (
        "set the volume to 50%",
        En,
        Some("#action=volume level=low"),
    ),
    ("set the volume to 150", En, None),
    ("alza il volume", It, Some("#action=volume level=louder")),
    (
        "abbassa un po' il volume",
        It,
        Some("#action=volume level=quieter"),
    ),
    ("metti il volume a 30", It, Some("#action=volume level=low")),
    ("parla più forte", It, Some("#action=volume level=louder")),
    ("il volume del libro è pesante", It, None),
    // voice speed
    ("speak faster", En, Some("#action=voicespeed level=faster")),
    (
        "could you talk a bit more slowly",
        En,
        Some("#action=voicespeed level=slower"),
    ),
    (
        "set your voice speed to 120",
        En,
        Some("#action=voicespeed level=high"),
    ),
    (
        "parla più lentamente",
        It,
        Some("#action=voicespeed level=slower"),
    ),
    (
        "parla più veloce per favore",
        It,
        Some("#action=voicespeed level=faster"),
    ),
    (
        "imposta la velocità della voce a 80",
        It,
        Some("#action=voicespeed level=low"),
    ),
    // greetings
    ("say hello to everyone", En, Some("#action=hello")),
    ("wave", En, Some("#action=hello")),
    ("hello", En, None),
    ("saluta tutti", It, Some("#action=hello")),
    ("fai ciao con la mano", It, Some("#action=hello")),
    ("say namaste", En, Some("#action=namaste")),
    ("greet us the indian way", En, Some("#action=namaste")),
    ("saluta all'indiana", It, Some("#action=namaste")),
    ("namaste", It, Some("#action=namaste")),
    ("say konnichiwa", En, Some("#action=konnichiwa")),
    ("say hello in japanese", En, Some("#action=konnichiwa")),
    ("salutaci in giapponese", It, Some("#action=konnichiwa")),
    // songs, karaoke, movies
    (
        "play let it be",
        En,
        Some("#action=playsong title=let it be"),
    ),
    (
        "please play the song yesterday by the beatles",
        En,
        Some("#action=playsong title=yesterday by the beatles"),
    ),
    (
        "i want to hear bohemian rhapsody",
        En,
        Some("#action=playsong title=bohemian rhapsody"),
    ),
    (
        "play don't stop me now",
        En,
        Some("#action=playsong title=don't stop me now"),
    ),
    ("i like to play football", En, None),
    ("play football with me", En, None),
    ("let's play a game", En, None),
    ("play some music", En, None),
    ("i want to hear about your day", En, None),
    (
        "metti la canzone let it be",
        It,
        Some("#action=playsong title=let it be"),
    ),
    ("suona volare", It, Some("#action=playsong title=volare")),
    (
        "fammi sentire l'anno che verrà",
        It,
        Some("#action=playsong title=l'anno che verrà"),
    ),
    ("suona la chitarra", It, None),
    ("metti la giacca", It, None),
    ("mi piace giocare a calcio", It, None),
    (
        "let's sing let it be",
        En,
        Some("#action=playkaraoke title=let it be"),
    ),
    (
        "play karaoke with imagine",
        En,
        Some("#action=playkaraoke title=imagine"),
    ),
    (
        "facciamo il karaoke di volare",
        It,
        Some("#action=playkaraoke title=volare"),
    ),
    (
        "cantiamo nel blu dipinto di blu",
        It,
        Some("#action=playkaraoke title=nel blu dipinto di blu"),
    ),
    (
        "play the movie the lion king",
        En,
        Some("#action=playmovie title=the lion king"),
    ),
    (
        "let's watch the film frozen",
        En,
        Some("#action=playmovie title=frozen"),
    ),
    (
        "metti il film la vita è bella",
        It,
        Some("#action=playmovie title=la vita è bella"),
    ),
    (
        "fammi vedere il film nuovo cinema paradiso",
        It,
        Some("#action=playmovie title=nuovo cinema paradiso"),
    ),
    // knowledge
    (
        "search leonardo da vinci on wikipedia",
        En,
        Some("#action=wikisearch what=leonardo da vinci"),
    ),
    (
        "what does wikipedia say about the moon",
        En,
        Some("#action=wikisearch what=the moon"),
    ),
    (
        "cerca su wikipedia dante alighieri",
        It,
        Some("#action=wikisearch what=dante alighieri"),
    ),
    (
        "cerca informazioni su garibaldi",
        It,
        Some("#action=wikisearch what=garibaldi"),
    ),
    ("cerca di calmarti", It, None),
    (
        "how do you say thank you in french",
        En,
        Some("#action=translate language=french what=thank you"),
    ),
    (
        "translate good morning into japanese",
        En,
        Some("#action=translate language=japanese what=good morning"),
    ),
    (
        "traduci buongiorno in inglese",
        It,
        Some("#action=translate language=english what=buongiorno"),
    ),
    (
        "come si dice gatto in tedesco",
        It,
        Some("#action=translate language=german what=gatto"),
    ),
    (
        "what does serendipity mean",
        En,
        Some("#action=dictionary what=serendipity"),
    ),
    (
        "what is the meaning of the word ephemeral",
        En,
        Some("#action=dictionary what=ephemeral"),
    ),
    ("what does that mean", En, None),
    (
        "cosa significa effimero",
        It,
        Some("#action=dictionary what=effimero"),
    ),
    (
        "che cosa vuol dire resilienza",
        It,
        Some("#action=dictionary what=resilienza"),
    ),
    ("cosa vuol dire questo", It, None),
    // moving
    ("move forward", En, Some("#action=move where=forward")),
    (
        "step a bit to the left",
        En,
        Some("#action=move where=left"),
    ),
    ("spostati a destra", It, Some("#action=move where=right")),
    ("fai un passo indietro", It, Some("#action=move where=back")),
    ("go back", En, Some("#action=go where=back")),
    // The robot's go behaviour walks forward, back, left or right: no turning round.
    ("turn around", En, None),
    ("go ahead", En, None),
    ("vai dritto", It, Some("#action=go where=forward")),
    ("girati", It, None),
    ("vai avanti", It, None),
    ("go to the kitchen", En, Some("#action=goto where=kitchen")),
    (
        "can you go to the living room",
        En,
        Some("#action=goto where=living room"),
    ),
    (
        "take me to the entrance",
        En,
        Some("#action=goto where=entrance"),
    ),
    ("i'd like to go to the sea", En, None),
    ("go to hell", En, None),
    ("vai in cucina", It, Some("#action=goto where=cucina")),
    ("portami alla porta", It, Some("#action=goto where=porta")),
    ("vai a prendere il caffè", It, None),
    ("vorrei andare al mare", It, None),
    (
        "remember this place as the kitchen",
        En,
        Some("#action=learnplace where=kitchen"),
    ),
    (
        "this room is called the library",
        En,
        Some("#action=learnplace where=library"),
    ),
    (
        "memorizza questo posto come cucina",
        It,
        Some("#action=learnplace where=cucina"),
    ),
    (
        "questo posto si chiama sala riunioni",
        It,
        Some("#action=learnplace where=sala riunioni"),
    ),
    (
        "set your position to the kitchen",
        En,
        Some("#action=setposition where=kitchen"),
    ),
    (
        "imposta la tua posizione in cucina",
        It,
        Some("#action=setposition where=cucina"),
    ),
    ("forget the map", En, Some("#action=forgetmap")),
    ("forget all the places", En, Some("#action=forgetmap")),
    ("cancella la mappa", It, Some("#action=forgetmap")),
    ("i forgot the map at home", En, None),
    // rest and wake up
    ("go to sleep", En, Some("#action=rest")),
    ("take a rest", En, Some("#action=rest")),
    ("riposati", It, Some("#action=rest")),
    ("vai a dormire", It, Some("#action=rest")),
    ("i need some rest", En, None),
    ("wake up pepper", En, Some("#action=wakeup")),
    ("svegliati", It, Some("#action=wakeup")),
    ("i wake up at seven", En, None),
    // body
    ("give me a hug", En, Some("#action=hug")),
    ("can i have a hug", En, Some("#action=hug")),
    ("abbracciami", It, Some("#action=hug")),
    ("dammi un abbraccio", It, Some("#action=hug")),
    ("i hugged my mother", En, None),
    ("shake my hand", En, Some("#action=handshake")),
    ("let's shake hands", En, Some("#action=handshake")),
    ("stringiamoci la mano", It, Some("#action=handshake")),
    ("dammi la mano", It, Some("#action=handshake")),
    ("follow me", En, Some("#action=followme")),
    ("come with us", En, Some("#action=followme")),
    ("seguimi", It, Some("#action=followme")),
    ("vieni con me", It, Some("#action=followme")),
    ("my brother follows me everywhere", En, None),
    // explanations
    (
        "tell me about your privacy policy",
        En,
        Some("#action=privacy"),
    ),
    ("what do you do with my data", En, Some("#action=privacy")),
    ("parlami della privacy", It, Some("#action=privacy")),
    ("come usi i miei dati", It, Some("#action=privacy")),
    ("privacy is important to me", En, None),
    (
        "show me the instructions",
        En,
        Some("#action=showinstructions what="),
    ),
    (
        "how do i use you",
        En,
        Some("#action=showinstructions what="),
    ),
    (
        "mostrami le istruzioni",
        It,
        Some("#action=showinstructions what="),
    ),
    (
        "show me an exercise for the arms",
        En,
        Some("#action=showexercise what=arms"),
    ),
    (
        "show me the squat exercise",
        En,
        Some("#action=showexercise what=squat"),
    ),
    ("show me an exercise", En, None),
    (
        "mostrami l'esercizio per le gambe",
        It,
        Some("#action=showexercise what=gambe"),
    ),
    (
        "facciamo un esercizio di respirazione",
        It,
        Some("#action=showexercise what=respirazione"),
    ),
    // ordinary conversation
    ("can you play", En, None),
    ("i want to go home", En, None),
    ("tell me about yourself", En, None),
    ("what is your name", En, None),
    ("what do you think about the weather", En, None),
    ("do you like the weather in genoa", En, None),
    ("turn off the lights", En, None),
    ("follow me on instagram", En, None),
    ("what does friendship mean to you", En, None),
    ("cosa significa per te l'amicizia", It, None),
    ("che tempo fa di solito in estate da voi", It, None),
    ("mi piace cantare sotto la doccia", It, None),
    ("i like football", En, None),
    ("my favourite movie is the lion king", En, None),
    ("yes", En, None),
    ("", En, None),
    ("   ", It, None),
    ("mi piace molto la pizza", It, None),
    ("pepper", En, None),
    ("per favore", It, None),
];

#[test]
fn the_table() {
    let mut actions_seen = std::collections::HashSet::new();
    for &(text, language, expected) in TABLE {
        check((text, language), expected);
        if let Some(r) = recognize(text, language) {
            actions_seen.insert((r.action, language));
        }
    }
    for &action in Action::ALL {
        for language in [En, It] {
            assert!(
                actions_seen.contains(&(action, language)),
                "{action} has no {language:?} row"
            );
        }
    }
    assert!(TABLE.len() >= 60);
}

#[test]
fn the_shipped_request_files_load() {
    let recognizer = Recognizer::shipped().unwrap_or_else(|e| panic!("{e}"));
    assert!(recognizer.english.rules.len() > 100 && recognizer.italian.rules.len() > 100);
}

const ENGLISH_FILE: &str = include_str!("../../../../ontology/plan-requests.en.toml");

/// The shipped English file with the first `from` replaced by `to`; the error it gives and
/// the line of the change.
fn broken(from: &str, to: &str) -> (RulesError, usize) {
    let at = ENGLISH_FILE
        .find(from)
        .expect("the text to break is in the file");
    let line = ENGLISH_FILE[..at].matches('\n').count() + 1;
    let text = ENGLISH_FILE.replacen(from, to, 1);
    let italian = (
        "it.toml",
        include_str!("../../../../ontology/plan-requests.it.toml"),
    );
    match Recognizer::load(("en.toml", &text), italian) {
        Ok(_) => panic!("{from:?} -> {to:?} was accepted"),
        Err(e) => (e, line),
    }
}

#[test]
fn a_broken_request_file_is_refused_naming_file_and_line() {
    let cases = [
        (
            "params = \"weather\"",
            "params = \"wether\"",
            "unknown parameter rule",
        ),
        ("action = \"time\"", "action = \"clock\"", "unknown action"),
        (
            "pattern = \"@tellme the weather",
            "pattern = \"@tell the weather",
            "unknown group",
        ),
        ("{lang:language}", "{lang:languages}", "unknown vocabulary"),
        ("\"ok\",", "\"Okay\",", "not in folded form"),
        (
            "[\"forwards\", \"forward\"]",
            "[\"Forwards\", \"forward\"]",
            "not in folded form",
        ),
        (
            "[\"forwards\", \"forward\"]",
            "[\"for__wards\", \"forward\"]",
            "\"\"",
        ),
    ];
    for (from, to, message) in cases {
        let (error, line) = broken(from, to);
        assert_eq!(error.file, "en.toml");
        assert_eq!(error.line, line, "{from:?}: {error}");
        assert!(error.message.contains(message), "{from:?}: {error}");
        assert!(error.to_string().starts_with(&format!("en.toml:{line}: ")));
    }
    // Syntax and shape: the line of the bad value, unknown keys refused.
    let (error, line) = broken("tail = \"", "tail = ");
    assert_eq!(error.line, line, "{error}");
    let (error, line) = broken("[[rules]]\naction", "[[rules]]\nactoin");
    assert!(error.line == line || error.line == line + 1, "{error}");
    assert!(error.message.contains("actoin"), "{error}");
}

#[test]
fn plan_sentences_are_localized() {
    let en = recognize("turn the volume up", En).unwrap();
    assert_eq!(en.plan_sentence, "Sure, I'm turning the volume up.");
    let it = recognize("alza il volume", It).unwrap();
    assert_eq!(it.plan_sentence, "Certo, alzo il volume.");
    let weather = recognize("che tempo fa a genova", It).unwrap();
    assert_eq!(weather.plan_sentence, "Vediamo che tempo fa a genova.");
    let translate = recognize("how do you say thank you in french", En).unwrap();
    assert_eq!(
        translate.plan_sentence,
        "Let me translate thank you into French."
    );
}

#[test]
fn free_text_comes_last_and_single_words_are_single() {
    let r = recognize("translate good morning into japanese", En).unwrap();
    assert_eq!(
        r.parameters,
        vec![
            ("language", "japanese".to_owned()),
            ("what", "good morning".to_owned())
        ]
    );
    assert!(r.plan.ends_with("what=good morning"));
}

#[test]
fn accents_and_case_are_folded_but_kept_in_parameters() {
    check(
        ("Che tempo farà a Forlì?", It),
        Some("#action=weather city=forlì"),
    );
    check(("CHE ORE SONO", It), Some("#action=time"));
    check(("che ora e", It), Some("#action=time"));
    check(
        ("Play, Let It Be!", En),
        Some("#action=playsong title=let it be"),
    );
    check(("what’s the time", En), Some("#action=time"));
}

#[test]
fn every_spelling_of_a_language_picks_its_rules() {
    // The shared parser (tested in `dialogue-state`): what matters here is that each
    // spelling reaches the same rules.
    for (spelling, text, plan) in [
        ("en_US.UTF-8", "what time is it", "#action=time"),
        ("EN-gb", "what time is it", "#action=time"),
        ("english", "what time is it", "#action=time"),
        ("it_IT.UTF-8", "che ore sono", "#action=time"),
        ("it-CH", "che ore sono", "#action=time"),
        ("ita", "che ore sono", "#action=time"),
    ] {
        let language: Language = spelling.parse().unwrap();
        check((text, language), Some(plan));
    }
    let err = "de-DE".parse::<Language>().unwrap_err();
    assert!(err.to_string().contains("de-DE"), "{err}");
}

#[test]
fn keys_are_folded_like_the_rest_of_the_system() {
    for text in ["Che tempo farà a Forlì?", "perche\u{301} l'œuvre Straße"] {
        let keys: Vec<String> = tokenize(text, It).into_iter().map(|t| t.key).collect();
        assert_eq!(keys.join(" "), dialogue_state::fold_text(text), "{text:?}");
    }
    // A decomposed accent stays in the word as said.
    let tokens = tokenize("citta\u{300} bella", It);
    assert_eq!(tokens[0].raw, "citta\u{300}");
    assert_eq!(tokens[1].key, "bella");
}

#[test]
fn tokens_keep_elisions() {
    let tokens = tokenize("dell'acqua, per favore!", It);
    let keys: Vec<&str> = tokens.iter().map(|t| t.key.as_str()).collect();
    assert_eq!(keys, ["dell", "acqua", "per", "favore"]);
    assert_eq!(join_raw(&tokens[..2]), "dell'acqua");
    let tokens = tokenize("what's 'this'", En);
    let keys: Vec<&str> = tokens.iter().map(|t| t.key.as_str()).collect();
    assert_eq!(keys, ["whats", "this"]);
}

#[test]
fn long_and_odd_input_is_handled() {
    let long = "la ".repeat(5000);
    assert_eq!(recognize(&long, It), None);
    assert_eq!(recognize("#action=hug level=up", En), None);
    assert_eq!(
        recognize("🤖 give me a hug 🤗", En).map(|r| r.action),
        Some(Action::Hug)
    );
    assert_eq!(recognize("\u{0}\u{7f}", En), None);
}

#[test]
fn time_words_end_requests_but_stay_in_titles() {
    check(("what time is it now", En), Some("#action=time"));
    check(("dimmi l'ora adesso", It), Some("#action=time"));
    check(("wake up now", En), Some("#action=wakeup"));
    check(
        ("play don't stop me now", En),
        Some("#action=playsong title=don't stop me now"),
    );
    check(
        ("play let it be please", En),
        Some("#action=playsong title=let it be"),
    );
}

#[test]
fn slots_of_articles_only_are_empty() {
    check(("go to the", En), None);
    check(("play the", En), None);
    check(("mostrami l'esercizio", It), None);
    check(("vai alla", It), None);
}

/// What the 2024 client (`CAIRclient_SoftBank_actions.perform_action`) reads of each plan
/// item: every key with `key=(\w+)` (a word) or `key=(.*)` (the rest of the item), each
/// mandatory (`re.findall(...)[0]` raises without it), and the values the robot's behaviours
/// accept where they keep a list.
#[test]
fn every_plan_item_reads_as_the_2024_client_reads_it() {
    const WORD: bool = true;
    const REST: bool = false;
    let reads = |action: &str| -> &[(&str, bool)] {
        match action {
            "volume" | "voicespeed" => &[("level", WORD)],
            "weather" => &[("city", REST)],
            "playsong" | "playkaraoke" | "playmovie" => &[("title", REST)],
            "wikisearch" | "dictionary" | "showinstructions" | "showexercise" => &[("what", REST)],
            "translate" => &[("language", WORD), ("what", REST)],
            "move" | "go" => &[("where", WORD)],
            "learnplace" | "setposition" | "goto" => &[("where", REST)],
            _ => &[],
        }
    };
    let accepted = |action: &str, key: &str| -> Option<&[&str]> {
        match (action, key) {
            ("volume", "level") => Some(&["louder", "quieter", "high", "normal", "low"]),
            ("voicespeed", "level") => Some(&["faster", "slower", "high", "normal", "low"]),
            ("move" | "go", "where") => Some(&["forward", "back", "left", "right"]),
            _ => None,
        }
    };
    let mut checked = 0;
    for (text, language, expected) in TABLE {
        let Some(request) = recognize(text, *language) else {
            continue;
        };
        assert!(expected.is_some(), "{text:?}");
        let item = request.plan.strip_prefix("#action=").unwrap();
        let action: String = item.chars().take_while(|c| c.is_alphanumeric()).collect();
        assert_eq!(action, request.action.name());
        for &(key, word) in reads(&action) {
            let at = item
                .find(&format!(" {key}="))
                .unwrap_or_else(|| panic!("{text:?}: the client reads {key}= of {item:?}"));
            let rest = &item[at + key.len() + 2..];
            let value: String = if word {
                rest.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect()
            } else {
                // Greedy to the end: nothing may follow it.
                assert!(
                    !rest.contains('='),
                    "{text:?}: {key}= is not last in {item:?}"
                );
                rest.to_owned()
            };
            if word {
                // The whole value is one word (`\w+` would cut "zh-tw" or "living room").
                let after = &rest[value.len()..];
                assert!(
                    !value.is_empty() && (after.is_empty() || after.starts_with(' ')),
                    "{text:?}: {key}= {rest:?}"
                );
            }
            if let Some(list) = accepted(&action, key) {
                assert!(list.contains(&value.as_str()), "{text:?}: {key}={value}");
            }
            if action == "translate" && key == "language" {
                // The translator capitalises it and looks it up among NAOqi's English names.
                assert!(LANGUAGES_FOR_TEST.contains(&value.as_str()), "{value}");
            }
        }
        checked += 1;
    }
    assert!(checked > 100, "{checked}");
}

/// English names of the languages the request files know (the translator's NAOqi names, lower case).
const LANGUAGES_FOR_TEST: &[&str] = &[
    "english",
    "italian",
    "french",
    "spanish",
    "german",
    "japanese",
    "chinese",
    "portuguese",
    "russian",
    "arabic",
    "hindi",
    "dutch",
    "greek",
    "korean",
    "turkish",
    "polish",
    "swedish",
];

#[test]
fn a_request_in_the_other_language_is_taken_and_answered_in_the_sessions() {
    let recognizer = Recognizer::new();
    let english = recognizer
        .recognize_in_session("i want to register", It)
        .unwrap();
    assert_eq!(english.plan, "#action=registration");
    assert_eq!(
        english.plan_sentence,
        "Certo, procediamo con la registrazione."
    );
    let italian = recognizer
        .recognize_in_session("che tempo fa a genova", En)
        .unwrap();
    assert_eq!(italian.plan, "#action=weather city=genova");
    assert_eq!(italian.plan_sentence, "Let me check the weather in genova.");
    // The session's own rules come first, and talk stays talk in either.
    assert_eq!(
        recognizer
            .recognize_in_session("registrami", It)
            .unwrap()
            .plan_sentence,
        "Certo, procediamo con la registrazione."
    );
    assert_eq!(recognizer.recognize_in_session("i like pizza", It), None);
    assert_eq!(
        recognizer.recognize_in_session("mi piace la pizza", En),
        None
    );
}
