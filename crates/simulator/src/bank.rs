//! What simulated children say: a small built-in bank of plausible utterances of 11-13
//! year-olds, grouped in *families* that cover every topic of the shipped ontology.
//!
//! Sentences are written as the recorder delivers them (lower case, no punctuation but
//! apostrophes) and name things with the ontology's own keywords ("i have a dog", "we
//! went to the beach"), so the Dialogue Manager recognises topics and switches when a child
//! brings up something else, and the Plan Manager sees a few genuine requests. English
//! only: the simulator refuses other languages rather than speak English to an Italian
//! ontology.

use rand::Rng;

use crate::random::pick;

/// Topics and what children say about them.
#[derive(Debug)]
pub struct Family {
    /// Short name (also what a child says they prefer: "i prefer football").
    pub name: &'static str,
    /// Ontology topic ids this family covers.
    pub topics: &'static [&'static str],
    /// Things a child says when they like the subject.
    pub sentences: &'static [&'static str],
}

/// The families; every topic id of `ontology/cair-topics.ttl` is in exactly one (a test
/// checks it against the shipped ontology).
pub const FAMILIES: &[Family] = &[
    Family {
        name: "school",
        topics: &["School", "SchoolSubjects", "Homework"],
        sentences: &[
            "my favourite subject is art because we can draw",
            "our teacher is really nice but she gives us a lot of homework",
            "i do my homework after lunch every day",
            "we have a test on friday and i have to study",
            "i like the lessons in the afternoon more",
            "my grades are good this year",
            "the best part of school is the break with my classmates",
        ],
    },
    Family {
        name: "maths",
        topics: &["Mathematics"],
        sentences: &[
            "i like maths because i am good at numbers",
            "geometry is easy but fractions are hard",
            "we are doing equations in maths now",
            "i know all the times tables by heart",
            "maths is difficult for me sometimes",
        ],
    },
    Family {
        name: "science",
        topics: &["Science"],
        sentences: &[
            "we did an experiment in the laboratory with water and salt",
            "i want to be a scientist when i grow up",
            "biology is cool because we study the human body",
            "in science we learned about volcanoes and earthquakes",
            "chemistry experiments are the best",
        ],
    },
    Family {
        name: "history and geography",
        topics: &["History", "Geography"],
        sentences: &[
            "i like history especially the ancient romans",
            "the egyptians built the pyramids and that's amazing",
            "in geography we study the rivers of italy",
            "i know all the capital cities of europe",
            "knights and castles are my favourite part of history",
            "i like looking at maps and the atlas",
        ],
    },
    Family {
        name: "english",
        topics: &["ForeignLanguages"],
        sentences: &[
            "i study english and french at school",
            "english is easy because i watch videos in english",
            "i want to learn spanish too",
            "the grammar is hard but i like the vocabulary",
        ],
    },
    Family {
        name: "school trips",
        topics: &["SchoolTrips"],
        sentences: &[
            "last year our school trip was to the aquarium",
            "we went on a field trip to a museum in turin",
            "i love school trips because we take the bus together",
            "this year the class trip is to florence",
        ],
    },
    Family {
        name: "sports",
        topics: &["Sports", "TeamSports", "IndividualSports", "Exercise"],
        sentences: &[
            "i do sport three times a week",
            "i have training on tuesday and thursday",
            "our team won the tournament last month",
            "my coach says i am getting better",
            "i like watching the olympics on tv",
            "i run a race every spring with my dad",
        ],
    },
    Family {
        name: "football",
        topics: &["Football"],
        sentences: &[
            "i play football with my friends every saturday",
            "i support genoa and we go to the stadium",
            "i am the goalkeeper of my team",
            "i scored two goals in the last match",
            "my dad supports sampdoria but i like juventus",
            "i watch the champions league with my brother",
        ],
    },
    Family {
        name: "basketball",
        topics: &["Basketball", "Volleyball"],
        sentences: &[
            "i play basketball in a team near my house",
            "i like the nba and my favourite player is lebron",
            "i can do a three pointer sometimes",
            "i play volleyball at school and i like the spike",
            "in summer we play beach volley at the sea",
        ],
    },
    Family {
        name: "tennis",
        topics: &["Tennis"],
        sentences: &[
            "i play tennis with my sister",
            "i watched sinner win on tv",
            "i play ping pong with my grandpa",
            "my racket is blue and white",
        ],
    },
    Family {
        name: "swimming",
        topics: &["Swimming"],
        sentences: &[
            "i go swimming in the pool twice a week",
            "i can swim freestyle and breaststroke",
            "i like diving into the swimming pool",
            "my cousin plays water polo",
        ],
    },
    Family {
        name: "cycling",
        topics: &["Cycling", "Skiing"],
        sentences: &[
            "i ride my bike to school when it's sunny",
            "i have a mountain bike and we go in the hills",
            "in winter we go skiing in the mountains",
            "i want to learn snowboarding",
            "i went ice skating at christmas",
        ],
    },
    Family {
        name: "karate",
        topics: &["MartialArts"],
        sentences: &[
            "i do karate and i am a green belt",
            "judo is fun because you learn to fall",
            "my brother does taekwondo",
            "i want to get a black belt one day",
        ],
    },
    Family {
        name: "animals",
        topics: &["Animals", "WildAnimals", "SeaAnimals", "Dinosaurs", "Birds"],
        sentences: &[
            "my favourite animal is the tiger",
            "we went to the zoo and saw the lions and the elephants",
            "i love dolphins and sharks",
            "the aquarium of genoa has a lot of fish and penguins",
            "i know a lot about dinosaurs like the t rex",
            "there are seagulls everywhere in genoa",
        ],
    },
    Family {
        name: "pets",
        topics: &["Pets", "Dogs", "Cats", "SmallPets"],
        sentences: &[
            "i have a dog called rocky and i walk the dog every evening",
            "my cat sleeps on my bed all day",
            "i have two hamsters and a rabbit",
            "i want a puppy but my mum says no",
            "my grandma has a cat and two dogs",
            "i feed my fish every morning",
        ],
    },
    Family {
        name: "music",
        topics: &[
            "Music",
            "MusicGenres",
            "PopMusic",
            "RockMusic",
            "RapMusic",
            "ClassicalMusic",
            "Concerts",
        ],
        sentences: &[
            "i listen to music all the time on my phone",
            "i like pop music and taylor swift",
            "my dad listens to rock music in the car",
            "i went to a concert with my mum last summer",
            "i like rap music and italian rappers",
            "my favourite song is on the radio every day",
        ],
    },
    Family {
        name: "piano",
        topics: &["PlayingInstruments", "Singing"],
        sentences: &[
            "i play the piano and i have lessons on monday",
            "i am learning to play the guitar",
            "i sing in the school choir",
            "i play the flute at school",
            "i like singing in the shower",
        ],
    },
    Family {
        name: "films",
        topics: &[
            "Films",
            "AnimatedFilms",
            "SuperheroFilms",
            "FantasyFilms",
            "TVSeries",
        ],
        sentences: &[
            "my favourite film is spider man",
            "i watched harry potter many times",
            "i like cartoons and animated films like inside out",
            "i watch a tv series on netflix with my sister",
            "we go to the cinema on sunday sometimes",
            "marvel films are the best",
        ],
    },
    Family {
        name: "video games",
        topics: &[
            "VideoGames",
            "BuildingGames",
            "ActionGames",
            "SportsVideoGames",
            "NintendoGames",
        ],
        sentences: &[
            "i play minecraft with my friends online",
            "i like fortnite but my mum says it's too violent",
            "i play fifa on the playstation",
            "i have a nintendo switch and i play mario kart",
            "i play video games at the weekend",
            "i build houses in minecraft",
        ],
    },
    Family {
        name: "pizza",
        topics: &[
            "Food",
            "ItalianFood",
            "Pizza",
            "Pasta",
            "GenoeseFood",
            "HealthyEating",
        ],
        sentences: &[
            "my favourite food is pizza margherita",
            "i love pasta with pesto",
            "my grandma makes the best focaccia in genoa",
            "i eat a lot of fruit and vegetables",
            "on sunday we eat lasagne at my grandparents",
            "i don't like fish very much",
        ],
    },
    Family {
        name: "ice cream",
        topics: &["Desserts", "IceCream", "Cooking", "Baking"],
        sentences: &[
            "i love chocolate ice cream",
            "i like to bake cakes with my mum",
            "i can cook pancakes by myself",
            "tiramisu is my favourite dessert",
            "we made biscuits for christmas",
        ],
    },
    Family {
        name: "holidays",
        topics: &["Holidays", "Beach", "Mountains", "TravelAbroad", "Camping"],
        sentences: &[
            "in summer we go to the beach in liguria",
            "i went to spain on holiday with my family",
            "we go to the mountains every august",
            "i went camping and we slept in a tent",
            "i want to travel to america one day",
            "my summer holidays were at the sea",
        ],
    },
    Family {
        name: "birthdays",
        topics: &[
            "Celebrations",
            "Christmas",
            "Birthdays",
            "Halloween",
            "Parties",
        ],
        sentences: &[
            "my birthday is in may and i had a party",
            "at christmas we go to my grandparents",
            "for halloween i dressed up as a zombie",
            "i like parties with my friends",
            "i got a new bike for my birthday",
        ],
    },
    Family {
        name: "friends",
        topics: &[
            "Friends",
            "Classmates",
            "Family",
            "Grandparents",
            "Siblings",
            "Grandchildren",
            "Memories",
        ],
        sentences: &[
            "my best friend is in my class",
            "i have a little brother and he is annoying",
            "i see my grandparents every sunday",
            "i have a big sister who is at high school",
            "my classmates are really funny",
            "i remember when we were little and played in the park",
        ],
    },
    Family {
        name: "drawing",
        topics: &[
            "Hobbies",
            "Reading",
            "Comics",
            "Drawing",
            "Dance",
            "BoardGames",
            "Gardening",
            "Crafts",
        ],
        sentences: &[
            "i like drawing and painting in my free time",
            "i read a lot of books and comics like manga",
            "i do dance lessons twice a week",
            "we play board games like monopoly at home",
            "i help my grandpa in the garden",
            "i make bracelets and crafts with my friends",
        ],
    },
    Family {
        name: "sleep",
        topics: &["Health", "Sleep"],
        sentences: &[
            "i go to bed at ten but i am always tired in the morning",
            "i try to eat healthy and do sport",
            "i was ill last week and stayed at home",
            "i sleep a lot at the weekend",
        ],
    },
    Family {
        name: "nature",
        topics: &["News", "Weather", "Environment"],
        sentences: &[
            "it rained a lot this week",
            "we should recycle plastic to protect the environment",
            "i watch the news with my parents sometimes",
            "i like when it snows but it never snows in genoa",
            "we cleaned the beach with the school to help the environment",
        ],
    },
    Family {
        name: "robots",
        topics: &[
            "Technology",
            "Robots",
            "Smartphones",
            "SocialMedia",
            "Space",
        ],
        sentences: &[
            "i think robots are really cool",
            "i have a smartphone since last year",
            "i watch videos on youtube every day",
            "i want to be an astronaut and go to the moon",
            "i like learning about the planets and the stars",
            "can robots feel emotions",
        ],
    },
];

