//! The Dialogue Manager service: the next sentence from the ontology and whom to address, by policy.
