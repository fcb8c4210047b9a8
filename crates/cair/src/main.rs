//! The cair service. Run: `cargo run -p cair`.

fn main() {
    eprintln!("cair: not built yet");
}
