//! The audio-recorder service. Run: `cargo run -p audio-recorder`.

fn main() {
    eprintln!("audio-recorder: not built yet");
}
