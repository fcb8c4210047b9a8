//! The plan-manager service. Run: `cargo run -p plan-manager`.

fn main() {
    eprintln!("plan-manager: not built yet");
}
