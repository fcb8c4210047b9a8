//! The Registration service: voice profiles, enrollment and identification, in SQLite.
