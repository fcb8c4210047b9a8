//! Writes the benchmark's planted graph as `u v weight` lines (edges merged, u < v), to
//! compute networkx's reference modularity on the very same graph:
//! `cargo run --release -p policies --example export_planted -- 100000 /tmp/planted_100000.txt`
//! then `python3 crates/policies/tools/networkx_reference.py /tmp/planted_100000.txt`.

use std::io::{BufWriter, Write};
use std::process::ExitCode;

use policies::{Graph, louvain, synthetic::planted_partition};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(nodes), Some(path)) = (
        args.first().and_then(|n| n.parse::<usize>().ok()),
        args.get(1),
    ) else {
        eprintln!("usage: export_planted <nodes> <output path>");
        return ExitCode::FAILURE;
    };
    let graph = match Graph::from_edges(nodes, planted_partition(nodes, 50, 12, 1)) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("cannot build the graph: {e}");
            return ExitCode::FAILURE;
        }
    };
    let write = || -> std::io::Result<()> {
        let mut out = BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "# nodes {nodes}")?;
        for u in 0..graph.nodes() {
            for (v, w) in graph.neighbors(u).filter(|&(v, _)| v > u) {
                // `{w:?}` is Rust's shortest round-trip form: Python reads the same double.
                writeln!(out, "{u} {v} {w:?}")?;
            }
        }
        out.flush()
    };
    if let Err(e) = write() {
        eprintln!("cannot write {path}: {e}");
        return ExitCode::FAILURE;
    }
    let cpu_start = thread_cpu_ns();
    let wall_start = std::time::Instant::now();
    let result = louvain(&graph, 1.0, 0);
    let wall = wall_start.elapsed();
    let cpu = thread_cpu_ns()
        .zip(cpu_start)
        .map(|(b, a)| b.saturating_sub(a));
    match result {
        Ok(r) => println!(
            "{nodes} nodes, {} edges written to {path}; our Louvain (seed 0): modularity {:.9}, \
             {} communities, {:.3} s wall, {} CPU",
            graph.edges(),
            r.modularity,
            r.communities,
            wall.as_secs_f64(),
            cpu.map_or("?".to_owned(), |ns| format!("{:.3} s", ns as f64 / 1e9)),
        ),
        Err(e) => eprintln!("louvain: {e}"),
    }
    ExitCode::SUCCESS
}

/// This thread's CPU time in ns (Linux `/proc/thread-self/schedstat`), `None` elsewhere:
/// the machine is shared, so wall time alone overstates the cost.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}
