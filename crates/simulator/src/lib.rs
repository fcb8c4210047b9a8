//! A group-conversation simulator: participants with dominance, responsiveness, shyness
//! and affinity, talking with the robot through the real server.
//!
//! This crate owns the *people*: who they are ([`traits`]), how they react to the robot
//! ([`model`], pure logic over a seeded ChaCha generator), what they say ([`bank`]), and a
//! session driver ([`session`]) that makes a simulated group talk to a real Hub through
//! the simulated Pepper client (`pepper-client`), exactly as the robot does: turn XML,
//! client-side statistics, dialogue state carried from answer to answer. It owns no server
//! logic and no analysis (`cair experiment` runs the sessions, the `study` crate analyses
//! the Hub's logs).
//!
//! **Architecture Invariant: the participants do not know the policy.** They react only
//! to what the robot does: whether it says one of their names (they hear their name; they
//! do not read the dialogue state), whether it asks a question, the subject, how long it
//! speaks. The policy code is passed to the Hub when the session starts and to nothing
//! else. Every policy's groups are drawn from the same [`TraitDistribution`].
//!
//! **Reproducible:** a session's seed fixes the group, the names, the profile ids, every
//! behavioural choice and (sent to the Hub) the server's own random choices. Only the Hub's
//! session id (a fresh UUID, the log's file name) differs between two runs.
//!
//! # The participant model
//!
//! Each participant has stable [`Traits`], drawn per group:
//!
//! | trait | distribution (default) | what it does |
//! |---|---|---|
//! | dominance d | Normal(0.5, 0.22) in [0.02, 0.98] | open-floor rate × e^(3.5(d−0.5)) (×0.25 … ×4); mean piece length 1.5 + 4.5d s |
//! | addressed responsiveness | Uniform(0.7, 1.0) | rate of answering when named: 1.5/s × it |
//! | bystander responsiveness | Uniform(0.05, 0.4) | when someone else is named, their rates × it |
//! | initial shyness | Normal(0.6 − 0.6d, 0.15) in [0, 0.9] | rates × (1 − shyness), pieces × (1 − 0.5 shyness), hesitations; fades as e^(−t/300 s) × 0.85^(pieces said) |
//! | continuation | `behaviour.continuation_boost` (0; fitted: `simulator::fit`) | the last speaker's open-floor rate × (1 + boost), when the robot names nobody: children talking on with the robot |
//! | pauses | `behaviour.pause_split` (0; fitted) | probability that what one says is cut by a pause into two pieces of the same speaker (the recorder closes a segment after 0.5 s of silence) |
//! | sub-group, affinity | sizes 1 (30 %), 2 (55 %), 3 (15 %); affinity Uniform(0.4, 1.0) | following a friend: rates × (1 + 2.5 affinity); friends share a favourite subject |
//! | speaking rate | Normal(2.2, 0.25) words/s in [1.5, 3.2] | words of a piece |
//! | interests | 3 subject families, one shared with friends | what they talk about, whether they say yes |
//!
//! **A turn** ([`Group::respond`]), after the robot has spoken: every participant starts
//! speaking after an exponential waiting time with their own rate (a *hazard race*, the
//! classic model of turn-taking as self-selection): named → `1.5 · responsiveness ·
//! (1 − shyness/2)`; nobody named → `0.5 · e^(3.5(d−0.5)) · (1 − shyness) · friend factor`
//! (× the continuation for the last speaker); someone else named → the same without the
//! continuation, times their bystander responsiveness. The first to start
//! takes the floor (the silence before it counts as conversation time, at most 8 s). After
//! each piece the others may follow within the recorder's 2 s end-of-turn silence, with
//! rate `0.06 · e^(3.5(d−0.5)) · (1 − shyness) · restraint · friend factor` (and the named
//! participant, if someone answered in their place, at their answering rate); otherwise the
//! turn ends. At most 5 pieces a turn. A piece's intended length is log-normal (σ = 0.45)
//! around `(1.5 + 4.5d)(1 − shyness/2)` s, 0.6 × that when chiming in; its words are that
//! time (less the recorder's 0.8 s of pre-roll and trailing silence) at the speaking rate,
//! and its recorded duration is recomputed from the words actually composed.
//!
//! **What they say** ([`bank`]): an answer to a (yes/no) question starts with yes or no 70 %
//! of the time, positive with probability 0.9 for a favourite subject and 0.55 otherwise; a
//! positive answer stays on the robot's subject 75 % of the time, a negative one often says
//! "i prefer …" and moves to a favourite subject; chiming in often starts with "me too" and
//! stays on the previous speaker's subject (80 % for a friend). Sentences name the
//! ontology's keywords, so the Dialogue Manager follows topic changes; 2 % of first pieces
//! are requests to the robot (the time, the weather, a hug) for the Plan Manager. A shy
//! participant sometimes only hesitates ("i don't know").
//!
//! **Time** (15 minutes of conversation per session): the robot speaks at 2.5 words/s and
//! each plan action takes 4 s; each turn adds the first silence, the pieces and the gaps
//! between them, the recorder's 2 s closing silence and 2 s of system latency (speech
//! recognition, speaker identification, the server). With the defaults a turn lasts 15-18
//! s and a session has 45-60 turns, like the paper's 40-60. The recorder fails to identify
//! the speaker of a piece (confidence below its threshold, so the generic speaker is sent)
//! with probability `0.05 + 0.4 · e^(−speech/1.5 s)`: short clips carry little voice; about
//! 13 % of the pieces overall ([`Identification`]).
//!
//! # Why these values are plausible for 11-13-year-olds
//!
//! - *Speaking rate*: children of this age articulate about 2-2.5 words/s in spontaneous
//!   speech, a little below adults' 2.5-3; the recorder's segments include ~0.8 s of
//!   silence (20 chunks of pre-roll, 0.5 s before a segment closes), so words per recorded
//!   second come out near 1.7, which is the ratio of the paper's word-count error to its
//!   speaking-time error (66/40, 14/8, 32/19).
//! - *Piece lengths* of 1.5-6 s: answers to a robot's yes/no question are short ("yes i have
//!   a dog called rocky"), talkative children add a sentence or two; log-normal because
//!   utterance durations are right-skewed.
//! - *Dominance spread*: in unmoderated groups of four pre-adolescents a talkative child
//!   often holds the floor several times as much as the quietest (the paper's Fig. 3: one
//!   dominant speaker under N); a factor 0.25-4 in floor-taking rates gives such groups,
//!   and the normal spread makes some groups naturally balanced (the paper's large sd).
//! - *Responsiveness*: at school, with an adult-like robot naming them, children nearly
//!   always answer (0.7-1) and mostly let the named classmate speak; a bold minority
//!   answers for them (bystander 0.05-0.4, higher effect for the dominant).
//! - *Shyness*: the paper notes silences "due to initial shyness or uncertainty about what
//!   to say"; a five-minute time constant and warming up with each utterance means most of
//!   it is gone by mid-session.
//! - *Sub-groups*: classmates come in pairs and trios of friends who back each other up
//!   and speak right after each other, the premise of the paper's Community policy.
//!
//! **Fitted to the baseline.** `cair experiment --fit` estimates seven of these parameters
//! (see [`fit`]) from the paper's N row alone, on fitting groups disjoint from the
//! experiment's; the defaults above are the prior it starts from.
//!
//! None of these parameters was tuned per policy: the same group distribution and
//! behaviour serve every policy, and the policy reaches the participants only through
//! what the robot says.

pub mod bank;
pub mod fit;
pub mod model;
mod random;
pub mod session;
pub mod traits;

pub use model::{Behaviour, Group, RobotAct, Utterance};
pub use random::mix_seed;
pub use session::{
    Identification, Participant, SentPiece, SessionConfig, SessionReport, SimulatedTurn,
    SimulationParams, run_session,
};
pub use traits::{TraitDistribution, Traits};

/// Everything that can go wrong in a simulated session.
#[derive(Debug, thiserror::Error)]
pub enum SimulatorError {
    /// A parameter is out of range.
    #[error("invalid simulator configuration: {0}")]
    InvalidConfig(String),
    /// The Hub could not be reached or answered badly.
    #[error("the robot client failed: {0}")]
    Client(#[from] pepper_client::ClientError),
    /// A turn could not be built.
    #[error("invalid turn: {0}")]
    Dialogue(#[from] dialogue_state::DialogueError),
}
