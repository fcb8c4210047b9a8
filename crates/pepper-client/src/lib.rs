//! A simulated Pepper client that speaks to the Hub exactly as the 2023 CAIR client does.
