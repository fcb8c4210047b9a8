//! Wire types of the CAIR dialogue (state, statistics, turn XML) and the client-exact statistics update. No I/O.
