//! The registration service. Run: `cargo run -p registration`.

fn main() {
    eprintln!("registration: not built yet");
}
