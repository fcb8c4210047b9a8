/// Everything that can be wrong with an input of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// A configuration value out of its range.
    #[error("invalid policy configuration {field}: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    /// A policy code other than `N`, `BH`, `BS`, `CH`, `CS`.
    #[error("unknown policy {0:?} (expected N, BH, BS, CH or CS)")]
    UnknownPolicy(String),
    /// A moving-window speaking time that is not a finite, non-negative number.
    #[error("invalid speaking time {value:?} of {profile_id} in moving_window")]
    InvalidSpeakingTime { profile_id: String, value: String },
    /// The same profile id twice in `mapping_index_speaker`.
    #[error("duplicate profile id {0} in mapping_index_speaker")]
    DuplicateSpeaker(String),
    /// An edge names a node the graph does not have.
    #[error("edge ({u}, {v}) names a node outside 0..{nodes}")]
    NodeOutOfRange { u: usize, v: usize, nodes: usize },
    /// An edge weight that is negative, NaN or infinite.
    #[error("edge ({u}, {v}) has invalid weight {weight}")]
    InvalidWeight { u: usize, v: usize, weight: f64 },
    /// More nodes than the 32-bit node ids of the graph can hold.
    #[error("{0} nodes is more than the graph supports")]
    TooManyNodes(usize),
    /// A partition whose length is not the graph's number of nodes.
    #[error("partition has {found} labels, the graph has {expected} nodes")]
    PartitionSize { expected: usize, found: usize },
    /// A partition label that is not below the number of nodes.
    #[error("node {node} has community label {label}, expected a label below {nodes}")]
    PartitionLabel {
        node: usize,
        label: usize,
        nodes: usize,
    },
    /// The moderation state stored in the dialogue state is not what [`crate::ModerationState`]
    /// writes.
    #[error("invalid moderation state: {0}")]
    InvalidState(String),
}
