//! Analyse session logs without the `cair` CLI:
//! `cargo run -p study --example analyze -- OUT_DIR LOG_OR_DIR...`
//! writes OUT_DIR/results.json, OUT_DIR/table.md and OUT_DIR/figures/.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let Some((out, logs)) = args.split_first().filter(|(_, logs)| !logs.is_empty()) else {
        eprintln!("usage: analyze OUT_DIR LOG_OR_DIR...");
        return ExitCode::from(2);
    };
    let started = std::time::Instant::now();
    let result = study::analyze_paths(logs).and_then(|a| {
        let outputs = a.write_outputs(out)?;
        Ok((a.sessions.len(), outputs))
    });
    match result {
        Ok((sessions, outputs)) => {
            println!("{sessions} sessions analysed in {:.2?}", started.elapsed());
            println!("{}", outputs.table_md.display());
            println!("{}", outputs.results_json.display());
            for f in &outputs.figures {
                println!("{}", f.display());
            }
            for s in &outputs.figures_skipped {
                println!("figure skipped: {s}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
