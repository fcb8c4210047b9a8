//! The dialogue-manager service. Run: `cargo run -p dialogue-manager`.

fn main() {
    eprintln!("dialogue-manager: not built yet");
}
