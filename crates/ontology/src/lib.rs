//! The OWL2 topic ontology: loading (RDF/XML, Turtle), validation, keyword matching and topic distance. No network, no HTTP.
