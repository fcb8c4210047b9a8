//! Validates ontology files: `cargo run -p ontology --bin ontology-check -- ontology/cair-topics.ttl`
//! (syntax by extension; `--format turtle|rdfxml|ntriples` to force it). Prints every issue and
//! exits with status 1 when a file has errors, 2 when it cannot be read.

use std::process::ExitCode;

use ontology::{Format, check, check_path};

fn main() -> ExitCode {
    let mut format = None;
    let mut paths = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--format" {
            let name = args.next().unwrap_or_default();
            format = Format::from_extension(&name).or(match name.as_str() {
                "ntriples" => Some(Format::NTriples),
                _ => None,
            });
            if format.is_none() {
                eprintln!("unknown format {name:?} (turtle, rdfxml, ntriples)");
                return ExitCode::from(2);
            }
        } else {
            paths.push(arg);
        }
    }
    if paths.is_empty() {
        eprintln!("usage: ontology-check [--format turtle|rdfxml|ntriples] FILE...");
        return ExitCode::from(2);
    }
    let mut status = ExitCode::SUCCESS;
    for path in paths {
        let report = match format {
            Some(f) => std::fs::read(&path)
                .map(|data| check(&data, f))
                .map_err(|e| e.to_string()),
            None => check_path(&path).map_err(|e| e.to_string()),
        };
        match report {
            Ok(report) => {
                println!("{path}:\n{report}");
                if !report.is_ok() {
                    status = ExitCode::from(1);
                }
            }
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::from(2);
            }
        }
    }
    status
}