/// Short answers to a yes/no question, the way children start an answer.
pub const YES: &[&str] = &[
    "yes",
    "yeah",
    "yes i do",
    "yes a lot",
    "of course",
    "yes i like it",
];
pub const NO: &[&str] = &[
    "no",
    "not really",
    "no i don't",
    "no not much",
    "no not very much",
];
/// Chiming in after someone else.
pub const CHIME_IN: &[&str] = &["me too", "yes me too", "same", "really", "i also", "and"];
/// Hesitation of a shy or unsure child.
pub const UNSURE: &[&str] = &[
    "i don't know",
    "maybe",
    "um i'm not sure",
    "i don't remember",
];
/// Requests to the robot, which the Plan Manager recognises; children ask them now and then.
pub const REQUESTS: &[&str] = &[
    "what time is it",
    "can you say hello in japanese",
    "what's the weather like in genoa today",
    "can you give us a hug",
    "what day is it today",
    "can you say hi",
];

/// The family covering an ontology topic id.
pub fn family_of(topic: &str) -> Option<usize> {
    FAMILIES.iter().position(|f| f.topics.contains(&topic))
}

/// Appends sentences of `family` to `words` until about `target` words are reached; the
/// last sentence is cut when it would overshoot by more than a few words (children break
/// off mid-sentence; the recorder transcribes what was said).
pub(crate) fn fill(
    rng: &mut impl Rng,
    words: &mut Vec<&'static str>,
    family: usize,
    target: usize,
) {
    let family = &FAMILIES[family];
    // A child does not repeat themselves within one piece: at most every sentence once.
    for _ in 0..family.sentences.len() {
        if words.len() >= target {
            break;
        }
        let sentence: Vec<&'static str> = pick(rng, family.sentences).split_whitespace().collect();
        let room = target - words.len();
        if sentence.len() > room + 3 {
            words.extend(&sentence[..room.max(3)]);
        } else {
            words.extend(sentence);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_of_the_shipped_ontology_is_in_exactly_one_family() {
        let ontology = ontology::Ontology::shipped().unwrap();
        let mut missing = Vec::new();
        for topic in ontology.topics() {
            let n = FAMILIES
                .iter()
                .filter(|f| f.topics.contains(&topic.id.as_str()))
                .count();
            if n != 1 {
                missing.push(format!("{} in {n} families", topic.id));
            }
        }
        assert!(missing.is_empty(), "{missing:?}");
        for family in FAMILIES {
            for topic in family.topics {
                assert!(
                    ontology.topic(topic).is_some(),
                    "{topic} of {} is not an ontology topic",
                    family.name
                );
            }
        }
    }

    #[test]
    fn sentences_are_what_the_recorder_delivers() {
        let all = FAMILIES
            .iter()
            .flat_map(|f| f.sentences.iter())
            .chain(YES)
            .chain(NO)
            .chain(CHIME_IN)
            .chain(UNSURE)
            .chain(REQUESTS);
        for s in all {
            assert!(
                s.chars()
                    .all(|c| c.is_ascii_lowercase() || c == ' ' || c == '\'' || c.is_ascii_digit()),
                "{s:?}"
            );
            assert_eq!(s.trim(), *s);
            assert!(!s.contains("  "), "{s:?}");
        }
    }

    #[test]
    fn most_sentences_name_a_topic_the_ontology_recognises() {
        let ontology = ontology::Ontology::shipped().unwrap();
        let mut recognised = 0;
        let mut total = 0;
        for family in FAMILIES {
            for s in family.sentences {
                total += 1;
                if ontology.match_topic(s, ontology::Language::En).is_some() {
                    recognised += 1;
                }
            }
        }
        assert!(
            recognised * 10 >= total * 7,
            "only {recognised} of {total} sentences match a topic"
        );
    }
}
