//! The `cair` command's library: starting the whole system in one process ([`system`]),
//! and the other subcommands' logic. `main.rs` only parses arguments.
//!
//! It owns how the services are put together; each service owns its own behaviour.

pub mod client;
pub mod config_file;
pub mod experiment;
pub mod profiles;
pub mod system;
pub mod variants;
