//! The cair command: serve, client, experiment, analyze, ontology check, mic.
