//! The hub service. Run: `cargo run -p hub`.

fn main() {
    eprintln!("hub: not built yet");
}
