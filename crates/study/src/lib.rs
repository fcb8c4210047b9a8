//! Study analysis: session logs to the paper's table, Shapiro-Wilk, Mann-Whitney U, figures.
