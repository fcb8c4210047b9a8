//! A group-conversation simulator: participants with dominance, responsiveness, shyness and affinity.
