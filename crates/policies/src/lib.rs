//! The paper's addressing policies (Neutral, Balancing, Community; hard and soft), Louvain
//! and the evaluation metrics.
//!
//! This crate owns *whom the robot addresses and whether it replies*, turn by turn, and the
//! per-turn metrics of the paper's evaluation. It does not own the statistics update or the
//! wire types (`dialogue-state`), nor the choice of sentences (the Dialogue Manager).
//!
//! **Architecture Invariant:** pure. No I/O, no HTTP, no logging, no clock, no global
//! randomness: every random choice comes from a ChaCha8 generator seeded from the inputs,
//! so the same inputs always give the same output. Malformed inputs are a [`PolicyError`].
//!
//! # Layout
//!
//! - [`Graph`], [`louvain`], [`modularity`]: weighted undirected graphs in compressed
//!   sparse rows and multi-level Louvain with a resolution parameter; [`LouvainResult`]
//!   keeps each level's partition and modularity. It is networkx's `louvain_communities`
//!   algorithm (visiting order shuffled once per level by ChaCha8 from the seed, best
//!   positive gain, levels until the gain is ≤ 1e-7), except that within a level a node is
//!   re-examined only after a neighbour moved, with a full sweep to confirm convergence.
//!   The speakers' graph (≤ 8 nodes) runs the same algorithm in fixed arrays, step for
//!   step (a property test checks both give the same partition).
//! - [`synthetic`]: seeded planted-partition graphs for the benchmarks.
//! - [`participation`]: the paper's D_i per registered speaker.
//! - [`community_graph`], [`speaker_communities`]: the Community policy's graph and its
//!   partition.
//! - [`Moderator`], [`ModerationState`], [`Decision`]: the policies as a state machine.
//! - [`turn_metrics`]: speaking-time error, word-count error, communities.
//!
//! # How the Dialogue Manager uses it, every turn
//!
//! ```
//! use dialogue_state::{DialogueState, DialogueStatistics, Turn};
//! use policies::{Moderator, ModerationState, PendingQuestion, PolicyConfig, PolicyKind, QuestionChoice};
//!
//! # fn turn(ds: &mut DialogueState, stats: &DialogueStatistics, turn: &Turn) -> Result<(), policies::PolicyError> {
//! let moderator = Moderator::new("BS".parse::<PolicyKind>()?, PolicyConfig::default())?;
//! // A new session starts from `ModerationState::new(seed)`, the seed picked once.
//! let state = ModerationState::load(ds)?.unwrap_or_else(|| ModerationState::new(7));
//! let decision = moderator.decide(stats, turn, &state)?;
//! // ... reply to the turn if `decision.reply_to_answer` (to `decision.answered_by`) ...
//! let mut next = decision.next_state;
//! if let Some(address) = &decision.address {
//!     let question = match &address.question {
//!         QuestionChoice::New => PendingQuestion::new("q-17", "what do you like to read?"),
//!         QuestionChoice::RepeatPending(q) => q.clone(),
//!     };
//!     // ... say `question.text` to `address.speaker` ...
//!     next = next.ask(&address.speaker, question);
//! }
//! next.store(ds)?;
//! # Ok(()) }
//! ```
//!
//! `stats` are the statistics as the client sent them, already updated with this turn.
//!
//! # Decisions where the paper is silent
//!
//! **Registered speakers** are `mapping_index_speaker` without the generic speaker, in
//! mapping order. Only they are ever addressed. A piece of a turn counts as speech only if
//! its text is not blank.
//!
//! **Balancing.** T_i and W_i are speaker i's shares of the moving window's (M: [`PolicyConfig::window_s`]) speaking time
//! and words, the totals taken over registered speakers only (window entries of anyone
//! else are left out); a share is 0 when its total is 0, so at the start of a session (or
//! for someone who has not spoken) D = 0. The addressee is argmin D; D values within 1e-12
//! are a tie, broken by preferring, in order, someone other than the last registered
//! speaker (of the turn, else of `latest_turns`), someone other than the person addressed
//! last, the lowest mapping index. At the start every D is 0, so the first registered
//! speaker is addressed first.
//!
//! **Community.** The speakers' graph is built as the `community` module documents, in
//! one place, with its options ([`CommunityGraph`]: which transitions, which turns, the
//! diagonal, speakers not yet heard, the weights). The default, [`CommunityGraph::PAPER`],
//! is the public client's: the consecutive entries of `latest_turns`, diagonal kept,
//! w(a, b) = P(b|a) + P(a|b). Every registered speaker is a node, so someone who never
//! appears is a community of their own. The addressee is drawn uniformly (seeded) among
//! all speakers outside the last speaker's community (everyone when there is no last
//! speaker yet). When nobody is outside it (a single community), the fallback is the least
//! active speaker by D who is not the last speaker, with the Balancing tie-breaking.
//! [`Address::community`] is the addressee's community.
//!
//! **Hard and soft** are a state machine ([`Phase`]): `Idle`, or `Awaiting { speaker,
//! question, asked, silences }` once [`ModerationState::ask`] records the question the
//! Dialogue Manager put. On each turn:
//!
//! | state / turn | decision |
//! |---|---|
//! | Idle | reply to whatever was said; address a newly chosen person, new question |
//! | Awaiting, addressee no longer registered | as Idle ([`TurnEvent::AddresseeLeft`]) |
//! | Awaiting, the addressee spoke (alone or not) | accept: reply to the addressee, choose the next person |
//! | Awaiting, someone else registered spoke | hard: ignore (no reply); soft: reply to them; both: repeat the question to the addressee |
//! | Awaiting, nobody registered spoke (empty turn, or only the generic speaker) | hard: no reply; soft: reply to the generic speaker's words if any; repeat the question |
//!
//! Repeats are bounded in the deployment default ([`PolicyConfig::deployment`]): a
//! question is put to one person at most [`PolicyConfig::max_asks`] times (3), of which at
//! most [`PolicyConfig::silence_repeats`] (1) repeats for silence ("repeat once"); past
//! that the robot gives up ([`TurnEvent::GaveUp`]) and chooses someone else, the given-up
//! person excluded, with a new question, so the robot never asks one question forever.
//! The `paper` preset ([`PolicyConfig::paper`]) has no bound: as the paper describes,
//! the robot repeats the question to the intended person until they answer. Either way
//! it never addresses an unregistered speaker. The generic speaker counts as nobody because the
//! robot cannot tell who it was (possibly the addressee, unrecognised).
//!
//! **Neutral** addresses nobody; it replies to whoever spoke, and leaves the state Idle.
//!
//! **Per-session parameters.** [`PolicyConfig`] (γ1, γ2, the window M, the community
//! graph and its turns, the give-up rule) is chosen when a session starts: the Dialogue
//! Manager stores it in the dialogue state (`policy_params`) and reads it back every turn,
//! and the Hub writes it in the session log.
//!
//! **Seeds.** [`ModerationState::seed`] is chosen once per session by the Dialogue
//! Manager; each turn's seed is [`ModerationState::turn_seed`], the session seed mixed
//! with the turn count, so decisions need no memory beyond the stored state. One ChaCha8
//! generator seeded with it shuffles Louvain's visiting order and then draws the Community
//! policy's addressee. [`turn_metrics`] partitions with [`PolicyConfig::metrics_seed`].

mod community;
mod error;
mod graph;
mod louvain;
mod metrics;
mod moderation;
mod small;
mod speakers;
pub mod synthetic;

pub use community::{
    CommunityGraph, EdgeWeights, TransitionSource, community_graph, speaker_communities,
};
#[doc(hidden)]
pub use community::{dense_louvain, speaker_communities_sparse};
pub use error::PolicyError;
pub use graph::Graph;
pub use louvain::{LEVEL_THRESHOLD, Level, LouvainResult, louvain, modularity};
pub use metrics::{TurnMetrics, turn_metrics};
pub use moderation::{
    Address, Addressing, Decision, ModerationState, Moderator, PendingQuestion, Phase,
    PolicyConfig, PolicyKind, QuestionChoice, Strictness, TurnEvent,
};
pub use speakers::{Participation, participation};
